//! Sets of joint vectors to measure at: random within the limits, or the paper's cubic
//! calibration volumes (Figs. 8–9) converted to joints by inverse kinematics.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robcal_sdk::kinematics::Chain;
use robcal_sdk::kinematics::ik::{IkOptions, inverse_kinematics};
use robcal_sdk::{Error, Result};

/// `count` joint vectors drawn uniformly within `chain`'s joint limits (rad / mm), seeded.
pub fn random_joints(chain: &Chain, count: usize, seed: u64) -> Vec<Vec<f64>> {
    let limits = chain.joint_limits();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            limits
                .iter()
                .map(|&(lo, hi)| lo + (hi - lo) * rng.random::<f64>())
                .collect()
        })
        .collect()
}

/// How calibration points are laid out on a cube (the paper's Figs. 8–9).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CubeLayout {
    /// 3×3×3 grid: corners, edge midpoints, face centres and the centre (27 points).
    Grid27,
    /// The midpoints of the 12 edges.
    EdgeMidpoints12,
}

/// The points of a cube of edge `edge` (mm) centred on `center`, axis-aligned in the frame of
/// `center`, in a fixed order.
pub fn cube_points(center: &Point3<f64>, edge: f64, layout: CubeLayout) -> Vec<Point3<f64>> {
    let h = 0.5 * edge;
    let mut out = Vec::new();
    for i in -1..=1 {
        for j in -1..=1 {
            for k in -1..=1 {
                let zeros = [i, j, k].iter().filter(|&&c| c == 0).count();
                let keep = match layout {
                    CubeLayout::Grid27 => true,
                    CubeLayout::EdgeMidpoints12 => zeros == 1,
                };
                if keep {
                    out.push(center + Vector3::new(i as f64, j as f64, k as f64) * h);
                }
            }
        }
    }
    out
}

/// Joint vectors that put the TCP of `chain` (nominal, no δ) at each of `points` (mm, robot
/// base frame) with the fixed `orientation`, by inverse kinematics from `seed`.
pub fn joints_for_points(
    chain: &Chain,
    points: &[Point3<f64>],
    orientation: &UnitQuaternion<f64>,
    seed: &[f64],
    options: &IkOptions,
) -> Result<Vec<Vec<f64>>> {
    points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let target = Isometry3::from_parts(Translation3::from(p.coords), *orientation);
            inverse_kinematics(chain, &target, seed, &[], options).map_err(|e| {
                Error::Invalid(format!(
                    "point {} at ({:.3}, {:.3}, {:.3}) mm: no joint solution: {e}",
                    i + 1,
                    p.x,
                    p.y,
                    p.z
                ))
            })
        })
        .collect()
}

/// A cube of edge `edge` (mm) centred on the TCP position of `chain` at `center_joints`,
/// with the TCP orientation held at that pose's, as joint vectors (IK seeded at
/// `center_joints`).
pub fn cube_joints(
    chain: &Chain,
    center_joints: &[f64],
    edge: f64,
    layout: CubeLayout,
) -> Result<Vec<Vec<f64>>> {
    if center_joints.len() != chain.joint_count() {
        return Err(Error::Invalid(format!(
            "cube centre: {} joint values for a robot with {} joints",
            center_joints.len(),
            chain.joint_count()
        )));
    }
    let center = chain.forward(center_joints, &[]);
    let points = cube_points(&Point3::from(center.translation.vector), edge, layout);
    joints_for_points(
        chain,
        &points,
        &center.rotation,
        center_joints,
        &IkOptions::default(),
    )
}
