//! One module per `robcal` subcommand.

pub mod plugins;
