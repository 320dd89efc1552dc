//! Tests of the chain mathematics on the IRB2000 of Table 1, built in code (the TOML model is
//! checked against the same values in `model` tests).

use std::f64::consts::FRAC_PI_2;

use nalgebra::{Isometry3, Matrix6xX, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;

fn deg(x: f64) -> f64 {
    x.to_radians()
}

/// Table 1, with its 25 δ, joint on each link's first Rz.
pub(crate) fn irb2000() -> Chain {
    use StepKind::*;
    let lim = |a: f64, b: f64| (deg(a), deg(b));
    let mut tool = Link::from_steps(
        "6",
        &[
            (Rz, 0.0),
            (Tx, 0.0),
            (Ty, 0.0),
            (Tz, 100.0),
            (Rx, 0.0),
            (Ry, -FRAC_PI_2),
            (Rz, 0.0),
        ],
    )
    .with_joint(JointKind::Revolute, lim(-200.0, 200.0))
    .identifying(&[Tx, Ty, Tz]);
    tool.steps[0].name = "6.theta".into();
    Chain::new(vec![
        Link::frame("B", [0.0; 6]).identifying(&[Tx, Ty, Tz, Rx, Ry, Rz]),
        Link::dh("0", 0.0, 0.0, 0.0, 0.0),
        Link::dh("1", 0.0, 750.0, 0.0, -FRAC_PI_2)
            .with_joint(JointKind::Revolute, lim(-179.0, 179.0))
            .identifying(&[Tz, Tx, Rx]),
        Link::hm("2", -FRAC_PI_2, 710.0, 0.0, 0.0)
            .with_joint(JointKind::Revolute, lim(-100.0, 110.0))
            .identifying(&[Tx, Ry, Rx, Rz]),
        Link::dh("3", std::f64::consts::PI, 0.0, -125.0, FRAC_PI_2)
            .with_joint(JointKind::Revolute, lim(-60.0, 65.0))
            .identifying(&[Tx, Tz, Rx, Rz]),
        Link::dh("4", 0.0, 850.0, 0.0, -FRAC_PI_2)
            .with_joint(JointKind::Revolute, lim(-200.0, 200.0))
            .identifying(&[Tz, Rx, Rz]),
        Link::dh("5", 0.0, 0.0, 0.0, FRAC_PI_2)
            .with_joint(JointKind::Revolute, lim(-120.0, 120.0))
            .identifying(&[Rx, Rz]),
        tool,
    ])
}

/// A SCARA with a prismatic joint: tests a chain that is not the IRB2000.
pub(crate) fn scara() -> Chain {
    use StepKind::*;
    Chain::new(vec![
        Link::frame("B", [10.0, -5.0, 2.0, 0.01, -0.02, 0.03])
            .identifying(&[Tx, Ty, Tz, Rx, Ry, Rz]),
        Link::dh("1", 0.0, 400.0, 350.0, 0.0)
            .with_joint(JointKind::Revolute, (deg(-130.0), deg(130.0)))
            .identifying(&[Tx, Rx, Rz]),
        Link::dh("2", 0.0, 0.0, 300.0, std::f64::consts::PI)
            .with_joint(JointKind::Revolute, (deg(-145.0), deg(145.0)))
            .identifying(&[Tx, Rx, Rz]),
        Link::dh("3", 0.0, 0.0, 0.0, 0.0)
            .with_joint(JointKind::Prismatic, (0.0, 200.0))
            .identifying(&[Tz]),
        Link::dh("4", 0.0, 0.0, 0.0, 0.0)
            .with_joint(JointKind::Revolute, (deg(-360.0), deg(360.0)))
            .identifying(&[Rz]),
        Link::frame("T", [0.0, 0.0, 50.0, 0.0, 0.0, 0.0]).identifying(&[Tx, Ty, Tz]),
    ])
}

pub(crate) fn random_joints(chain: &Chain, rng: &mut ChaCha8Rng) -> Vec<f64> {
    chain
        .joint_limits()
        .into_iter()
        .map(|(lo, hi)| rng.random_range(lo..hi))
        .collect()
}

fn random_delta(chain: &Chain, rng: &mut ChaCha8Rng) -> Vec<f64> {
    chain
        .error_parameters()
        .iter()
        .map(|p| {
            if p.kind.is_rotation() {
                rng.random_range(-0.01..0.01)
            } else {
                rng.random_range(-2.0..2.0)
            }
        })
        .collect()
}

#[test]
fn irb2000_has_25_error_parameters_and_6_joints() {
    let chain = irb2000();
    let names: Vec<String> = chain
        .error_parameters()
        .into_iter()
        .map(|p| p.name)
        .collect();
    assert_eq!(names.len(), 25);
    assert_eq!(chain.joint_count(), 6);
    assert_eq!(
        &names[..7],
        &["B.Tx", "B.Ty", "B.Tz", "B.Rx", "B.Ry", "B.Rz", "1.Tz"]
    );
    assert_eq!(&names[22..], &["6.Tx", "6.Ty", "6.Tz"]);
}

#[test]
fn irb2000_check_pose_at_zero() {
    let pose = irb2000().forward(&[0.0; 6], &[]);
    let p = pose.translation.vector;
    assert!(
        (p - Vector3::new(950.0, 0.0, 1585.0)).norm() < 1e-3,
        "TCP at q=0: {p}"
    );
    // With the base's orientation.
    assert!(
        pose.rotation.angle() < 1e-9,
        "orientation at q=0: {:?}",
        pose.rotation
    );
}

#[test]
fn irb2000_check_pose_at_second_configuration() {
    let q: Vec<f64> = [30.0, -20.0, 15.0, 45.0, 60.0, -90.0].map(deg).to_vec();
    let p = irb2000().forward(&q, &[]).translation.vector;
    let expected = Vector3::new(530.7249, 377.1248, 1559.1420);
    assert!(
        (p - expected).norm() < 1e-3,
        "TCP: {p}, expected {expected}"
    );
}

#[test]
fn zero_delta_equals_empty_delta_and_with_delta_folds() {
    let chain = irb2000();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let q = random_joints(&chain, &mut rng);
    let delta = random_delta(&chain, &mut rng);
    let a = chain.forward(&q, &[]);
    let b = chain.forward(&q, &[0.0; 25]);
    assert!((a.translation.vector - b.translation.vector).norm() < 1e-12);
    let c = chain.forward(&q, &delta);
    let d = chain.with_delta(&delta).forward(&q, &[]);
    assert!((c.translation.vector - d.translation.vector).norm() < 1e-9);
    assert!((c.rotation.angle_to(&d.rotation)) < 1e-12);
    assert!((a.translation.vector - c.translation.vector).norm() > 1.0);
}

/// Column-wise central differences of the pose w.r.t. `x`, with the orientation difference as
/// a world-frame rotation vector.
fn central_difference(
    n: usize,
    h: f64,
    pose_at: impl Fn(usize, f64) -> Isometry3<f64>,
) -> Matrix6xX<f64> {
    let mut out = Matrix6xX::zeros(n);
    for k in 0..n {
        let plus = pose_at(k, h);
        let minus = pose_at(k, -h);
        let dp = (plus.translation.vector - minus.translation.vector) / (2.0 * h);
        let dw = (plus.rotation * minus.rotation.inverse()).scaled_axis() / (2.0 * h);
        out.fixed_view_mut::<3, 1>(0, k).copy_from(&dp);
        out.fixed_view_mut::<3, 1>(3, k).copy_from(&dw);
    }
    out
}

fn assert_columns_close(analytic: &Matrix6xX<f64>, numeric: &Matrix6xX<f64>, what: &str) {
    for k in 0..analytic.ncols() {
        let a = analytic.column(k);
        let n = numeric.column(k);
        let scale = n.norm().max(1.0);
        let err = (a - n).norm() / scale;
        assert!(
            err < 1e-6,
            "{what} column {k}: analytic {a}, numeric {n}, rel err {err:e}"
        );
    }
}

fn check_jacobians(chain: &Chain, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..20 {
        let q = random_joints(chain, &mut rng);
        let delta = random_delta(chain, &mut rng);
        let (pose, jp) = chain.parameter_jacobian(&q, &delta);
        let fk = chain.forward(&q, &delta);
        assert!((pose.translation.vector - fk.translation.vector).norm() < 1e-12);
        let numeric = central_difference(delta.len(), 1e-5, |k, h| {
            let mut d = delta.clone();
            d[k] += h;
            chain.forward(&q, &d)
        });
        assert_columns_close(&jp, &numeric, "parameter Jacobian");

        let (_, jq) = chain.joint_jacobian(&q, &delta);
        let numeric = central_difference(q.len(), 1e-5, |k, h| {
            let mut qq = q.clone();
            qq[k] += h;
            chain.forward(&qq, &delta)
        });
        assert_columns_close(&jq, &numeric, "joint Jacobian");
    }
}

#[test]
fn irb2000_jacobians_match_central_differences() {
    check_jacobians(&irb2000(), 1);
}

#[test]
fn scara_jacobians_match_central_differences() {
    check_jacobians(&scara(), 2);
}

#[test]
fn step_kind_parses_and_displays() {
    for k in StepKind::ALL {
        assert_eq!(k.to_string().parse::<StepKind>().unwrap(), k);
    }
    let err = "Qx".parse::<StepKind>().unwrap_err();
    assert!(err.to_string().contains("Qx"));
    assert!(StepKind::Ry.is_rotation() && !StepKind::Tz.is_rotation());
}

#[test]
fn rotation_conventions_round_trip() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..100 {
        let (x, y, z) = (
            rng.random_range(-3.0..3.0),
            rng.random_range(-1.5..1.5),
            rng.random_range(-3.0..3.0),
        );
        let r = rotation_from_fixed_xyz(x, y, z);
        let manual = nalgebra::UnitQuaternion::from_axis_angle(&Vector3::z_axis(), z)
            * nalgebra::UnitQuaternion::from_axis_angle(&Vector3::y_axis(), y)
            * nalgebra::UnitQuaternion::from_axis_angle(&Vector3::x_axis(), x);
        assert!(r.angle_to(&manual) < 1e-12);
        let [a, b, c] = fixed_xyz_from_rotation(&r);
        assert!(rotation_from_fixed_xyz(a, b, c).angle_to(&r) < 1e-12);
        let [a, b, c] = intrinsic_xyz_from_rotation(&r);
        assert!(rotation_from_intrinsic_xyz(a, b, c).angle_to(&r) < 1e-12);
        // The base link Rx·Ry·Rz reproduces an intrinsic decomposition.
        let base = Chain::new(vec![Link::frame("B", [0.0, 0.0, 0.0, a, b, c])]);
        assert!(base.forward(&[], &[]).rotation.angle_to(&r) < 1e-12);
    }
}
