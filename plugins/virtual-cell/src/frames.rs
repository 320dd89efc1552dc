//! Joint axes of a chain in its world frame, which gravity torques need and `Chain` does not
//! expose.

use nalgebra::{Isometry3, Point3, Vector3};
use robcal_sdk::kinematics::{Chain, StepKind};

/// A joint's axis in the chain's world frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct JointAxis {
    /// A point on the axis: the origin of the frame the joint's step acts in (mm).
    pub origin: Point3<f64>,
    /// Unit direction of the axis.
    pub direction: Vector3<f64>,
}

/// One elementary transform as an isometry (value in mm or rad).
pub(crate) fn elementary(kind: StepKind, value: f64) -> Isometry3<f64> {
    match kind {
        StepKind::Tx => Isometry3::translation(value, 0.0, 0.0),
        StepKind::Ty => Isometry3::translation(0.0, value, 0.0),
        StepKind::Tz => Isometry3::translation(0.0, 0.0, value),
        StepKind::Rx => Isometry3::rotation(Vector3::x() * value),
        StepKind::Ry => Isometry3::rotation(Vector3::y() * value),
        StepKind::Rz => Isometry3::rotation(Vector3::z() * value),
    }
}

fn unit_axis(kind: StepKind) -> Vector3<f64> {
    match kind {
        StepKind::Tx | StepKind::Rx => Vector3::x(),
        StepKind::Ty | StepKind::Ry => Vector3::y(),
        StepKind::Tz | StepKind::Rz => Vector3::z(),
    }
}

/// The joint axes (joint order) and the TCP pose of `chain` at joints `q` (rad / mm), nominal
/// values only (fold errors in with `Chain::with_delta` first). Missing joint values count as 0.
pub(crate) fn joint_axes(chain: &Chain, q: &[f64]) -> (Vec<JointAxis>, Isometry3<f64>) {
    let mut pose = Isometry3::identity();
    let mut axes = Vec::with_capacity(q.len());
    for link in &chain.links {
        let joint_step = link.joint.as_ref().map(|j| j.step);
        for (index, step) in link.steps.iter().enumerate() {
            let mut value = step.value;
            if joint_step == Some(index) {
                value += q.get(axes.len()).copied().unwrap_or(0.0);
                axes.push(JointAxis {
                    origin: Point3::from(pose.translation.vector),
                    direction: pose.rotation * unit_axis(step.kind),
                });
            }
            pose *= elementary(step.kind, value);
        }
    }
    (axes, pose)
}
