//! What an identification fits: model joints and the measured TCP, built from the files'
//! controller joints (deg / mm) through the model's controller → model mapping.

use nalgebra::{Point3, UnitQuaternion, Vector3};
use robcal_sdk::kinematics::rotation_from_fixed_xyz;
use robcal_sdk::model::RobotModelFile;

use crate::io::MeasurementSet;
use crate::io::journal::JournalEntry;
use crate::io::units::{joint_unit, joints_from_file, joints_to_file, model_joints_from_file};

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
    /// Orientation measurement σ per axis (rad), when the file states one (`srot`); it
    /// weights the point's orientation rows as `sigma` does its position rows.
    pub rotation_sigma: Option<f64>,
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
            rotation_sigma: None,
            line: 0,
        }
    }
}

impl Observation {
    /// The observation of a journaled point, with the σ the device stated for it: its position
    /// uncertainty is a 3-D figure (the RMS length of the error vector), so each axis takes
    /// u/√3; its orientation σ (rad per axis) weights the orientation rows.
    pub fn from_journal(model: &RobotModelFile, entry: &JournalEntry) -> Observation {
        Observation {
            sigma: entry.uncertainty_mm.map(axis_sigma),
            rotation_sigma: entry.orientation.and(entry.orientation_sigma_rad),
            ..Observation::from_file(
                model,
                &entry.joints,
                entry.measured.into(),
                entry.orientation,
            )
        }
    }
}

/// The per-axis σ (mm) of a stated 3-D position uncertainty `u` (mm): u/√3 on each axis.
pub fn axis_sigma(u: f64) -> Vector3<f64> {
    Vector3::repeat(u / 3f64.sqrt())
}

/// The rows of a measurement file whose joints, mapped to model joints, lie outside the
/// model's joint limits: one `file:line: …` message per row, naming the joints.
pub fn outside_limits(model: &RobotModelFile, set: &MeasurementSet, source: &str) -> Vec<String> {
    let chain = model.chain();
    let kinds = chain.joint_kinds();
    let limits = chain.joint_limits();
    set.points
        .iter()
        .filter_map(|p| {
            let q = model
                .mapping()
                .to_model(&joints_from_file(&p.joints, &kinds));
            let file = joints_to_file(&q, &kinds);
            let bad: Vec<String> = q
                .iter()
                .zip(&limits)
                .enumerate()
                .filter(|(_, (v, (lo, hi)))| !(*v >= lo && *v <= hi))
                .map(|(i, (_, (lo, hi)))| {
                    let unit = joint_unit(kinds[i]);
                    let [lo, hi] = [*lo, *hi].map(|x| joints_to_file(&[x], &kinds[i..=i])[0]);
                    format!(
                        "model joint {} = {:.4} {unit} outside [{lo}, {hi}]",
                        i + 1,
                        file[i]
                    )
                })
                .collect();
            (!bad.is_empty()).then(|| format!("{source}:{}: {}", p.line, bad.join(", ")))
        })
        .collect()
}

/// The observations of a measurement file for `model`, in file order.
pub fn observations(model: &RobotModelFile, set: &MeasurementSet) -> Vec<Observation> {
    set.points
        .iter()
        .map(|p| Observation {
            sigma: p.sigma,
            rotation_sigma: p.rotation_sigma.map(f64::to_radians),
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
