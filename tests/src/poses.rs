//! Pose sets of the identification tests: where the robot stands, the tool pointing down,
//! joints that reach points with the tool tilted, random points in a cube.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use robcal_sdk::kinematics::rotation_from_fixed_xyz;
use robcal_sdk::model::RobotModelFile;
use robcal_virtual_cell::synthetic::joints_for_points;

/// The robot's base 2 m away, turned 45°.
pub fn far_base() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(2000.0, 300.0, -400.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 45f64.to_radians()),
    )
}

/// The tool pointing down (fixed-axis XYZ 0°, 90°, 0°).
pub fn tool_down() -> UnitQuaternion<f64> {
    rotation_from_fixed_xyz(0.0, 90f64.to_radians(), 0.0)
}

/// Model joints reaching `points` with the tool down, tilted per point by up to `tilt` (rad)
/// about an axis that turns from point to point (`seed` shifts the sequence); each IK starts
/// from the previous point's joints. Points the IK does not reach are left out.
pub fn joints(
    model: &RobotModelFile,
    points: &[Point3<f64>],
    tilt: f64,
    seed: u64,
) -> Vec<Vec<f64>> {
    let chain = model.chain();
    let opts = robcal_sdk::kinematics::ik::IkOptions::default();
    let mut q = vec![0.0, 0.0, 0.0, 0.0, 0.5, 0.0];
    let mut out = Vec::new();
    for (i, p) in points.iter().enumerate() {
        let k = (i as f64 + seed as f64 * 0.37) * 2.399;
        let axis = Vector3::new(k.cos(), k.sin(), (k * 0.7).cos());
        let r = tool_down()
            * UnitQuaternion::from_scaled_axis(axis.normalize() * tilt * (k * 1.3).sin());
        if let Ok(sol) = joints_for_points(chain, &[*p], &r, &q, &opts) {
            q = sol[0].clone();
            out.push(q.clone());
        }
    }
    out
}

/// `n` points uniform in the axis-aligned cube of `side` (mm) about `center`, from `seed`.
pub fn random_points_in_cube(
    center: Point3<f64>,
    side: f64,
    n: usize,
    seed: u64,
) -> Vec<Point3<f64>> {
    // A small LCG keeps the tests free of extra dependencies and reproducible.
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    (0..n)
        .map(|_| center + Vector3::new(next(), next(), next()) * side)
        .collect()
}

/// The mean of `v`.
pub fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}
