//! The robcal host: plugin discovery and loading, job files, the calibration pipeline.
//! The `robcal` binary is a thin layer over this library ([`cli::main`]).

pub mod cli;
pub mod cmd;
pub mod robot_file;
