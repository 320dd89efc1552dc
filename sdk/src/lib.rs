//! # robcal-sdk
//!
//! Everything a robcal plugin author needs, and nothing of the host:
//!
//! - [`component`]: the plain-Rust traits a plugin implements (`RobotModel`, `RobotController`,
//!   `MeasurementDevice`, `Solver`, `Compensator`, `Simulator`, `ProgramFormat`) and the data
//!   they exchange.
//! - [`kinematics`]: elementary-transform chains, forward kinematics, analytic Jacobians,
//!   inverse kinematics and identifiability analysis. Pure math: no files, ports or plugins.
//! - [`model`]: the robot-model description, the schema of `configs/robots/*.toml`.
//! - [`abi`]: the stable ABI (on `abi_stable`) and the [`export_plugin!`] macro that hides it.
//! - [`testing`]: helpers to exercise a component in-process, without building a cdylib.
//!
//! Units: lengths in mm everywhere; angles in radians in code and degrees in files.

pub mod abi;
pub mod component;
pub mod error;
pub mod kinematics;
pub mod model;
pub mod solver;
pub mod testing;

pub use component::*;
pub use error::{Error, Result};

/// The SDK version a plugin is built against, recorded in its manifest and checked by the host.
#[cfg(not(feature = "__abi-skew-version"))]
pub const SDK_VERSION: &str = env!("CARGO_PKG_VERSION");
/// A deliberately wrong SDK version, only in the ABI-skew test build.
#[cfg(feature = "__abi-skew-version")]
#[doc(hidden)]
pub const SDK_VERSION: &str = "999.0.0";
