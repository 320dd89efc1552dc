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

pub(crate) fn check_jacobians(chain: &Chain, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..20 {
        let q = random_joints(chain, &mut rng);
        let delta = random_delta(chain, &mut rng);
        let (pose, jp) = chain.parameter_jacobian(&q, &delta);
        let mut reused = Matrix6xX::from_element(delta.len(), 7.0);
        let pose_into = chain.parameter_jacobian_into(&q, &delta, &mut reused);
        assert_eq!(reused, jp);
        assert_eq!(pose_into, pose);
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

fn names(chain: &Chain) -> Vec<String> {
    chain
        .error_parameters()
        .into_iter()
        .map(|p| p.name)
        .collect()
}

/// Stacks the position rows (0..3) of the parameter Jacobian over the poses.
fn stacked_position_jacobian(chain: &Chain, poses: &[Vec<f64>]) -> nalgebra::DMatrix<f64> {
    let n = chain.error_parameter_count();
    let mut j = nalgebra::DMatrix::zeros(3 * poses.len(), n);
    for (i, q) in poses.iter().enumerate() {
        let (_, jp) = chain.parameter_jacobian(q, &[]);
        j.view_mut((3 * i, 0), (3, n)).copy_from(&jp.rows(0, 3));
    }
    j
}

#[test]
fn ik_round_trips_forward_kinematics() {
    use ik::{IkOptions, inverse_kinematics};
    for (chain, seed, position_only) in [(irb2000(), 11, false), (scara(), 12, true)] {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let delta = random_delta(&chain, &mut rng);
        let limits = chain.joint_limits();
        let options = IkOptions {
            position_only,
            ..IkOptions::default()
        };
        for _ in 0..50 {
            let q = random_joints(&chain, &mut rng);
            let target = chain.forward(&q, &delta);
            // A seed near the answer but not on it, inside the limits.
            let start: Vec<f64> = q
                .iter()
                .zip(&limits)
                .map(|(v, &(lo, hi))| (v + rng.random_range(-0.1..0.1)).clamp(lo, hi))
                .collect();
            let sol = inverse_kinematics(&chain, &target, &start, &delta, &options)
                .unwrap_or_else(|e| panic!("IK failed for q = {q:?}: {e}"));
            let reached = chain.forward(&sol, &delta);
            let dp = (reached.translation.vector - target.translation.vector).norm();
            assert!(dp < 1e-6, "IK position error {dp:e} mm");
            if !position_only {
                assert!(reached.rotation.angle_to(&target.rotation) < 1e-9);
            }
            for (v, &(lo, hi)) in sol.iter().zip(&limits) {
                assert!(*v >= lo && *v <= hi);
            }
        }
    }
}

#[test]
fn ik_reports_unreachable_and_joint_limit() {
    use ik::{IkError, IkOptions, inverse_kinematics};
    let chain = irb2000();
    let far = Isometry3::translation(5000.0, 0.0, 1000.0);
    let options = IkOptions {
        position_only: true,
        ..IkOptions::default()
    };
    let err = inverse_kinematics(&chain, &far, &[0.0; 6], &[], &options).unwrap_err();
    assert!(
        matches!(err, IkError::Unreachable { position_error, .. } | IkError::JointLimit { position_error, .. } if position_error > 1000.0),
        "{err}"
    );

    // Reachable by the arm, but only with joint 1 at 60°, beyond a 0..45° limit.
    let target = chain.forward(&[deg(60.0), 0.0, 0.0, 0.0, 0.0, 0.0], &[]);
    let mut narrow = chain.clone();
    narrow.links[2].joint.as_mut().unwrap().limits = (0.0, deg(45.0));
    let err = inverse_kinematics(&narrow, &target, &[0.0; 6], &[], &options).unwrap_err();
    match err {
        IkError::JointLimit { joint, limit, .. } => {
            assert_eq!(joint, 0);
            assert!((limit - deg(45.0)).abs() < 1e-12);
        }
        other => panic!("expected a joint-limit error, got {other}"),
    }
}

#[test]
fn irb2000_position_only_identifiability_rank_24_group_base_tz_link1_tz() {
    let chain = irb2000();
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let poses: Vec<Vec<f64>> = (0..60).map(|_| random_joints(&chain, &mut rng)).collect();
    let j = stacked_position_jacobian(&chain, &poses);
    let report = identifiability::analyze(&j, &names(&chain));
    assert_eq!(report.parameters, 25);
    assert_eq!(
        report.rank, 24,
        "singular values {:?}",
        report.singular_values
    );
    assert_eq!(
        report.groups,
        vec![vec!["B.Tz".to_string(), "1.Tz".to_string()]]
    );
    assert_eq!(report.unidentifiable, vec!["1.Tz".to_string()]);
    assert!(report.condition_number.is_infinite());
    let (kept, dropped) = identifiability::minimal_set(&j, &names(&chain));
    assert_eq!(kept.len(), 24);
    assert_eq!(dropped, vec!["1.Tz".to_string()]);
    // Without 1.Tz the rest is fully identifiable.
    let reduced = j.select_columns(&kept);
    let kept_names: Vec<String> = kept.iter().map(|&i| names(&chain)[i].clone()).collect();
    let r = identifiability::analyze(&reduced, &kept_names);
    assert_eq!(r.rank, 24);
    assert!(r.groups.is_empty() && r.unidentifiable.is_empty());
    assert!(r.condition_number.is_finite() && r.o2 > 0.0);
    assert!((r.o2 - 1.0 / r.condition_number).abs() < 1e-15);
    assert!((r.o4 - r.o3 * r.o3 / r.singular_values[0]).abs() < 1e-12 * r.o4.max(1.0));
}

#[test]
fn irb2000_fixed_orientation_position_only_rank_21() {
    use ik::{IkOptions, inverse_kinematics};
    let chain = irb2000();
    let orientation = chain.forward(&[0.0; 6], &[]).rotation;
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    let mut poses = Vec::new();
    while poses.len() < 60 {
        let p = Vector3::new(
            rng.random_range(700.0..1200.0),
            rng.random_range(-400.0..400.0),
            rng.random_range(900.0..1500.0),
        );
        let target = Isometry3::from_parts(p.into(), orientation);
        if let Ok(q) = inverse_kinematics(&chain, &target, &[0.0; 6], &[], &IkOptions::default()) {
            poses.push(q);
        }
    }
    let j = stacked_position_jacobian(&chain, &poses);
    let report = identifiability::analyze(&j, &names(&chain));
    // With the flange orientation fixed, the tool offset is one constant vector in the world
    // frame, indistinguishable from the base translation: three null directions on top of
    // {B.Tz, 1.Tz}. (The brief expected rank 17; the exact numerical rank is 21, see
    // docs/kinematics.md.)
    assert_eq!(
        report.rank, 21,
        "singular values {:?}",
        report.singular_values
    );
    let expected: Vec<Vec<String>> = [
        vec!["B.Tx", "6.Tz"],
        vec!["B.Ty", "6.Ty"],
        vec!["B.Tz", "1.Tz", "6.Tx"],
    ]
    .into_iter()
    .map(|g| g.into_iter().map(String::from).collect())
    .collect();
    assert_eq!(report.groups, expected);
    assert_eq!(report.unidentifiable, ["1.Tz", "6.Tx", "6.Ty", "6.Tz"]);
}

#[test]
fn ik_reports_no_convergence_when_out_of_iterations() {
    use ik::{IkError, IkOptions, inverse_kinematics};
    let chain = irb2000();
    let q = [0.5, 0.3, -0.4, 1.0, 0.8, -1.2];
    let target = chain.forward(&q, &[]);
    let options = IkOptions {
        max_iterations: 2,
        ..IkOptions::default()
    };
    let err = inverse_kinematics(&chain, &target, &[0.0; 6], &[], &options).unwrap_err();
    assert!(
        matches!(err, IkError::NoConvergence { iterations: 2, .. }),
        "{err}"
    );
    // With the default budget the same problem converges.
    let sol = inverse_kinematics(&chain, &target, &[0.0; 6], &[], &IkOptions::default()).unwrap();
    let reached = chain.forward(&sol, &[]);
    assert!((reached.translation.vector - target.translation.vector).norm() < 1e-6);
}

#[test]
fn so3_right_jacobian_inverse_matches_central_differences() {
    use nalgebra::{UnitQuaternion, Vector3};
    let phi = Vector3::new(0.4, -0.7, 1.1);
    let j = super::so3_right_jacobian_inverse(&phi);
    let r = UnitQuaternion::from_scaled_axis(phi);
    let h = 1e-6;
    for k in 0..3 {
        let mut e = Vector3::zeros();
        e[k] = h;
        let plus = (r * UnitQuaternion::from_scaled_axis(e)).scaled_axis();
        let minus = (r * UnitQuaternion::from_scaled_axis(-e)).scaled_axis();
        let column = (plus - minus) / (2.0 * h);
        assert!(
            (column - j.column(k)).norm() < 1e-7,
            "column {k}: {column} vs {}",
            j.column(k)
        );
    }
    let small = super::so3_right_jacobian_inverse(&Vector3::new(1e-9, 0.0, 0.0));
    assert!((small - nalgebra::Matrix3::identity()).norm() < 1e-8);
}

/// From a far start (another branch of the arm), the single solve often fails; the
/// multi-start IK reaches every reachable target, and the wrist flip is among its starts.
#[test]
fn multi_start_ik_reaches_targets_from_far_starts() {
    use ik::{MultiStartOptions, ik_starts, inverse_kinematics, inverse_kinematics_nearest};
    let chain = irb2000();
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let options = MultiStartOptions::default();
    let (mut single, mut multi) = (0, 0);
    let trials = 60;
    for _ in 0..trials {
        let q = random_joints(&chain, &mut rng);
        let target = chain.forward(&q, &[]);
        let previous = random_joints(&chain, &mut rng);
        if inverse_kinematics(&chain, &target, &previous, &[], &options.ik).is_ok() {
            single += 1;
        }
        if let Ok(sol) = inverse_kinematics_nearest(&chain, &target, &previous, &[], &options) {
            let reached = chain.forward(&sol, &[]);
            assert!((reached.translation.vector - target.translation.vector).norm() < 1e-6);
            assert!(reached.rotation.angle_to(&target.rotation) < 1e-9);
            multi += 1;
        }
    }
    println!("single start {single}/{trials}, multi-start {multi}/{trials}");
    assert!(multi > single, "multi-start {multi} vs single {single}");
    assert!(
        multi >= trials * 19 / 20,
        "multi-start solved only {multi}/{trials}"
    );
    // The flip of a wrist pose reaches the same TCP pose.
    let q = [0.3, 0.2, 0.1, 0.5, 0.7, -0.4];
    let flip = &ik_starts(&chain, &chain.forward(&q, &[]), &q, 0)[0];
    let (a, b) = (chain.forward(&q, &[]), chain.forward(flip, &[]));
    assert!((a.translation.vector - b.translation.vector).norm() < 1e-9);
    assert!(a.rotation.angle_to(&b.rotation) < 1e-9);
    assert!((flip[4] + q[4]).abs() < 1e-12);
}

/// Several solutions: the one nearest the previous joints is returned.
#[test]
fn multi_start_ik_prefers_the_solution_nearest_the_previous_joints() {
    use ik::{MultiStartOptions, inverse_kinematics_nearest, joint_distance};
    let chain = irb2000();
    let q = vec![0.3, 0.2, 0.1, -0.5, 0.7, -0.4];
    let target = chain.forward(&q, &[]);
    // Near the flipped wrist (q4 + π, −q5, q6 + π): the flipped solution is the nearer one.
    let near_flip = vec![0.3, 0.2, 0.1, -0.5 + 3.0, -0.6, -0.4 + 3.0];
    let sol = inverse_kinematics_nearest(
        &chain,
        &target,
        &near_flip,
        &[],
        &MultiStartOptions::default(),
    )
    .unwrap();
    assert!(joint_distance(&sol, &near_flip) < joint_distance(&q, &near_flip));
    assert!(
        (chain.forward(&sol, &[]).translation.vector - target.translation.vector).norm() < 1e-6
    );
}

/// The shoulder turns over when the arm leans back past axis 1; the elbow side changes at the
/// two elbow singularities (arm stretched, folded) of a full turn of axis 3; neither depends on
/// axes 1, 4 and 6 or on the wrist.
#[test]
fn arm_configuration_reads_the_shoulder_and_the_elbow() {
    let chain = irb2000();
    let arm = arm::Arm::new(&chain).unwrap();
    let at = |q: [f64; 6]| arm.configuration(&q);
    let zero = at([0.0; 6]);
    assert!(!zero.shoulder_behind && zero.elbow_as_at_zero);
    assert!(at([0.0, deg(-80.0), 0.0, 0.0, 0.5, 0.0]).shoulder_behind);
    assert!(!at([0.0, deg(-20.0), 0.0, 0.0, 0.5, 0.0]).shoulder_behind);
    let elbow: Vec<bool> = (-180..180)
        .step_by(5)
        .map(|q3| at([0.0, 0.0, deg(f64::from(q3)), 0.0, 0.5, 0.0]).elbow_as_at_zero)
        .collect();
    let changes = elbow.windows(2).filter(|w| w[0] != w[1]).count();
    assert_eq!(changes, 2, "{elbow:?}");
    let q = [0.3, deg(-70.0), deg(150.0), 0.5, 0.6, 0.2];
    let pi = std::f64::consts::PI;
    for other in [
        [q[0] - 1.0, q[1], q[2], q[3] + 2.0, q[4], q[5] - 3.0],
        [q[0], q[1], q[2], q[3] - pi, -q[4], q[5] + pi],
    ] {
        assert_eq!(at(other), at(q));
    }
    // Only a six-axis arm of revolute joints has these.
    assert!(arm::Arm::new(&scara()).is_none());
}
