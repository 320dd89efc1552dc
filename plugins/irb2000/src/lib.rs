//! ABB IRB2000 robot model (Table 1) and its ARAP/ADLP10 controller link
//!
//! - [`model`]: the Table 1 kinematic model, served as a robot-model component.
//! - [`adlp10`]: the ADLP10 link layer as a profile (a RECONSTRUCTION after 3964R).
//! - [`arap`]: the ARAP application layer as a profile, its codec, the computer-side
//!   [`arap::ArapController`] and the controller-side [`arap::ArapServer`].

pub mod adlp10;
pub mod arap;
pub mod model;

robcal_sdk::export_plugin! {
    name: "irb2000",
    robot_model "irb2000": "ABB IRB2000, the kinematic model of Table 1 (25 error parameters)"
        => |_settings: &str| Ok::<_, robcal_sdk::Error>(model::Irb2000Model::new()),
    controller "irb2000-arap": "IRB2000 S3 controller over ADLP10/ARAP on a serial port (profile: a reconstruction)"
        => arap::ArapController::from_settings,
}
