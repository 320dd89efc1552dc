//! File units ↔ internal units for joint vectors: deg ↔ rad for revolute joints, mm for
//! prismatic ones.

use robcal_sdk::kinematics::JointKind;
use robcal_sdk::model::RobotModelFile;

/// Joint values as written in files (deg / mm) to internal units (rad / mm).
pub fn joints_from_file(values: &[f64], kinds: &[JointKind]) -> Vec<f64> {
    values
        .iter()
        .zip(kinds)
        .map(|(v, k)| match k {
            JointKind::Revolute => v.to_radians(),
            JointKind::Prismatic => *v,
        })
        .collect()
}

/// A controller's joint values as written in files (deg / mm) to the model's joints (rad / mm),
/// through the model's controller → model mapping.
pub fn model_joints_from_file(model: &RobotModelFile, controller: &[f64]) -> Vec<f64> {
    let kinds = model.chain().joint_kinds();
    model
        .mapping()
        .to_model(&joints_from_file(controller, &kinds))
}

/// The file unit of a joint: `deg` for a revolute joint, `mm` for a prismatic one.
pub fn joint_unit(kind: JointKind) -> &'static str {
    match kind {
        JointKind::Revolute => "deg",
        JointKind::Prismatic => "mm",
    }
}

/// Internal joint values (rad / mm) to file units (deg / mm).
pub fn joints_to_file(values: &[f64], kinds: &[JointKind]) -> Vec<f64> {
    values
        .iter()
        .zip(kinds)
        .map(|(v, k)| match k {
            JointKind::Revolute => v.to_degrees(),
            JointKind::Prismatic => *v,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let kinds = [JointKind::Revolute, JointKind::Prismatic];
        let file = [90.0, 12.5];
        let internal = joints_from_file(&file, &kinds);
        assert!((internal[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(internal[1], 12.5);
        let back = joints_to_file(&internal, &kinds);
        assert!((back[0] - 90.0).abs() < 1e-12 && back[1] == 12.5);
    }
}
