//! The order of preference over the error parameters for one pose set: the model's
//! (`representatives`, then tool point, tool orientation, joint offsets, link parameters,
//! base), except where the tool keeps one orientation.
//!
//! At one tool orientation a tool point offset and a base translation move the TCP alike, and
//! only the tool's turns tell them apart. Kept in their place, the tool point takes the base
//! registration's error (millimetres, from a nominal model's rotation fitted 2 m away) and
//! carries it, turned, to every other orientation: compensated targets there would move by
//! tens of millimetres. So where the tool turns less than [`MIN_TOOL_TURN`] about every
//! direction and the model states no order of its own, the tool point comes last: the base
//! (or a link translation it shares a direction with) takes the offset and the tool point
//! stays nominal.

use robcal_sdk::kinematics::{Chain, ParameterRole};
use robcal_sdk::model::RobotModelFile;

use super::registration::tool_point_parameters;

/// The RMS turn of the tool (rad) below which a pose set counts as one tool orientation:
/// 0.01 rad (0.57°). With 0.05 mm noise on 12 points such a spread places the tool point
/// apart from the base no better than ±1.4 mm, more than the errors a calibration looks for.
pub const MIN_TOOL_TURN: f64 = 0.01;

/// The largest RMS turn of the tool (rad) over the model joints `poses`, about any direction:
/// the largest singular value of the tool point's TCP columns, less their means over the
/// poses, over √(poses). 0 without a tool point or with fewer than two poses.
pub fn tool_turn(chain: &Chain, poses: &[Vec<f64>]) -> f64 {
    let tool = tool_point_parameters(chain);
    if tool.is_empty() || poses.len() < 2 {
        return 0.0;
    }
    let delta = vec![0.0; chain.error_parameter_count()];
    let mut j = nalgebra::DMatrix::zeros(3 * poses.len(), tool.len());
    for (k, q) in poses.iter().enumerate() {
        let (_, jac) = chain.parameter_jacobian(q, &delta);
        for axis in 0..3 {
            for (c, &i) in tool.iter().enumerate() {
                j[(3 * k + axis, c)] = jac[(axis, i)];
            }
        }
    }
    let n = poses.len() as f64;
    for axis in 0..3 {
        for c in 0..tool.len() {
            let mean = (0..poses.len()).map(|k| j[(3 * k + axis, c)]).sum::<f64>() / n;
            for k in 0..poses.len() {
                j[(3 * k + axis, c)] -= mean;
            }
        }
    }
    let largest = j.singular_values().iter().copied().fold(0.0, f64::max);
    largest / n.sqrt()
}

/// Whether the model joints `poses` hold the tool at one orientation: it turns less than
/// [`MIN_TOOL_TURN`] about every direction.
pub fn one_tool_orientation(chain: &Chain, poses: &[Vec<f64>]) -> bool {
    tool_turn(chain, poses) < MIN_TOOL_TURN
}

/// The order of preference (indices into δ) over `model`'s error parameters: the model's, the
/// tool point moved last at `one_orientation` (see [`one_tool_orientation`]) when the model
/// states no `representatives`.
pub fn preference(model: &RobotModelFile, one_orientation: bool) -> Vec<usize> {
    let order = model.representative_order();
    let chain = model.chain();
    if !model.representatives().is_empty() || !one_orientation {
        return order;
    }
    let roles = ParameterRole::of(chain);
    let (tool, mut moved): (Vec<usize>, Vec<usize>) = order
        .into_iter()
        .partition(|&i| roles[i] == ParameterRole::ToolPoint);
    moved.extend(tool);
    moved
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::irb2000_path;

    /// At one tool orientation the tool point comes last, after the base; with the tool turned
    /// it stays first.
    #[test]
    fn the_tool_point_comes_last_only_at_one_tool_orientation() {
        use robcal_sdk::kinematics::ik::{IkOptions, inverse_kinematics};
        use robcal_sdk::kinematics::rotation_from_fixed_xyz;
        let model = crate::io::load_robot(&irb2000_path()).unwrap();
        let chain = model.chain();
        let names = model.parameter_names();
        let poses = |tilt_deg: f64| -> Vec<Vec<f64>> {
            let mut q = vec![0.0, 0.0, 0.0, 0.0, 0.5, 0.0];
            let mut out = Vec::new();
            for (k, (x, z)) in [
                (900.0, 700.0),
                (1200.0, 900.0),
                (1000.0, 1100.0),
                (1300.0, 600.0),
            ]
            .iter()
            .enumerate()
            {
                let t = tilt_deg.to_radians() * if k.is_multiple_of(2) { 1.0 } else { -1.0 };
                let r = rotation_from_fixed_xyz(t, 90f64.to_radians() + t, 0.0);
                let target = nalgebra::Isometry3::from_parts(
                    nalgebra::Translation3::new(*x, 100.0 * k as f64, *z),
                    r,
                );
                q = inverse_kinematics(chain, &target, &q, &[], &IkOptions::default()).unwrap();
                out.push(q.clone());
            }
            out
        };
        let position = |order: &[usize], name: &str| {
            order
                .iter()
                .position(|&i| names[i] == name)
                .unwrap_or_else(|| panic!("{name}"))
        };
        let fixed = poses(0.0);
        assert!(
            tool_turn(chain, &fixed) < 1e-9,
            "{}",
            tool_turn(chain, &fixed)
        );
        assert!(one_tool_orientation(chain, &fixed));
        let order = preference(&model, true);
        assert!(position(&order, "B.Tx") < position(&order, "6.Tx"));
        assert!(position(&order, "B.Tz") < position(&order, "6.Tz"));
        assert!(position(&order, "1.Tz") < position(&order, "6.Tz"));
        assert_eq!(order.last().map(|&i| names[i].as_str()), Some("6.Tz"));
        let turned = poses(10.0);
        assert!(!one_tool_orientation(chain, &turned));
        assert_eq!(preference(&model, false), model.representative_order());
    }
}
