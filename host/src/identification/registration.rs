//! Rigid registration of the base link: the closed-form start of every fit, and the
//! "before calibration" reference (nominal model, base placed by registration).

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use robcal_sdk::kinematics::registration::kabsch;
use robcal_sdk::kinematics::{Chain, StepKind, intrinsic_xyz_from_rotation};
use robcal_sdk::model::RobotModelFile;

use super::Observation;

/// Whether the chain's first link is a full base link `Tx Ty Tz Rx Ry Rz`, all identified.
fn base_is_free(chain: &Chain) -> bool {
    let Some(base) = chain.links.first() else {
        return false;
    };
    base.joint.is_none()
        && base.steps.len() == 6
        && base
            .steps
            .iter()
            .zip(StepKind::ALL)
            .all(|(s, k)| s.kind == k && s.identify)
}

/// Seeds the base link's δ from a rigid registration of the model's predicted TCP positions
/// (at `delta`) onto the measured ones, so a robot standing anywhere in the measuring frame
/// starts close. Returns `None` (δ unchanged) when the base is not a free 6-step link or the
/// points do not determine a rotation.
pub fn seed_base(chain: &Chain, observations: &[Observation], delta: &[f64]) -> Option<Vec<f64>> {
    if !base_is_free(chain) {
        return None;
    }
    let predicted: Vec<Point3<f64>> = observations
        .iter()
        .map(|o| Point3::from(chain.forward(&o.joints, delta).translation.vector))
        .collect();
    let measured: Vec<Point3<f64>> = observations.iter().map(|o| o.position).collect();
    let registration = kabsch(&predicted, &measured).ok()?;
    // New base = registration · current base; decompose into Tx Ty Tz Rx Ry Rz.
    let base = &chain.links[0];
    let value = |i: usize| base.steps[i].value + delta[i];
    let current = Isometry3::from_parts(
        Translation3::new(value(0), value(1), value(2)),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), value(3))
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), value(4))
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), value(5)),
    );
    let new = registration * current;
    let angles = intrinsic_xyz_from_rotation(&new.rotation);
    let t = new.translation.vector;
    let mut seeded = delta.to_vec();
    let target = [t.x, t.y, t.z, angles[0], angles[1], angles[2]];
    for i in 0..6 {
        seeded[i] = target[i] - base.steps[i].value;
    }
    Some(seeded)
}

/// Where a calibration starts, and its "before" reference: δ = 0 with the base registered
/// (`base`) and the tool point with it (`tool`); zeros when the base is not seeded or
/// not a free link.
pub fn start_delta(
    chain: &Chain,
    observations: &[Observation],
    base: bool,
    tool: bool,
) -> Vec<f64> {
    let zeros = vec![0.0; chain.error_parameter_count()];
    match (base, tool) {
        (true, true) => seed_base_and_tool(chain, observations, &zeros),
        (true, false) => seed_base(chain, observations, &zeros),
        _ => None,
    }
    .unwrap_or(zeros)
}

/// The base link's transform of a model at δ (the first link, which holds no joint); the
/// nominal base for an empty δ.
pub fn base_of(model: &RobotModelFile, delta: &[f64]) -> Isometry3<f64> {
    let chain = model.chain();
    let base = Chain::new(chain.links.iter().take(1).cloned().collect());
    let d: Vec<f64> = if delta.is_empty() {
        vec![]
    } else {
        delta[..base.error_parameters().len()].to_vec()
    };
    base.forward(&[], &d)
}

/// The controller's base frame in the measuring frame (measuring ← controller) that a
/// calibration of `model` registered: the rigid motion that places the model as given onto the
/// data (its base at `reference_delta`, the nominal model with only the base registered) composed
/// with the model's own `[controller_frame]` (identity in a nominal model, where the model's
/// base frame is the controller's).
///
/// This is the transform the compensator needs: the base registered *alone*, not the calibrated
/// base, which absorbs part of the link errors that the data cannot tell apart from it.
pub fn registered_controller_frame(
    model: &RobotModelFile,
    reference_delta: &[f64],
) -> Isometry3<f64> {
    let given = model
        .controller_frame()
        .map(|f| f.isometry())
        .unwrap_or_else(Isometry3::identity);
    base_of(model, reference_delta) * base_of(model, &[]).inverse() * given
}

/// Indices into δ of the tool point: the identified translation steps of the last link. The
/// TCP position is affine in them (a translation step's δ moves the TCP by a fixed rotation
/// of its axis at each pose).
pub fn tool_point_parameters(chain: &Chain) -> Vec<usize> {
    let last = chain.links.len().saturating_sub(1);
    chain
        .error_parameters()
        .iter()
        .enumerate()
        .filter(|(_, p)| p.link == last && !p.kind.is_rotation())
        .map(|(i, _)| i)
        .collect()
}

/// Registration of an unknown base and tool point (closed form, alternated): Kabsch for the
/// base, then linear least squares for the tool point (the TCP is affine in it), until the
/// tool point moves less than 1 µm (at most 100 times).
/// Returns δ with only those parameters changed; `None` when the base is not free.
pub fn seed_base_and_tool(
    chain: &Chain,
    observations: &[Observation],
    delta: &[f64],
) -> Option<Vec<f64>> {
    let tool = tool_point_parameters(chain);
    let mut d = seed_base(chain, observations, delta)?;
    if tool.is_empty() {
        return Some(d);
    }
    for _ in 0..100 {
        let m = 3 * observations.len();
        let mut j = nalgebra::DMatrix::zeros(m, tool.len());
        let mut r = nalgebra::DVector::zeros(m);
        for (k, o) in observations.iter().enumerate() {
            let (pose, jac) = chain.parameter_jacobian(&o.joints, &d);
            for axis in 0..3 {
                r[3 * k + axis] = o.position[axis] - pose.translation.vector[axis];
                for (c, &i) in tool.iter().enumerate() {
                    j[(3 * k + axis, c)] = jac[(axis, i)];
                }
            }
        }
        let step = j.svd(true, true).solve(&r, 1e-12).ok()?;
        for (c, &i) in tool.iter().enumerate() {
            d[i] += step[c];
        }
        d = seed_base(chain, observations, &d)?;
        if step.norm() < 1e-3 {
            break;
        }
    }
    Some(d)
}
