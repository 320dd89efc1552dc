//! The acquisition plan: cubic calibration volumes (Figs. 8–9) turned into joint targets by
//! inverse kinematics on the nominal model, every point checked before the first move.

use anyhow::bail;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robcal_sdk::kinematics::ik::{IkError, IkOptions, inverse_kinematics};
use robcal_sdk::kinematics::rotation_from_fixed_xyz;
use robcal_sdk::model::RobotModelFile;

use crate::job::{CubePattern, Job, Volume};

/// What an acquired point is for: the planned roles, and the three ways a validation target
/// is sent to the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Role {
    /// Used to identify the region's parameters.
    Calibration,
    /// Used only to evaluate the region's model (Eq. 8).
    HeldOut,
    /// A validation target sent as it is (nominal inverse kinematics).
    ValidationNominal,
    /// A validation target compensated by the linearised pose redefinition (Eq. 7).
    ValidationCompensated,
    /// A validation target compensated by the iterated pose redefinition.
    ValidationIterated,
}

impl Role {
    /// Name used in files (`calibration`, `held-out`, `validation-nominal`, …).
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Calibration => "calibration",
            Role::HeldOut => "held-out",
            Role::ValidationNominal => "validation-nominal",
            Role::ValidationCompensated => "validation-compensated",
            Role::ValidationIterated => "validation-iterated",
        }
    }
}

/// One planned point.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedPoint {
    /// Position in the acquisition order, from 0.
    pub index: usize,
    /// The volume it belongs to.
    pub region: String,
    /// Calibration or held-out.
    pub role: Role,
    /// The TCP target in the nominal model's base frame (mm).
    pub target: Isometry3<f64>,
    /// Model joints from nominal IK (rad / mm).
    pub joints: Vec<f64>,
}

/// Validation targets of one region (poses in the nominal base frame, mm).
#[derive(Debug, Clone, PartialEq)]
pub struct ValidationTargets {
    /// The region.
    pub region: String,
    /// Target poses.
    pub targets: Vec<Isometry3<f64>>,
}

/// The whole plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Calibration and held-out points in acquisition order.
    pub points: Vec<PlannedPoint>,
    /// Validation targets per region (empty without a `[validation]` section).
    pub validation: Vec<ValidationTargets>,
}

/// Positions of a cube's pattern around its centre (mm).
pub fn cube_points(center: [f64; 3], side: f64, pattern: CubePattern) -> Vec<Point3<f64>> {
    let h = side / 2.0;
    let c = Vector3::from(center);
    let levels = [-h, 0.0, h];
    let mut out = Vec::new();
    for &x in &levels {
        for &y in &levels {
            for &z in &levels {
                let zeros = [x, y, z].iter().filter(|v| **v == 0.0).count();
                let keep = match pattern {
                    CubePattern::Grid27 => true,
                    CubePattern::Edges12 => zeros == 1,
                };
                if keep {
                    out.push(Point3::from(c + Vector3::new(x, y, z)));
                }
            }
        }
    }
    out
}

/// Uniformly random positions inside a cube (mm).
fn random_points(volume: &Volume, count: usize, rng: &mut ChaCha8Rng) -> Vec<Point3<f64>> {
    let h = volume.side / 2.0;
    (0..count)
        .map(|_| {
            let v = Vector3::new(
                rng.random_range(-h..=h),
                rng.random_range(-h..=h),
                rng.random_range(-h..=h),
            );
            Point3::from(Vector3::from(volume.center) + v)
        })
        .collect()
}

/// Tilts `base` by a random rotation of up to `spread` rad about a random axis.
fn tilt(base: UnitQuaternion<f64>, spread: f64, rng: &mut ChaCha8Rng) -> UnitQuaternion<f64> {
    if spread <= 0.0 {
        return base;
    }
    let axis = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    );
    let angle = rng.random_range(-spread..=spread);
    match nalgebra::Unit::try_new(axis, 1e-9) {
        Some(axis) => base * UnitQuaternion::from_axis_angle(&axis, angle),
        None => base,
    }
}

/// Builds the plan of a job for a model: every point solved by IK on the nominal model and
/// checked against the joint limits. An unreachable point is an error naming it.
pub fn make_plan(job: &Job, model: &RobotModelFile) -> anyhow::Result<Plan> {
    let chain = model.chain();
    let n = chain.joint_count();
    let kinds = chain.joint_kinds();
    let mut seed = match &job.plan.ik_seed {
        Some(s) if s.len() != n => bail!(
            "{}: [plan] ik_seed has {} values; the robot has {n} joints",
            job.path.display(),
            s.len()
        ),
        Some(s) => crate::io::units::joints_from_file(s, &kinds),
        None => vec![0.0; n],
    };
    let start_seed = seed.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(job.job.seed);
    let options = IkOptions::default();
    let mut points = Vec::new();
    let mut validation = Vec::new();
    for volume in &job.volumes {
        let [rx, ry, rz] = volume
            .orientation
            .unwrap_or(job.plan.orientation)
            .map(f64::to_radians);
        let orientation = rotation_from_fixed_xyz(rx, ry, rz);
        let spread = job.plan.orientation_spread.to_radians();
        let calibration = cube_points(volume.center, volume.side, volume.pattern()?);
        let held_out = random_points(volume, job.plan.held_out, &mut rng);
        let roles = calibration
            .iter()
            .map(|p| (*p, Role::Calibration))
            .chain(held_out.iter().map(|p| (*p, Role::HeldOut)));
        for (k, (position, role)) in roles.enumerate() {
            let target = Isometry3::from_parts(
                Translation3::from(position.coords),
                tilt(orientation, spread, &mut rng),
            );
            let joints = solve(chain, &target, &seed, &start_seed, &options).map_err(|e| {
                anyhow::anyhow!(
                    "{}: volume `{}`, {} point {} at ({:.1}, {:.1}, {:.1}) mm is not reachable: {e}",
                    job.path.display(),
                    volume.name,
                    role.as_str(),
                    k + 1,
                    position.x,
                    position.y,
                    position.z
                )
            })?;
            seed = joints.clone();
            points.push(PlannedPoint {
                index: points.len(),
                region: volume.name.clone(),
                role,
                target,
                joints,
            });
        }
        if let Some(v) = &job.validation {
            let targets = random_points(volume, v.points, &mut rng)
                .into_iter()
                .map(|p| {
                    Isometry3::from_parts(
                        Translation3::from(p.coords),
                        tilt(orientation, spread, &mut rng),
                    )
                })
                .collect::<Vec<_>>();
            for (k, t) in targets.iter().enumerate() {
                solve(chain, t, &seed, &start_seed, &options).map_err(|e| {
                    anyhow::anyhow!(
                        "{}: volume `{}`, validation target {} is not reachable: {e}",
                        job.path.display(),
                        volume.name,
                        k + 1
                    )
                })?;
            }
            validation.push(ValidationTargets {
                region: volume.name.clone(),
                targets,
            });
        }
    }
    Ok(Plan { points, validation })
}

/// IK from the previous solution, falling back to the plan's start seed.
fn solve(
    chain: &robcal_sdk::kinematics::Chain,
    target: &Isometry3<f64>,
    seed: &[f64],
    start: &[f64],
    options: &IkOptions,
) -> Result<Vec<f64>, IkError> {
    inverse_kinematics(chain, target, seed, &[], options)
        .or_else(|_| inverse_kinematics(chain, target, start, &[], options))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_patterns_have_the_papers_counts() {
        let grid = cube_points([0.0; 3], 600.0, CubePattern::Grid27);
        assert_eq!(grid.len(), 27);
        let edges = cube_points([0.0; 3], 600.0, CubePattern::Edges12);
        assert_eq!(edges.len(), 12);
        for p in &edges {
            // An edge midpoint: one coordinate at the centre, two on the faces.
            let on_face = p
                .coords
                .iter()
                .filter(|v| (v.abs() - 300.0).abs() < 1e-12)
                .count();
            assert_eq!(on_face, 2);
        }
    }
}
