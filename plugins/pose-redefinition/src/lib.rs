//! Pose-redefinition compensator (Eq. 7 of Ginani & Motta).
//!
//! [`PoseRedefinition`] implements [`robcal_sdk::Compensator`]: given the controller's nominal
//! model, the calibrated model (the real robot in the measuring frame) and desired TCP poses in
//! the measuring frame, it returns the poses to send to the controller (in its own base frame)
//! so that the real robot lands on the desired ones, with the joints the controller will take.
//!
//! Frames: measuring←controller = B_cal·B_nom⁻¹ ([`ControllerFrame`]); the pose error is taken
//! in the desired pose's own frame ([`PoseError`]) because Eq. 7 multiplies on the right.
//! Units: mm and rad in code; the settings file uses mm and degrees.

mod compensator;
mod frames;
mod pose_error;
mod settings;

pub use compensator::PoseRedefinition;
pub use frames::{ControllerFrame, base_transform};
pub use pose_error::PoseError;
pub use settings::PoseRedefinitionSettings;

robcal_sdk::export_plugin! {
    name: "pose-redefinition",
    compensator "pose-redefinition": "Pose redefinition (Eq. 7), linearised or iterated"
        => PoseRedefinition::from_settings,
}
