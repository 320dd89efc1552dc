//! ROMER measuring-arm reader
//!
//! The ITG ROMER arm of Ginani & Motta (0.087 mm) sends ASCII point records over a serial
//! line. Its wire format is not public: [`RecordFormat`] is a profile, and its default a
//! **RECONSTRUCTION** to verify against the arm's manual or a capture (`plugins/romer/PROTOCOL.md`).
//!
//! - [`RecordFormat`], [`RecordCodec`], [`RomerRecord`]: the record format and its codec.
//! - [`RomerArm`]: the measuring side, a `robcal_sdk::MeasurementDevice`.
//! - [`RomerServer`]: the arm side for simulators, over a [`RomerBackend`].

pub mod arm;
pub mod format;
pub mod record;
pub mod server;

pub use arm::{RomerArm, RomerArmSettings};
pub use format::{AngleUnit, Checksum, Field, LengthUnit, RecordFormat, Trigger};
pub use record::{RecordCodec, RecordError, RomerRecord};
pub use server::{RomerBackend, RomerServeSummary, RomerServer, RomerServerSettings};
