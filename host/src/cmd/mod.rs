//! One module per `robcal` subcommand.
