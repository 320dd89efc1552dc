//! ROMER measuring-arm point stream, as a plain library (the `romer` plugin exports the arm)
//!
//! The ITG ROMER arm of Ginani & Motta (0.087 mm) sends ASCII point records over a serial
//! line. Its wire format is not public: [`RecordFormat`] is a profile, and its default a
//! **RECONSTRUCTION** to verify against the arm's manual or a capture (`plugins/romer/PROTOCOL.md`).
//!
//! - [`RecordFormat`], [`RecordCodec`], [`RomerRecord`]: the record format and its codec.
//! - [`RomerArm`]: the measuring side, a `robcal_sdk::MeasurementDevice`.
//! - [`RomerServer`]: the arm side for simulators, over a [`RomerBackend`].
//!
//! # A simulated arm on a pseudo-terminal
//!
//! ```
//! use std::sync::atomic::{AtomicBool, Ordering};
//! use std::sync::Arc;
//!
//! use nalgebra::Point3;
//! use robcal_romer_link::{RomerArm, RomerBackend, RomerServer, RomerServerSettings};
//! use robcal_sdk::{Measurement, MeasurementDevice};
//! use robcal_serial_link::SerialStream;
//!
//! struct Fixed;
//! impl RomerBackend for Fixed {
//!     fn measure(&mut self) -> robcal_sdk::Result<Measurement> {
//!         Ok(Measurement { position: Point3::new(950.0, 0.0, 1585.0), orientation: None, uncertainty: 0.0, orientation_sigma: None })
//!     }
//! }
//!
//! // Keep `_slave` alive while the arm reader uses `path`.
//! let (master, path, _slave) = SerialStream::pty_pair().unwrap();
//! let mut server = RomerServer::new(master, &RomerServerSettings::default(), Fixed).unwrap();
//! let stop = Arc::new(AtomicBool::new(false));
//! let stop2 = stop.clone();
//! let thread = std::thread::spawn(move || server.serve_until(&stop2));
//!
//! let mut arm = RomerArm::from_settings(&format!("[port]\npath = \"{path}\"\n")).unwrap();
//! let m = arm.measure().unwrap();
//! assert_eq!(m.position, Point3::new(950.0, 0.0, 1585.0));
//! assert_eq!(m.uncertainty, 0.087);
//!
//! stop.store(true, Ordering::Relaxed);
//! assert_eq!(thread.join().unwrap().unwrap().records, 1);
//! ```

pub mod arm;
pub mod format;
pub mod record;
pub mod server;

pub use arm::{RomerArm, RomerArmSettings};
pub use format::{AngleUnit, Checksum, Field, LengthUnit, RecordFormat, Trigger};
pub use record::{RecordCodec, RecordError, RomerRecord};
pub use server::{RomerBackend, RomerServeSummary, RomerServer, RomerServerSettings};
