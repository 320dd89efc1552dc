//! One module per `robcal` subcommand.

pub mod analyze;
pub mod check;
pub mod compensate;
pub mod controller_model;
pub mod evaluate;
pub mod export;
pub mod identify;
pub mod import;
pub mod plugins;
pub mod predict;
pub mod run;
