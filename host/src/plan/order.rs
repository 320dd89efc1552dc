//! The move order: nearest neighbour in joint space, so consecutive points are near.

use robcal_sdk::kinematics::ik::joint_distance;

/// An order of `joints` (indices) starting at the one nearest `start`, each next the nearest
/// unvisited one (largest joint difference, rad / mm).
pub fn nearest_neighbour(joints: &[Vec<f64>], start: &[f64]) -> Vec<usize> {
    let mut left: Vec<usize> = (0..joints.len()).collect();
    let mut order = Vec::with_capacity(joints.len());
    let mut at = start.to_vec();
    while !left.is_empty() {
        let (pos, _) = left
            .iter()
            .enumerate()
            .map(|(p, &i)| (p, joint_distance(&joints[i], &at)))
            .fold((0, f64::INFINITY), |b, x| if x.1 < b.1 { x } else { b });
        let i = left.remove(pos);
        at = joints[i].clone();
        order.push(i);
    }
    order
}

/// Total joint travel of visiting `joints` in `order` from `start` (Σ largest joint
/// difference per move, rad / mm).
pub fn travel(joints: &[Vec<f64>], order: &[usize], start: &[f64]) -> f64 {
    let mut at = start;
    let mut sum = 0.0;
    for &i in order {
        sum += joint_distance(&joints[i], at);
        at = &joints[i];
    }
    sum
}
