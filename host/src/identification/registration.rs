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
/// calibration of `model` on `observations` registers: the model as given (δ = 0) placed onto
/// the measured TCP positions by a rigid registration of its base alone ([`seed_base`]),
/// composed with the model's own `[controller_frame]` (identity in a nominal model, whose base
/// frame is the controller's). When the base is not free (a refit that keeps it), the model's
/// own frame.
///
/// This is the one definition `robcal identify --output`, a job's `calibrated*.toml` and so
/// `robcal compensate` use: the frame in which the controller's own model, as it runs, best
/// matches the measured robot. It is neither the calibrated base, which absorbs part of the
/// link errors the data cannot tell apart from it, nor a registration that also fits the tool
/// point, which the controller does not know.
pub fn registered_controller_frame(
    model: &RobotModelFile,
    observations: &[Observation],
) -> Isometry3<f64> {
    let given = model
        .controller_frame()
        .map(|f| f.isometry())
        .unwrap_or_else(Isometry3::identity);
    let chain = model.chain();
    let zeros = vec![0.0; chain.error_parameters().len()];
    match seed_base(chain, observations, &zeros) {
        Some(registered) => base_of(model, &registered) * base_of(model, &[]).inverse() * given,
        None => given,
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::irb2000_path;
    use robcal_sdk::kinematics::rotation_from_fixed_xyz;
    use robcal_sdk::model::ControllerFrame;

    /// Observations of the nominal IRB2000 standing at `base` in the measuring frame, with its
    /// tool point `tool_error` (mm, flange frame) off nominal.
    fn observations(
        model: &RobotModelFile,
        base: &Isometry3<f64>,
        tool_error: [f64; 3],
    ) -> Vec<Observation> {
        let chain = model.chain();
        let tool = tool_point_parameters(chain);
        let mut delta = vec![0.0; chain.error_parameters().len()];
        for (&i, e) in tool.iter().zip(tool_error) {
            delta[i] = e;
        }
        [
            [0.1, 0.2, -0.1, 0.3, 0.6, 0.2],
            [-0.4, 0.1, 0.2, -0.5, 0.9, 1.0],
            [0.5, -0.2, 0.3, 1.2, -0.7, -0.4],
            [0.0, 0.4, -0.3, 0.0, 1.1, 0.0],
            [0.8, 0.0, 0.1, -1.0, 0.5, 2.0],
        ]
        .iter()
        .map(|q| Observation {
            joints: q.to_vec(),
            position: Point3::from((base * chain.forward(q, &delta)).translation.vector),
            orientation: None,
            sigma: None,
            rotation_sigma: None,
            line: 0,
        })
        .collect()
    }

    fn base() -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(2000.0, 300.0, -400.0),
            rotation_from_fixed_xyz(
                0.2f64.to_radians(),
                -0.1f64.to_radians(),
                45f64.to_radians(),
            ),
        )
    }

    #[test]
    fn the_frame_of_an_exact_nominal_robot_is_its_placement_composed_with_the_given_frame() {
        let model = crate::io::load_robot(&irb2000_path()).unwrap();
        let frame = registered_controller_frame(&model, &observations(&model, &base(), [0.0; 3]));
        assert!((frame.translation.vector - base().translation.vector).norm() < 1e-9);
        assert!(frame.rotation.angle_to(&base().rotation) < 1e-12);

        // A calibrated model calibrated again: the given frame is composed on the right.
        let given = Isometry3::from_parts(
            Translation3::new(5.0, -3.0, 1.0),
            rotation_from_fixed_xyz(0.0, 0.0, 2f64.to_radians()),
        );
        let calibrated = model.with_controller_frame(Some(ControllerFrame::from_isometry(&given)));
        let again =
            registered_controller_frame(&calibrated, &observations(&model, &base(), [0.0; 3]));
        let expected = base() * given;
        assert!((again.translation.vector - expected.translation.vector).norm() < 1e-9);
        assert!(again.rotation.angle_to(&expected.rotation) < 1e-9);

        // A refit that keeps the base keeps the given frame.
        let kept = calibrated.with_identified(&["6.Tz".to_string()]).unwrap();
        assert_eq!(
            registered_controller_frame(&kept, &observations(&model, &base(), [0.0; 3])),
            calibrated.controller_frame().unwrap().isometry()
        );
    }

    /// The frame is the nominal model's base fitted alone: a tool point 1 mm off nominal moves
    /// it (the controller runs the nominal tool), where a base-and-tool registration would not.
    #[test]
    fn the_frame_registers_the_base_alone_and_not_the_tool_point() {
        let model = crate::io::load_robot(&irb2000_path()).unwrap();
        let obs = observations(&model, &base(), [0.6, -0.5, 0.6]);
        let frame = registered_controller_frame(&model, &obs);
        let chain = model.chain();
        let zeros = vec![0.0; chain.error_parameters().len()];
        let base_only = seed_base(chain, &obs, &zeros).unwrap();
        let with_tool = seed_base_and_tool(chain, &obs, &zeros).unwrap();
        let of = |d: &[f64]| base_of(&model, d) * base_of(&model, &[]).inverse();
        assert_eq!(frame, of(&base_only));
        let shift = (of(&with_tool).translation.vector - frame.translation.vector).norm();
        assert!(
            shift > 0.1,
            "the two registrations differ by {shift} mm only"
        );
    }
}
