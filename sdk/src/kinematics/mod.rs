//! Kinematic chains of elementary transforms: forward kinematics, analytic Jacobians,
//! inverse kinematics and identifiability. Pure math: no files, ports or plugins.
//!
//! A [`Chain`] is a list of [`Link`]s, each an ordered product of [`Step`]s
//! (Tx Ty Tz Rx Ry Rz). A joint adds its variable to one designated step of its link. Steps
//! marked `identify` carry an error parameter δ; every δ vector follows the order of
//! [`Chain::error_parameters`]. Lengths in mm, angles in rad. A chain may carry masses and
//! compliant joints ([`compliance`]): its poses are then those of the arm sagging under gravity,
//! and each joint compliance (rad/(N·m)) is an error parameter after the geometric ones.

pub mod arm;
mod chain;
pub mod compliance;
mod convention;
pub mod identifiability;
pub mod ik;
mod link;
mod prepared;
pub mod reach;
pub mod registration;
mod role;
mod rotation;
mod step;
mod three_point_frame;

pub use chain::{Chain, ErrorParameter, ParameterClass};
pub use link::{Joint, JointKind, Link};
pub use prepared::PreparedChain;
pub use role::ParameterRole;
pub use rotation::{
    fixed_xyz_from_rotation, intrinsic_xyz_from_rotation, rotation_from_fixed_xyz,
    rotation_from_intrinsic_xyz, so3_right_jacobian_inverse,
};
pub use step::{ParseStepKindError, Step, StepKind};
pub use three_point_frame::{MIN_SPREAD_MM, ThreePointFrame};

#[cfg(test)]
pub(crate) mod tests;
