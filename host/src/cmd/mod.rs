//! One module per `robcal` subcommand.

pub mod check;
pub mod controller_model;
pub mod evaluate;
pub mod identify;
pub mod run;
