//! ABB IRB2000 plugin: the robot model of Table 1 and its ARAP/ADLP10 controller link
//!
//! - [`model`]: the Table 1 kinematic model, served as the robot model `irb2000`.
//! - The controller `irb2000-arap` is [`robcal_irb2000_link::arap::ArapController`]; the link
//!   code lives in `robcal-irb2000-link` (protocol notes: `plugins/irb2000/PROTOCOL.md`).

pub mod model;

pub use robcal_irb2000_link::{adlp10, arap};

robcal_sdk::export_plugin! {
    name: "irb2000",
    robot_model "irb2000": "ABB IRB2000, the kinematic model of Table 1 (25 error parameters)"
        => |_settings: &str| Ok::<_, robcal_sdk::Error>(model::Irb2000Model::new()),
    controller "irb2000-arap": "IRB2000 S3 controller over ADLP10/ARAP on a serial port (profile: a reconstruction)"
        => arap::ArapController::from_settings,
}
