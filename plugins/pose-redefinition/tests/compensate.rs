//! Pose redefinition on the IRB2000: frames, linearised vs iterated, per-target errors.

use nalgebra::{Isometry3, Translation3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use robcal_pose_redefinition::{PoseRedefinition, PoseRedefinitionSettings};
use robcal_sdk::kinematics::Chain;
use robcal_sdk::kinematics::ik::{IkOptions, inverse_kinematics};
use robcal_sdk::model::RobotModelFile;
use robcal_sdk::{CompensatedTarget, CompensationRequest, Compensator, Error};

const IRB2000: &str = include_str!("../../../configs/robots/irb2000.toml");

fn nominal() -> RobotModelFile {
    RobotModelFile::from_toml(IRB2000, "irb2000.toml").unwrap()
}

/// The nominal model with the named steps changed by `delta` (mm / rad), as TOML text.
fn perturbed(names: &[&str], delta: &[f64]) -> String {
    let names: Vec<String> = names.iter().map(|s| s.to_string()).collect();
    nominal()
        .with_identified(&names)
        .unwrap()
        .with_delta(delta)
        .to_toml()
}

/// A "true robot": Table 1's 25 error parameters with realistic errors, including a base
/// placement in the measuring frame far from identity.
fn true_robot() -> String {
    let model = nominal();
    let params = model.chain().error_parameters();
    assert_eq!(params.len(), 25, "Table 1 marks 25 error parameters");
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let delta: Vec<f64> = params
        .iter()
        .map(|p| match p.name.as_str() {
            "B.Tx" => 1250.0,
            "B.Ty" => -430.0,
            "B.Tz" => 210.0,
            "B.Rx" => 0.4f64.to_radians(),
            "B.Ry" => -0.7f64.to_radians(),
            "B.Rz" => 32.0f64.to_radians(),
            _ if p.kind.is_rotation() => rng.random_range(-0.05f64..0.05).to_radians(),
            _ => rng.random_range(-0.5..0.5),
        })
        .collect();
    model.with_delta(&delta).to_toml()
}

fn chain(text: &str) -> Chain {
    RobotModelFile::from_toml(text, "model")
        .unwrap()
        .chain()
        .clone()
}

/// Joint vectors well inside the IRB2000 workspace and away from the wrist singularity.
fn joint_samples(n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let wrist_sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            [
                rng.random_range(-60.0..60.0),
                rng.random_range(-30.0..30.0),
                rng.random_range(-20.0..20.0),
                rng.random_range(-90.0..90.0),
                wrist_sign * rng.random_range(25.0..80.0),
                rng.random_range(-90.0..90.0),
            ]
            .iter()
            .map(|d: &f64| d.to_radians())
            .collect()
        })
        .collect()
}

fn compensate(
    settings: &str,
    nominal: &str,
    calibrated: &str,
    targets: &[Isometry3<f64>],
) -> Vec<robcal_sdk::Result<CompensatedTarget>> {
    let mut compensator = PoseRedefinition::from_settings(settings).unwrap();
    compensator
        .compensate(&CompensationRequest {
            nominal: nominal.to_string(),
            calibrated: calibrated.to_string(),
            targets: targets.to_vec(),
            seed: Vec::new(),
            controller_frame: None,
        })
        .unwrap()
}

fn position_miss(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    (a.translation.vector - b.translation.vector).norm()
}

fn nominal_ik(chain: &Chain, target: &Isometry3<f64>, seed: &[f64]) -> Vec<f64> {
    let options = IkOptions {
        tolerance_mm: 1e-8,
        tolerance_rad: 1e-10,
        ..IkOptions::default()
    };
    inverse_kinematics(chain, target, seed, &[], &options).unwrap()
}

#[test]
fn rotation_error_is_corrected_in_the_target_frame_and_not_in_the_world_frame() {
    // A joint-offset error on the last wrist joint: the TCP lies on the joint-6 axis, so the
    // calibrated model differs from the nominal one by a pure rotation of the tool.
    let calibrated_text = perturbed(&["6.theta"], &[0.3f64.to_radians()]);
    let nominal_chain = nominal().chain().clone();
    let calibrated_chain = chain(&calibrated_text);
    let desired: Vec<Isometry3<f64>> = joint_samples(8, 1)
        .iter()
        .map(|q| nominal_chain.forward(q, &[]))
        .collect();

    let results = compensate("", IRB2000, &calibrated_text, &desired);
    for (p_d, result) in desired.iter().zip(&results) {
        let target = result.as_ref().unwrap();
        // Same base in both models, so the controller frame is the measuring frame.
        let landed = calibrated_chain.forward(&target.joints, &[]);
        let right_miss = position_miss(&landed, p_d);
        let right_angle = landed.rotation.angle_to(&p_d.rotation);
        assert!(
            right_miss < 1e-6,
            "right-multiplied correction misses by {right_miss} mm"
        );
        assert!(
            right_angle < 1e-8,
            "right-multiplied correction off by {right_angle} rad"
        );
        assert!(
            target.correction < 1e-6,
            "a pure rotation needs no position correction"
        );
        assert!((target.predicted_residual - right_miss).abs() < 1e-9);

        // The same correction left-multiplied (as if the error were in the base frame).
        let correction = p_d.inverse() * target.pose;
        let wrong = correction * p_d;
        let q_wrong = nominal_ik(&nominal_chain, &wrong, &target.joints);
        let wrong_landed = calibrated_chain.forward(&q_wrong, &[]);
        let wrong_miss = position_miss(&wrong_landed, p_d);
        assert!(
            wrong_miss > 1.0,
            "the wrong frame should miss: {wrong_miss} mm vs {right_miss} mm"
        );
    }
}

#[test]
fn iterated_compensation_lands_on_the_true_robot_and_beats_the_linearised_one() {
    let calibrated_text = true_robot();
    let calibrated_chain = chain(&calibrated_text);
    let nominal_chain = nominal().chain().clone();
    let desired: Vec<Isometry3<f64>> = joint_samples(40, 2)
        .iter()
        .map(|q| calibrated_chain.forward(q, &[]))
        .collect();

    let linear = compensate("", IRB2000, &calibrated_text, &desired);
    let iterated = compensate(
        "iterate = true\ntolerance_mm = 1e-7\ntolerance_deg = 1e-8",
        IRB2000,
        &calibrated_text,
        &desired,
    );
    let mut worst_linear: f64 = 0.0;
    let mut uncompensated_sum = 0.0;
    for (p_d, (lin, it)) in desired.iter().zip(linear.iter().zip(&iterated)) {
        let lin = lin.as_ref().unwrap();
        let it = it.as_ref().unwrap();
        let lin_miss = position_miss(&calibrated_chain.forward(&lin.joints, &[]), p_d);
        let it_landed = calibrated_chain.forward(&it.joints, &[]);
        let it_miss = position_miss(&it_landed, p_d);
        assert!(it_miss < 1e-6, "iterated misses by {it_miss} mm");
        assert!(it_landed.rotation.angle_to(&p_d.rotation) < 1e-8);
        assert!(lin_miss < 0.05, "linearised misses by {lin_miss} mm");
        assert!(
            it_miss <= lin_miss,
            "iterated {it_miss} > linearised {lin_miss}"
        );
        assert_eq!(lin.iterations, 1);
        assert!(
            it.iterations > 1 && it.iterations <= 10,
            "{}",
            it.iterations
        );
        worst_linear = worst_linear.max(lin_miss);

        // The output is in the controller's frame: its nominal IK gives the reported joints.
        let controller_pose = nominal_chain.forward(&it.joints, &[]);
        assert!(position_miss(&controller_pose, &it.pose) < 1e-6);
        // Without compensation the robot would miss by the correction's size.
        let q_plain = nominal_ik(
            &nominal_chain,
            &to_controller(&calibrated_chain, p_d),
            &it.joints,
        );
        let plain_miss = position_miss(&calibrated_chain.forward(&q_plain, &[]), p_d);
        assert!((plain_miss - it.correction).abs() < 0.05 * plain_miss + 1e-3);
        uncompensated_sum += plain_miss;
    }
    // The errors are realistic (≈ 1 mm uncompensated), and the linearised method removes most.
    let uncompensated_mean = uncompensated_sum / desired.len() as f64;
    assert!(uncompensated_mean > 0.3, "{uncompensated_mean}");
    assert!(
        worst_linear < 0.05 * uncompensated_mean,
        "{worst_linear} vs {uncompensated_mean}"
    );
}

/// The desired pose in the controller's frame when the nominal base is the identity.
fn to_controller(calibrated: &Chain, pose: &Isometry3<f64>) -> Isometry3<f64> {
    let base = robcal_pose_redefinition::base_transform(calibrated, "calibrated").unwrap();
    base.inverse() * pose
}

#[test]
fn unreachable_target_fails_alone() {
    let calibrated_text = true_robot();
    let calibrated_chain = chain(&calibrated_text);
    let mut desired: Vec<Isometry3<f64>> = joint_samples(3, 3)
        .iter()
        .map(|q| calibrated_chain.forward(q, &[]))
        .collect();
    // 5 m from the base: far beyond the IRB2000's reach of about 1.8 m.
    let base = robcal_pose_redefinition::base_transform(&calibrated_chain, "calibrated").unwrap();
    desired.insert(1, base * Translation3::new(5000.0, 0.0, 800.0));

    let results = compensate("", IRB2000, &calibrated_text, &desired);
    assert_eq!(results.len(), 4);
    assert!(results[0].is_ok() && results[2].is_ok() && results[3].is_ok());
    let err = results[1].as_ref().unwrap_err();
    assert!(
        matches!(err, Error::Invalid(_) | Error::Numerical(_)),
        "unexpected error kind: {err:?}"
    );
    assert!(err.to_string().contains("desired pose"), "{err}");
}

#[test]
fn correction_above_the_maximum_fails_alone() {
    // Linearised and iterated: the limit is on the correction reported, whatever the iterates.
    for mode in ["", "iterate = true\n"] {
        correction_above_the_maximum_fails_alone_in(mode);
    }
}

fn correction_above_the_maximum_fails_alone_in(mode: &str) {
    // A joint-1 offset: the correction grows with the distance from the joint-1 axis.
    let calibrated_text = perturbed(&["1.Rz"], &[0.1f64.to_radians()]);
    let nominal_chain = nominal().chain().clone();
    let desired: Vec<Isometry3<f64>> = joint_samples(12, 4)
        .iter()
        .map(|q| nominal_chain.forward(q, &[]))
        .collect();

    let free = compensate(
        &format!("{mode}max_correction_mm = 100.0"),
        IRB2000,
        &calibrated_text,
        &desired,
    );
    let corrections: Vec<f64> = free
        .iter()
        .map(|r| r.as_ref().unwrap().correction)
        .collect();
    let lo = corrections.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = corrections.iter().cloned().fold(0.0, f64::max);
    assert!(
        hi > 1.2 * lo,
        "the sample should spread the corrections: {lo}..{hi}"
    );
    let limit = 0.5 * (lo + hi);

    let bounded = compensate(
        &format!("{mode}max_correction_mm = {limit}"),
        IRB2000,
        &calibrated_text,
        &desired,
    );
    let mut failures = 0;
    for ((c, free), bounded) in corrections.iter().zip(&free).zip(&bounded) {
        if *c > limit {
            failures += 1;
            let err = bounded.as_ref().unwrap_err();
            assert!(err.to_string().contains("max_correction_mm"), "{err}");
        } else {
            // Same correction; the joints may differ by a wrist flip, because a failed target
            // does not update the warm start and these samples are not a path.
            let a = free.as_ref().unwrap();
            let b = bounded.as_ref().unwrap();
            assert!((a.correction - b.correction).abs() < 1e-6, "{a:?} vs {b:?}");
            // Linearised: what is left is the second-order |d|·|φ| (≈ 3 µm here).
            assert!(b.predicted_residual < 1e-2, "{}", b.predicted_residual);
        }
    }
    assert!(failures > 0 && failures < desired.len());
}

#[test]
fn identical_models_need_no_correction() {
    let nominal_chain = nominal().chain().clone();
    let desired: Vec<Isometry3<f64>> = joint_samples(5, 5)
        .iter()
        .map(|q| nominal_chain.forward(q, &[]))
        .collect();
    for r in compensate("iterate = true", IRB2000, IRB2000, &desired) {
        let r = r.unwrap();
        assert!(r.correction < 1e-8 && r.predicted_residual < 1e-8, "{r:?}");
        assert_eq!(r.iterations, 1);
    }
}

#[test]
fn bad_requests_are_rejected_whole() {
    let mut compensator = PoseRedefinition::new(PoseRedefinitionSettings::default());
    let request = |nominal: &str, seed: Vec<f64>| CompensationRequest {
        nominal: nominal.to_string(),
        calibrated: IRB2000.to_string(),
        targets: vec![Isometry3::identity()],
        seed,
        controller_frame: None,
    };
    let err = compensator
        .compensate(&request("not = [toml", Vec::new()))
        .unwrap_err();
    assert!(err.to_string().contains("nominal model"), "{err}");
    let err = compensator
        .compensate(&request(IRB2000, vec![0.0; 3]))
        .unwrap_err();
    assert!(err.to_string().contains("seed"), "{err}");
}

#[test]
fn a_controller_base_that_is_not_the_identity_is_undone() {
    // The controller's own frame puts the robot on a 400 mm pedestal, turned by 15°.
    let base = ["B.Tx", "B.Tz", "B.Rz"];
    let nominal_text = perturbed(&base, &[100.0, 400.0, 15f64.to_radians()]);
    let nominal_chain = chain(&nominal_text);
    // The measuring frame sees the robot elsewhere, with a 0.5 mm link error on top.
    let calibrated_text = RobotModelFile::from_toml(&nominal_text, "nominal")
        .unwrap()
        .with_identified(&["B.Tx", "B.Ty", "B.Rz", "2.Tx"].map(String::from))
        .unwrap()
        .with_delta(&[900.0, -250.0, 25f64.to_radians(), 0.5])
        .to_toml();
    let calibrated_chain = chain(&calibrated_text);
    let desired: Vec<Isometry3<f64>> = joint_samples(6, 6)
        .iter()
        .map(|q| calibrated_chain.forward(q, &[]))
        .collect();

    let results = compensate("iterate = true", &nominal_text, &calibrated_text, &desired);
    for (p_d, r) in desired.iter().zip(&results) {
        let r = r.as_ref().unwrap();
        let miss = position_miss(&calibrated_chain.forward(&r.joints, &[]), p_d);
        assert!(miss < 1e-4, "miss {miss} mm");
        // The pose sent is in the controller's frame: the nominal model's pose at the joints.
        let sent = nominal_chain.forward(&r.joints, &[]);
        assert!(position_miss(&sent, &r.pose) < 1e-6);
        assert!(sent.rotation.angle_to(&r.pose.rotation) < 1e-9);
        // Only the link error is corrected; the bases are a change of frame, not an error.
        assert!(r.correction < 1.0, "correction {} mm", r.correction);
    }
}

/// A calibrated model marked `position_only` has its targets' orientations kept whatever the
/// settings say: the request carries the model, and the model decides.
#[test]
fn a_position_only_model_keeps_the_orientations_without_being_told() {
    let calibrated = RobotModelFile::from_toml(&true_robot(), "true").unwrap();
    let calibrated_chain = calibrated.chain().clone();
    let desired: Vec<Isometry3<f64>> = joint_samples(8, 9)
        .iter()
        .map(|q| calibrated_chain.forward(q, &[]))
        .collect();
    let frame =
        robcal_pose_redefinition::ControllerFrame::new(nominal().chain(), &calibrated_chain)
            .unwrap();
    let marked = calibrated.with_position_only(true).to_toml();
    for settings in ["", "iterate = true"] {
        let kept = compensate(settings, IRB2000, &marked, &desired);
        let turned = compensate(settings, IRB2000, &calibrated.to_toml(), &desired);
        for ((p_d, k), t) in desired.iter().zip(&kept).zip(&turned) {
            let (k, t) = (k.as_ref().unwrap(), t.as_ref().unwrap());
            let commanded = frame.to_controller(p_d).rotation;
            let angle = k.pose.rotation.angle_to(&commanded);
            assert!(angle < 1e-12, "{settings}: turned by {angle} rad");
            assert!(
                t.pose.rotation.angle_to(&commanded) > 1e-4,
                "{settings}: the unmarked model corrects orientation"
            );
            assert!(k.correction > 0.1, "{settings}: the position is corrected");
        }
    }
}

#[test]
fn iterations_that_do_not_reach_the_tolerance_fail_each_target() {
    let calibrated_text = true_robot();
    let calibrated_chain = chain(&calibrated_text);
    let desired: Vec<Isometry3<f64>> = joint_samples(3, 8)
        .iter()
        .map(|q| calibrated_chain.forward(q, &[]))
        .collect();
    let settings = "iterate = true\nmax_iterations = 1\ntolerance_mm = 1e-9";
    for r in compensate(settings, IRB2000, &calibrated_text, &desired) {
        let err = r.unwrap_err();
        assert!(matches!(err, Error::Numerical(_)), "{err:?}");
        assert!(err.to_string().contains("after 1 iterations"), "{err}");
    }
}

#[test]
fn target_beyond_a_joint_limit_fails_alone() {
    let calibrated_text = true_robot();
    let calibrated_chain = chain(&calibrated_text);
    let limits = calibrated_chain.joint_limits();
    let mut samples = joint_samples(3, 9);
    // Joint 3 10° past its upper limit (the shipped model: 65°); FK does not check limits.
    let mut beyond = samples[0].clone();
    beyond[2] = limits[2].1 + 10f64.to_radians();
    samples.insert(1, beyond);
    let desired: Vec<Isometry3<f64>> = samples
        .iter()
        .map(|q| calibrated_chain.forward(q, &[]))
        .collect();

    let results = compensate("", IRB2000, &calibrated_text, &desired);
    assert!(results[0].is_ok() && results[2].is_ok() && results[3].is_ok());
    let err = results[1].as_ref().unwrap_err();
    assert!(matches!(err, Error::Invalid(_)), "{err:?}");
    assert!(err.to_string().contains("limit"), "{err}");
}

/// One compensator serving requests with other models in turn (it keeps the last request's
/// models parsed) compensates each as a fresh one does, bit for bit, and a model that no
/// longer parses is still refused.
#[test]
fn a_compensator_reused_across_models_answers_each_request_as_a_fresh_one() {
    let truth = true_robot();
    let calibrated_chain = chain(&truth);
    let desired: Vec<Isometry3<f64>> = joint_samples(4, 12)
        .iter()
        .map(|q| calibrated_chain.forward(q, &[]))
        .collect();
    let request = |calibrated: &str, target: &Isometry3<f64>| CompensationRequest {
        nominal: IRB2000.to_string(),
        calibrated: calibrated.to_string(),
        targets: vec![*target],
        seed: Vec::new(),
        controller_frame: None,
    };
    let mut reused = PoseRedefinition::from_settings("iterate = true").unwrap();
    for calibrated in [truth.as_str(), IRB2000, truth.as_str()] {
        for target in &desired {
            let r = request(calibrated, target);
            let fresh = PoseRedefinition::from_settings("iterate = true")
                .unwrap()
                .compensate(&r)
                .unwrap();
            assert_eq!(reused.compensate(&r).unwrap(), fresh);
        }
    }
    let broken = truth.replacen('[', "[[", 1);
    let err = reused
        .compensate(&request(&broken, &desired[0]))
        .unwrap_err();
    assert!(err.to_string().contains("calibrated model"), "{err}");
}
