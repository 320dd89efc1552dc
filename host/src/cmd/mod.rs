//! One module per `robcal` subcommand.

pub mod analyze;
pub mod predict;
