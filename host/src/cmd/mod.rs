//! One module per `robcal` subcommand.

pub mod analyze;
pub mod compensate;
pub mod predict;
