//! Synthetic measurements without a cell: rows of (joints, measured position) from a model,
//! true errors, a base placement and seeded Gaussian noise, for tests and benchmarks.
//!
//! Unlike the [`crate::VirtualController`] there is no compliance, quantisation or
//! repeatability here: the rows are exact apart from the measurement noise, so a test can
//! tell the identification's own error from the simulated robot's.

use std::io::Write;

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use robcal_sdk::kinematics::{Chain, JointKind, fixed_xyz_from_rotation};
use robcal_sdk::{Error, Result};

pub use crate::joint_sets::{
    CubeLayout, cube_joints, cube_points, joints_for_points, random_joints,
};
use crate::robot::{ErrorSigma, SimulatedRobot, draw_errors};

/// One synthetic measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticRow {
    /// The joints (model joints, rad / mm).
    pub q: Vec<f64>,
    /// The measured TCP position in the measuring frame (mm), noise included.
    pub measured: Point3<f64>,
    /// The TCP position the controller would report (mm, its base frame, rounded), when asked.
    pub controller_tcp: Option<Point3<f64>>,
    /// The measured TCP orientation in the measuring frame, when asked.
    pub orientation: Option<UnitQuaternion<f64>>,
}

/// The controller's side of a synthetic run: its nominal chain and TCP resolution.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerTcp {
    /// The controller's own nominal chain.
    pub chain: Chain,
    /// Rounding of the reported TCP position (mm); 0 for none.
    pub resolution: f64,
}

/// Everything that defines a synthetic measurement run.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The nominal chain (the model a calibration starts from).
    pub chain: Chain,
    /// True errors δ (layout of `chain.error_parameters()`, mm / rad).
    pub delta: Vec<f64>,
    /// The robot base in the measuring frame (mm).
    pub base: Isometry3<f64>,
    /// Position noise: σ per axis (mm). Default 0.087/√3 (3-D RMS 0.087 mm, the ROMER's).
    pub noise_sigma: f64,
    /// Orientation noise σ per axis (rad) of a small rotation; `None` (the default) for
    /// position-only measurements, like the ROMER's.
    pub orientation_sigma: Option<f64>,
    /// Emit the controller TCP as well, from this model; default `None`.
    pub controller: Option<ControllerTcp>,
    /// Seed of the noise sequence. Default 0.
    pub seed: u64,
}

impl Scenario {
    /// A scenario with the given truth and the default noise (ROMER, position only, seed 0).
    pub fn new(chain: Chain, delta: Vec<f64>, base: Isometry3<f64>) -> Scenario {
        Scenario {
            chain,
            delta,
            base,
            noise_sigma: crate::ROMER_ACCURACY / 3f64.sqrt(),
            orientation_sigma: None,
            controller: None,
            seed: 0,
        }
    }

    /// A scenario whose true errors are drawn with `sigma` from `error_seed` (see
    /// [`draw_errors`]: none on the base link).
    pub fn with_random_errors(
        chain: Chain,
        sigma: ErrorSigma,
        error_seed: u64,
        base: Isometry3<f64>,
    ) -> Scenario {
        let delta = draw_errors(&chain, sigma, error_seed);
        Scenario::new(chain, delta, base)
    }

    /// The geometric truth of a simulated robot (its compliance is left out).
    pub fn from_robot(robot: &SimulatedRobot) -> Scenario {
        Scenario::new(
            robot.nominal().chain().clone(),
            robot.true_delta().to_vec(),
            robot.base(),
        )
    }

    /// One row per joint vector, seeded: the same scenario and joints give the same rows.
    pub fn generate(&self, joints: &[Vec<f64>]) -> Result<Vec<SyntheticRow>> {
        let n = self.chain.joint_count();
        if self.delta.len() != self.chain.error_parameter_count() {
            return Err(Error::Invalid(format!(
                "synthetic scenario: {} true errors for a model with {} error parameters",
                self.delta.len(),
                self.chain.error_parameter_count()
            )));
        }
        if let Some(c) = &self.controller
            && c.chain.joint_count() != n
        {
            return Err(Error::Invalid(format!(
                "synthetic scenario: the controller model has {} joints, the robot {n}",
                c.chain.joint_count()
            )));
        }
        let truth = self.chain.with_delta(&self.delta);
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut gaussian3 =
            |sigma: f64| Vector3::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal)) * sigma;
        joints
            .iter()
            .enumerate()
            .map(|(i, q)| {
                if q.len() != n {
                    return Err(Error::Invalid(format!(
                        "synthetic joint set row {}: {} values for a robot with {n} joints",
                        i + 1,
                        q.len()
                    )));
                }
                let pose = self.base * truth.forward(q, &[]);
                let measured = Point3::from(pose.translation.vector + gaussian3(self.noise_sigma));
                let orientation = self.orientation_sigma.map(|sigma| {
                    UnitQuaternion::from_scaled_axis(gaussian3(sigma)) * pose.rotation
                });
                let controller_tcp = self.controller.as_ref().map(|c| {
                    let p = c.chain.forward(q, &[]).translation.vector;
                    Point3::from(p.map(|v| {
                        if c.resolution > 0.0 {
                            (v / c.resolution).round() * c.resolution
                        } else {
                            v
                        }
                    }))
                });
                Ok(SyntheticRow {
                    q: q.clone(),
                    measured,
                    controller_tcp,
                    orientation,
                })
            })
            .collect()
    }
}

/// Writes rows as the measurement CSV (`q1..qN` in deg, or mm for prismatic joints; `x,y,z`
/// mm; `tcp_x,tcp_y,tcp_z` mm and `rx,ry,rz` deg fixed-axis XYZ when the rows have them).
/// Columns present in the first row must be present in all.
pub fn write_csv<W: Write>(rows: &[SyntheticRow], kinds: &[JointKind], out: W) -> Result<()> {
    let csv_error = |e: csv::Error| Error::Other(format!("writing synthetic CSV: {e}"));
    let with_tcp = rows.first().is_some_and(|r| r.controller_tcp.is_some());
    let with_orientation = rows.first().is_some_and(|r| r.orientation.is_some());
    let mut writer = csv::Writer::from_writer(out);
    let mut header: Vec<String> = (1..=kinds.len()).map(|i| format!("q{i}")).collect();
    header.extend(["x", "y", "z"].map(String::from));
    if with_tcp {
        header.extend(["tcp_x", "tcp_y", "tcp_z"].map(String::from));
    }
    if with_orientation {
        header.extend(["rx", "ry", "rz"].map(String::from));
    }
    writer.write_record(&header).map_err(csv_error)?;
    for (index, row) in rows.iter().enumerate() {
        if row.q.len() != kinds.len()
            || row.controller_tcp.is_some() != with_tcp
            || row.orientation.is_some() != with_orientation
        {
            return Err(Error::Invalid(format!(
                "synthetic CSV: row {} does not have the columns of the first row",
                index + 1
            )));
        }
        let mut record: Vec<String> = row
            .q
            .iter()
            .zip(kinds)
            .map(|(&q, kind)| match kind {
                JointKind::Revolute => q.to_degrees().to_string(),
                JointKind::Prismatic => q.to_string(),
            })
            .collect();
        record.extend(row.measured.iter().map(f64::to_string));
        if let Some(tcp) = &row.controller_tcp {
            record.extend(tcp.iter().map(f64::to_string));
        }
        if let Some(r) = &row.orientation {
            record.extend(
                fixed_xyz_from_rotation(r)
                    .iter()
                    .map(|a| a.to_degrees().to_string()),
            );
        }
        writer.write_record(&record).map_err(csv_error)?;
    }
    writer
        .flush()
        .map_err(|e| Error::Other(format!("writing synthetic CSV: {e}")))
}

/// The rows as measurement CSV text (see [`write_csv`]).
pub fn to_csv(rows: &[SyntheticRow], kinds: &[JointKind]) -> Result<String> {
    let mut out = Vec::new();
    write_csv(rows, kinds, &mut out)?;
    String::from_utf8(out).map_err(|e| Error::Other(format!("synthetic CSV: {e}")))
}
