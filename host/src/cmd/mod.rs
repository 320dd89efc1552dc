//! One module per `robcal` subcommand.

pub mod compensate;
