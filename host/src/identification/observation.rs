//! What an identification fits: model joints and the measured TCP, built from the files'
//! controller joints (deg / mm) through the model's controller → model mapping.

use nalgebra::{Point3, UnitQuaternion, Vector3};
use robcal_sdk::kinematics::rotation_from_fixed_xyz;
use robcal_sdk::model::RobotModelFile;

use crate::io::MeasurementSet;
use crate::io::units::model_joints_from_file;

/// One point of an identification: model joints and what was measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Model joint values (rad, or mm for prismatic joints).
    pub joints: Vec<f64>,
    /// Measured TCP position in the measuring frame (mm).
    pub position: Point3<f64>,
    /// Measured TCP orientation, where the device gives one.
    pub orientation: Option<UnitQuaternion<f64>>,
    /// Measurement σ per axis (mm), when the file states one; otherwise the device's stated
    /// σ or the scale estimated from the data applies.
    pub sigma: Option<Vector3<f64>>,
    /// Line of the point in its measurement file (1 is the header); 0 when it has none.
    pub line: u64,
}

impl Observation {
    /// An observation from file values: controller joints (deg / mm), the measured position
    /// (mm) and orientation (deg, fixed-axis XYZ), mapped to model joints (rad / mm).
    pub fn from_file(
        model: &RobotModelFile,
        joints: &[f64],
        position: Point3<f64>,
        orientation_deg: Option<[f64; 3]>,
    ) -> Observation {
        Observation {
            joints: model_joints_from_file(model, joints),
            position,
            orientation: orientation_deg.map(|[a, b, c]| {
                rotation_from_fixed_xyz(a.to_radians(), b.to_radians(), c.to_radians())
            }),
            sigma: None,
            line: 0,
        }
    }
}

/// The observations of a measurement file for `model`, in file order.
pub fn observations(model: &RobotModelFile, set: &MeasurementSet) -> Vec<Observation> {
    set.points
        .iter()
        .map(|p| Observation {
            sigma: p.sigma,
            line: p.line,
            ..Observation::from_file(
                model,
                &p.joints,
                p.position,
                p.orientation.map(|o| [o.x, o.y, o.z]),
            )
        })
        .collect()
}

/// The observations of a measurement file grouped by its `region` column, in order of first
/// appearance; one group `all` when the file has no regions.
pub fn by_region(set: &MeasurementSet, obs: &[Observation]) -> Vec<(String, Vec<Observation>)> {
    let groups: Vec<(String, Vec<Observation>)> = set
        .regions()
        .into_iter()
        .map(|region| {
            let sub = set
                .points
                .iter()
                .zip(obs)
                .filter(|(p, _)| p.region.as_deref() == Some(region.as_str()))
                .map(|(_, o)| o.clone())
                .collect();
            (region, sub)
        })
        .collect();
    if groups.is_empty() {
        vec![("all".to_string(), obs.to_vec())]
    } else {
        groups
    }
}

/// The points whose model joints lie outside the model's joint limits: (index, line, joint
/// numbers 1-based).
pub fn outside_limits(
    model: &RobotModelFile,
    observations: &[Observation],
) -> Vec<(usize, u64, Vec<usize>)> {
    let limits = model.chain().joint_limits();
    observations
        .iter()
        .enumerate()
        .filter_map(|(i, o)| {
            let out: Vec<usize> = o
                .joints
                .iter()
                .zip(&limits)
                .enumerate()
                .filter(|(_, (q, (lo, hi)))| **q < lo - 1e-9 || **q > hi + 1e-9)
                .map(|(k, _)| k + 1)
                .collect();
            (!out.is_empty()).then_some((i, o.line, out))
        })
        .collect()
}

/// A warning naming the points outside the joint limits, `None` when there are none.
pub fn limits_warning(model: &RobotModelFile, observations: &[Observation]) -> Option<String> {
    let out = outside_limits(model, observations);
    if out.is_empty() {
        return None;
    }
    let list: Vec<String> = out
        .iter()
        .take(10)
        .map(|(i, line, joints)| {
            let at = if *line > 0 {
                format!("line {line}")
            } else {
                format!("point {i}")
            };
            let q: Vec<String> = joints.iter().map(|k| format!("q{k}")).collect();
            format!("{at} ({})", q.join(", "))
        })
        .collect();
    Some(format!(
        "warning: {} point(s) have joints outside the model's limits (model joints): {}{}",
        out.len(),
        list.join("; "),
        if out.len() > 10 { "; …" } else { "" }
    ))
}
