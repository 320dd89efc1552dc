//! ARAP, the application layer of the IRB2000 (S3) computer link, as a profile over ADLP10.
//!
//! **RECONSTRUCTION**: see [`profile`] and `plugins/irb2000/PROTOCOL.md`.
//!
//! - [`ArapProfile`]: message codes, number encodings, error names (data).
//! - [`ArapCodec`]: encoder and decoder, used by both ends.
//! - [`ArapController`]: the computer side, a `robcal_sdk::RobotController`.
//! - [`ArapServer`]: the controller side for simulators, over a [`ControllerBackend`].

mod controller;
mod message;
pub mod profile;
mod server;

pub use controller::{ArapController, ArapControllerSettings};
pub use message::{ArapCodec, ArapError, MessageKind, Reply, ReplyBody, Request, StatusReport};
pub use profile::{ArapProfile, ByteOrder, ErrorName, MessageCodes, NumberFormat, error_codes};
pub use server::{ArapServer, ArapServerSettings, ControllerBackend, ErrorCode, ServeSummary};
