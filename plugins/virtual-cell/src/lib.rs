//! # The virtual cell: a simulated robot, its controller and a measuring arm
//!
//! Everything the calibration job needs from a real cell, without hardware:
//!
//! - [`SimulatedRobot`]: a nominal robot model plus seeded "true" geometric errors on its error
//!   parameters, a base placement in the measuring frame that the calibration does not know,
//!   and the non-geometric effects a real arm has (joint compliance under gravity
//!   ([`GravityCompliance`]), encoder quantisation, repeatability).
//! - [`VirtualController`] (a [`robcal_sdk::RobotController`]): moves the simulated robot,
//!   refuses targets outside the joint limits, reports encoder-quantised joints and the TCP its
//!   own nominal model computes, rounded like the IRB2000's (0.125 mm).
//! - [`VirtualArm`] (a [`robcal_sdk::MeasurementDevice`]): measures the true TCP position in
//!   the measuring frame with the ROMER arm's 0.087 mm accuracy.
//! - [`synthetic`] and [`joint_sets`]: measurement rows without a cell, joint
//!   sets (random, cubes by IK), for tests and benchmarks.
//!
//! The [`serial`] module serves the controller and the arm on pseudo-terminals with the real
//! wire protocols: the simulators `arap` ([`ArapSimulator`]) and `romer` ([`RomerSimulator`]),
//! which drive the real serial client plugins against the simulated cell. The [`tracker`]
//! module serves a Leica laser tracker (emScon over TCP) looking at the cell's true TCP: the
//! simulator `emscon` ([`EmsconSimulator`]), for the real `leica-emscon` device.
//!
//! The controller creates a named simulated [`Cell`]; devices attach to it by that name (see
//! [`CellHandle`]). Every random draw is seeded: the same settings reproduce a run exactly.
//!
//! Units: lengths in mm, angles in rad in code and in degrees in settings files.

pub mod arm;
pub mod cell;
pub mod compliance;
pub mod controller;
mod draws;
mod frames;
pub mod joint_sets;
pub mod robot;
pub mod serial;
pub mod settings;
pub mod synthetic;
pub mod tracker;

pub use arm::{ArmSettings, VirtualArm};
pub use cell::{Cell, CellHandle, MoveRefusal};
pub use compliance::{GravityCompliance, JointCompliance, MassSite, PointMass};
pub use controller::VirtualController;
pub use robot::{ErrorSigma, SimulatedRobot, draw_errors};
pub use serial::{ArapSimulator, RomerSimulator};
pub use settings::ControllerSettings;
pub use tracker::EmsconSimulator;

/// The IRB2000 model (Table 1) the simulated robot is built on unless settings name another
/// robot TOML file.
pub const IRB2000_TOML: &str = include_str!("../../../configs/robots/irb2000.toml");

/// The measuring arm's stated position accuracy (mm): the ITG ROMER of the paper.
pub const ROMER_ACCURACY: f64 = 0.087;

/// The IRB2000 controller's TCP resolution (mm), the paper's "low resolution of the TCP
/// position obtained from the control unit".
pub const IRB2000_TCP_RESOLUTION: f64 = 0.125;

/// Table 2 of the paper: the offsets (mm) by which the IRB2000 controller's own model was
/// found to differ from the nominal one, as `(parameter name, offset)`. Pass them as
/// `controller_offsets` to make a controller whose model a procedure has to identify.
pub const TABLE2_CONTROLLER_OFFSETS: [(&str, f64); 5] = [
    ("1.Tz", 0.08),
    ("2.Tx", 0.20),
    ("3.Tx", -0.05),
    ("4.Tz", 0.05),
    ("6.Tz", 0.08),
];

robcal_sdk::export_plugin! {
    name: "virtual-cell",
    controller "virtual-controller": "Simulated controller of a simulated robot with true errors (creates the cell)"
        => VirtualController::from_settings,
    device "virtual-arm": "Simulated measuring arm (ROMER-class, 0.087 mm) attached to a virtual cell"
        => VirtualArm::from_settings,
    simulator "arap": "IRB2000 controller simulator (ARAP over ADLP10) of a virtual controller, on a pseudo-terminal"
        => ArapSimulator::from_settings,
    simulator "romer": "ROMER arm simulator (ASCII point records) of a virtual arm, on a pseudo-terminal"
        => RomerSimulator::from_settings,
    simulator "emscon": "Leica laser tracker simulator (emScon over TCP on 127.0.0.1) measuring a virtual cell's true TCP"
        => EmsconSimulator::from_settings,
}
