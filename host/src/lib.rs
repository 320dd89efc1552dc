//! The robcal host: plugin discovery and loading, job files, the calibration pipeline.
//! The `robcal` binary is a thin layer over this library ([`cli::main`]).

pub mod cli;
pub mod cmd;
pub mod components;
pub mod html;
pub mod identify;
pub mod job;
pub mod journal;
pub mod measurements;
pub mod plan;
pub mod plugins;
pub mod report;
pub mod robot_file;
pub mod run;
pub mod serial_trace;
pub mod simulator;
pub mod units;
pub mod urdf;
