//! ARAP, the application layer of the IRB2000 (S3) computer link, as a profile over ADLP10.
//!
//! **RECONSTRUCTION**: see [`profile`] and `plugins/irb2000/PROTOCOL.md`.
//!
//! - [`ArapProfile`]: message codes, number encodings, error names (data).
//! - [`ArapCodec`]: encoder and decoder, used by both ends.
//! - [`ArapController`]: the computer side, a `robcal_sdk::RobotController`.
//! - [`ArapServer`]: the controller side for simulators, over a [`ControllerBackend`].
//!
//! # A simulated controller on a pseudo-terminal
//!
//! The server runs on the master end of a pty pair in a thread; the controller opens the
//! slave end by its path, exactly as it would open `/dev/ttyUSB0`.
//!
//! ```
//! use std::sync::atomic::{AtomicBool, Ordering};
//! use std::sync::Arc;
//!
//! use nalgebra::Isometry3;
//! use robcal_irb2000_link::arap::*;
//! use robcal_sdk::RobotController;
//! use robcal_serial_link::SerialStream;
//!
//! struct Still(Vec<f64>);
//! impl ControllerBackend for Still {
//!     fn joints(&mut self) -> Result<Vec<f64>, ErrorCode> { Ok(self.0.clone()) }
//!     fn tcp(&mut self) -> Result<Isometry3<f64>, ErrorCode> { Ok(Isometry3::translation(950.0, 0.0, 1585.0)) }
//!     fn move_joints(&mut self, q: &[f64]) -> Result<(), ErrorCode> { self.0 = q.to_vec(); Ok(()) }
//!     fn move_linear(&mut self, _: &Isometry3<f64>) -> Result<(), ErrorCode> { Err(ErrorCode(error_codes::UNREACHABLE)) }
//!     fn status(&mut self) -> StatusReport { StatusReport { ready: true, errors: vec![] } }
//! }
//!
//! // Keep `_slave` alive while the controller uses `path`, or the terminal hangs up.
//! let (master, path, _slave) = SerialStream::pty_pair().unwrap();
//! let mut server = ArapServer::new(master, &ArapServerSettings::default(), Still(vec![0.0; 6])).unwrap();
//! let stop = Arc::new(AtomicBool::new(false));
//! let stop2 = stop.clone();
//! let thread = std::thread::spawn(move || server.serve_until(&stop2));
//!
//! let settings = format!(
//!     "joint_limits = [[-179, 179], [-70, 70], [-70, 70], [-200, 200], [-120, 120], [-400, 400]]\n\
//!      [port]\npath = \"{path}\"\n"
//! );
//! let mut controller = ArapController::from_settings(&settings).unwrap();
//! controller.move_joints(&[0.1, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
//! assert!((controller.joints().unwrap()[0] - 0.1).abs() < 1e-5);
//! let err = controller.move_linear(&Isometry3::translation(0.0, 0.0, 0.0)).unwrap_err();
//! assert!(err.to_string().contains("unreachable"));
//!
//! stop.store(true, Ordering::Relaxed);
//! let summary = thread.join().unwrap().unwrap();
//! assert_eq!(summary.requests, 3);
//! ```

mod controller;
mod message;
pub mod profile;
mod server;

pub use controller::{ArapController, ArapControllerSettings};
pub use message::{ArapCodec, ArapError, MessageKind, Reply, ReplyBody, Request, StatusReport};
pub use profile::{ArapProfile, ByteOrder, ErrorName, MessageCodes, NumberFormat, error_codes};
pub use server::{ArapServer, ArapServerSettings, ControllerBackend, ErrorCode, ServeSummary};
