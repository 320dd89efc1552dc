//! `robcal identify` → `robcal compensate` with the real binary and plugins: the calibrated
//! model carries the controller frame its calibration registered, so the standalone
//! compensation gives the corrections the job's validation gives, and the compensated joints
//! put the true (synthetic) robot on the targets.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use robcal_sdk::kinematics::{Chain, fixed_xyz_from_rotation, rotation_from_fixed_xyz};
use robcal_sdk::model::RobotModelFile;
use robcal_tests::{far_base, nominal_path, robcal};
use robcal_virtual_cell::robot::ErrorSigma;
use robcal_virtual_cell::synthetic::{CubeLayout, Scenario, cube_points, joints_for_points};

fn tool_down() -> UnitQuaternion<f64> {
    rotation_from_fixed_xyz(0.0, 90f64.to_radians(), 0.0)
}

const CENTER: Point3<f64> = Point3::new(1100.0, 0.0, 900.0);

fn pose_row(pose: &Isometry3<f64>) -> String {
    let p = pose.translation.vector;
    let r = fixed_xyz_from_rotation(&pose.rotation).map(f64::to_degrees);
    format!("{},{},{},{},{},{}\n", p.x, p.y, p.z, r[0], r[1], r[2])
}

/// 200 target positions spread over the calibration cube (robot frame), a fixed LCG.
fn target_points() -> Vec<Point3<f64>> {
    let mut s: u64 = 7;
    let mut next = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    (0..200)
        .map(|_| CENTER + Vector3::new(next(), next(), next()) * 500.0)
        .collect()
}

struct Synthetic {
    truth: Chain,
    base: Isometry3<f64>,
}

/// Calibrates the IRB2000 on 27 points of one TCP orientation of a robot with ≈ 1 mm errors,
/// by `robcal identify`; returns the truth and the written calibrated model's path.
fn identify(dir: &Path) -> (Synthetic, String) {
    let nominal = robcal::io::load_robot(Path::new(&nominal_path())).unwrap();
    let chain = nominal.chain().clone();
    let sigma = ErrorSigma {
        length: 0.5,
        angle: 0.05f64.to_radians(),
    };
    let scenario = Scenario::with_random_errors(chain.clone(), sigma, 5, far_base());
    let truth = chain.with_delta(&scenario.delta);
    let opts = robcal_sdk::kinematics::ik::IkOptions::default();
    let seed = [0.0, 0.0, 0.0, 0.0, 0.5, 0.0];
    let grid = cube_points(&CENTER, 600.0, CubeLayout::Grid27);
    let q = joints_for_points(&truth, &grid, &tool_down(), &seed, &opts).unwrap();
    let rows = scenario.generate(&q).unwrap();
    let cal = robcal_tests::identify_rows(dir, &rows, &chain.joint_kinds());
    let text = std::fs::read_to_string(&cal).unwrap();
    assert!(text.contains("[controller_frame]"), "{text}");
    (
        Synthetic {
            truth,
            base: far_base(),
        },
        cal.display().to_string(),
    )
}

/// Runs `robcal compensate --iterate` and returns every row's controller joints (rad).
fn compensate(dir: &Path, cal: &str, targets: &str, frame: &str) -> Vec<Vec<f64>> {
    let input = dir.join(format!("targets-{frame}.csv"));
    std::fs::write(&input, targets).unwrap();
    let output = dir.join(format!("compensated-{frame}.csv"));
    let o = robcal(&[
        "compensate",
        "--nominal",
        &nominal_path(),
        "--calibrated",
        cal,
        "--targets",
        input.to_str().unwrap(),
        "--frame",
        frame,
        "--output",
        output.to_str().unwrap(),
        "--iterate",
    ]);
    assert!(
        o.status.success(),
        "compensate --frame {frame}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(&output).unwrap();
    text.lines()
        .skip(1)
        .map(|line| {
            let fields: Vec<&str> = line.split(',').collect();
            assert_eq!(fields.last(), Some(&"ok"), "{line}");
            fields[6..12]
                .iter()
                .map(|v| v.parse::<f64>().unwrap().to_radians())
                .collect()
        })
        .collect()
}

/// Mean distance (mm) from where the true robot lands at `joints` to the desired positions
/// (measuring frame).
fn mean_landing_error(s: &Synthetic, joints: &[Vec<f64>], desired: &[Isometry3<f64>]) -> f64 {
    assert_eq!(joints.len(), desired.len());
    let total: f64 = joints
        .iter()
        .zip(desired)
        .map(|(q, d)| {
            let landed = s.base * s.truth.forward(q, &[]);
            (landed.translation.vector - d.translation.vector).norm()
        })
        .sum();
    total / joints.len() as f64
}

#[test]
fn identify_then_compensate_lands_the_true_robot_on_every_target() {
    let dir = tempfile::tempdir().unwrap();
    let (synthetic, cal) = identify(dir.path());
    let in_robot: Vec<Isometry3<f64>> = target_points()
        .iter()
        .map(|p| Isometry3::from_parts(Translation3::from(p.coords), tool_down()))
        .collect();
    let measuring: Vec<Isometry3<f64>> = in_robot.iter().map(|t| synthetic.base * t).collect();

    // Sent as they are, the targets are missed by the robot's error.
    let nominal = RobotModelFile::from_toml(
        &std::fs::read_to_string(nominal_path()).unwrap(),
        "irb2000.toml",
    )
    .unwrap();
    let opts = robcal_sdk::kinematics::ik::IkOptions::default();
    let seed = [0.0, 0.0, 0.0, 0.0, 0.5, 0.0];
    let uncompensated: Vec<Vec<f64>> = in_robot
        .iter()
        .map(|t| {
            robcal_sdk::kinematics::ik::inverse_kinematics(nominal.chain(), t, &seed, &[], &opts)
                .unwrap()
        })
        .collect();
    let before = mean_landing_error(&synthetic, &uncompensated, &measuring);

    let text: String = std::iter::once("x,y,z,rx,ry,rz\n".to_string())
        .chain(measuring.iter().map(pose_row))
        .collect();
    let joints = compensate(dir.path(), &cal, &text, "measuring");
    assert_eq!(joints.len(), 200);
    let after = mean_landing_error(&synthetic, &joints, &measuring);
    println!("measuring frame: before {before:.3} mm, after {after:.4} mm");
    assert!(before > 0.5, "the robot is off by {before:.3} mm only");
    assert!(after <= 0.15, "mean landing error {after:.4} mm");

    // The same targets in the controller's frame, as an offline program holds them: the
    // controller frame is the one the calibration registered (the nominal base fitted alone),
    // which differs from the true base by the link errors the data cannot tell apart from it.
    let calibrated =
        RobotModelFile::from_toml(&std::fs::read_to_string(&cal).unwrap(), "cal.toml").unwrap();
    assert!(calibrated.position_only());
    let frame = calibrated.controller_frame().unwrap().isometry();
    let in_controller: Vec<Isometry3<f64>> =
        measuring.iter().map(|t| frame.inverse() * t).collect();
    let text: String = std::iter::once("x,y,z,rx,ry,rz\n".to_string())
        .chain(in_controller.iter().map(pose_row))
        .collect();
    let joints = compensate(dir.path(), &cal, &text, "controller");
    let after_controller = mean_landing_error(&synthetic, &joints, &measuring);
    println!("controller frame: after {after_controller:.4} mm");
    assert!(
        after_controller <= 0.15,
        "mean landing error {after_controller:.4} mm"
    );
}

#[test]
fn a_model_without_controller_frame_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let targets = dir.path().join("t.csv");
    std::fs::write(&targets, "x,y,z,rx,ry,rz\n1100,0,900,0,90,0\n").unwrap();
    let o = robcal(&[
        "compensate",
        "--nominal",
        &nominal_path(),
        "--calibrated",
        &nominal_path(),
        "--targets",
        targets.to_str().unwrap(),
        "--output",
        dir.path().join("out.csv").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("irb2000.toml: the calibrated model has no [controller_frame]"),
        "{err}"
    );
}

/// The default job's `calibrated.toml` carries the frame its validation used: compensating the
/// job's own held-out points (the poses the nominal model gives for their joints, placed in the
/// measuring frame) asks for corrections that undo the error the robot was measured with there.
#[test]
fn the_default_jobs_calibrated_model_compensates_its_held_out_points() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("job");
    let job = robcal_tests::workspace_root().join("configs/jobs/irb2000-virtual.toml");
    let o = robcal(&[
        "run",
        job.to_str().unwrap(),
        "--quiet",
        "--output",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cal_path = out.join("calibrated.toml");
    let calibrated =
        RobotModelFile::from_toml(&std::fs::read_to_string(&cal_path).unwrap(), "cal").unwrap();
    let frame = calibrated
        .controller_frame()
        .expect("the job writes the controller frame")
        .isometry();
    let nominal = robcal::io::load_robot(Path::new(&nominal_path())).unwrap();
    let held = robcal::io::MeasurementSet::read(&out.join("held-out.csv"), 6).unwrap();
    assert!(held.points.len() >= 20);
    let desired: Vec<Isometry3<f64>> = held
        .points
        .iter()
        .map(|p| {
            // The file holds the controller's joints in deg; the IRB2000's mapping is identity.
            let q: Vec<f64> = p.joints.iter().map(|v| v.to_radians()).collect();
            frame * nominal.chain().forward(&q, &[])
        })
        .collect();
    // One run per point, the nominal IK starting from the point's own joints: the held-out
    // points are spread over five regions, too far apart for one IK to walk between them.
    let input = dir.path().join("target.csv");
    let output = dir.path().join("compensated.csv");
    let rows: Vec<Vec<String>> = desired
        .iter()
        .zip(&held.points)
        .map(|(d, point)| {
            std::fs::write(&input, format!("x,y,z,rx,ry,rz\n{}", pose_row(d))).unwrap();
            let seed: Vec<String> = point.joints.iter().map(f64::to_string).collect();
            let o = robcal(&[
                "compensate",
                "--nominal",
                &nominal_path(),
                "--calibrated",
                cal_path.to_str().unwrap(),
                "--targets",
                input.to_str().unwrap(),
                "--output",
                output.to_str().unwrap(),
                "--iterate",
                // This robot's error reaches 5 mm at some held-out points (the default limit).
                "--max-correction",
                "20",
                "--seed",
                &seed.join(","),
            ]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let text = std::fs::read_to_string(&output).unwrap();
            text.lines()
                .nth(1)
                .unwrap()
                .split(',')
                .map(String::from)
                .collect()
        })
        .collect();
    let mut mismatch = Vec::new();
    let mut errors = Vec::new();
    for ((row, point), d) in rows.iter().zip(&held.points).zip(&desired) {
        assert_eq!(row.last().map(String::as_str), Some("ok"), "{row:?}");
        let p: Vec<f64> = row[..3].iter().map(|v| v.parse().unwrap()).collect();
        let sent = frame * Point3::new(p[0], p[1], p[2]);
        let correction = sent - Point3::from(d.translation.vector);
        let error = point.position - Point3::from(d.translation.vector);
        errors.push(error.norm());
        mismatch.push((correction + error).norm());
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    println!(
        "{} held-out points: robot error {:.3} mm, correction mismatch mean {:.4} mm, max {:.4}",
        rows.len(),
        mean(&errors),
        mean(&mismatch),
        mismatch.iter().cloned().fold(0.0, f64::max)
    );
    assert!(
        mean(&errors) > 1.0,
        "the robot is off by {:.3} mm",
        mean(&errors)
    );
    // The measured error carries the device's noise (0.087 mm RMS), most of this mismatch.
    assert!(
        mean(&mismatch) <= 0.1,
        "mean mismatch {:.4} mm",
        mean(&mismatch)
    );
}

/// One row of a `robcal compensate` output: the compensated pose (controller frame) and the
/// controller's joints (rad).
fn compensated_row(line: &str) -> (Isometry3<f64>, Vec<f64>) {
    let fields: Vec<&str> = line.split(',').collect();
    assert_eq!(fields.last(), Some(&"ok"), "{line}");
    let v: Vec<f64> = fields[..12].iter().map(|f| f.parse().unwrap()).collect();
    let pose = Isometry3::from_parts(
        Translation3::new(v[0], v[1], v[2]),
        rotation_from_fixed_xyz(v[3].to_radians(), v[4].to_radians(), v[5].to_radians()),
    );
    (pose, v[6..12].iter().map(|q| q.to_radians()).collect())
}

/// A job's validation targets and ISO 9283 poses compensated with a model calibrated from
/// positions alone keep the orientation they were commanded with, as `robcal compensate` keeps
/// it, and `robcal compensate` on the same targets with the same model and seeds asks for the
/// same joints.
#[test]
fn the_jobs_compensation_of_a_position_only_model_keeps_orientations_as_compensate_does() {
    let dir = tempfile::tempdir().unwrap();
    let job_path = robcal_tests::workspace_root().join("configs/jobs/irb2000-virtual.toml");
    let mut job: toml::Table =
        toml::from_str(&std::fs::read_to_string(&job_path).unwrap()).unwrap();
    // Exact reported joints: the journal then holds the joints the compensator chose.
    robcal_tests::set(
        &mut job,
        &["controller", "settings"],
        "encoder_resolution",
        0.0,
    );
    let job_file = dir.path().join("job.toml");
    std::fs::write(&job_file, toml::to_string(&job).unwrap()).unwrap();
    let plan_file = dir.path().join("plan.csv");
    let out = dir.path().join("out");
    for args in [
        vec![
            "plan",
            job_file.to_str().unwrap(),
            "--output",
            plan_file.to_str().unwrap(),
        ],
        vec![
            "run",
            job_file.to_str().unwrap(),
            "--quiet",
            "--output",
            out.to_str().unwrap(),
        ],
    ] {
        robcal_tests::assert_success(&robcal(&args));
    }
    let calibrated = std::fs::read_to_string(out.join("calibrated.toml")).unwrap();
    assert!(
        RobotModelFile::from_toml(&calibrated, "cal")
            .unwrap()
            .position_only()
    );
    let nominal = robcal::io::load_robot(Path::new(&nominal_path())).unwrap();

    // The plan's validation targets (controller frame) and their planned joints, in order.
    let plan = std::fs::read_to_string(&plan_file).unwrap();
    let validation: Vec<(String, Isometry3<f64>, Vec<f64>)> = plan
        .lines()
        .filter(|l| l.split(',').nth(1) == Some("validation"))
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let v: Vec<f64> = f[2..14].iter().map(|x| x.parse().unwrap()).collect();
            let target = Isometry3::from_parts(
                Translation3::new(v[6], v[7], v[8]),
                rotation_from_fixed_xyz(v[9].to_radians(), v[10].to_radians(), v[11].to_radians()),
            );
            (f[0].to_string(), target, v[..6].to_vec())
        })
        .collect();
    assert_eq!(validation.len(), 50);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let iso = &report["iso9283"];
    let [rx, ry, rz] = [0, 1, 2].map(|i| iso["orientation_deg"][i].as_f64().unwrap().to_radians());
    let iso_targets: Vec<Isometry3<f64>> = iso["poses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let t: Vec<f64> = (0..3)
                .map(|i| p["target_mm"][i].as_f64().unwrap())
                .collect();
            Isometry3::from_parts(
                Translation3::new(t[0], t[1], t[2]),
                rotation_from_fixed_xyz(rx, ry, rz),
            )
        })
        .collect();

    // The job's compensated joints, from its journal, against the commanded orientations.
    let journal = std::fs::read_to_string(out.join("journal.jsonl")).unwrap();
    let mut job_joints: Vec<(String, usize, Vec<f64>)> = Vec::new();
    let mut worst = 0.0f64;
    for line in journal.lines().skip(1) {
        let e: serde_json::Value = serde_json::from_str(line).unwrap();
        let role = e["role"].as_str().unwrap();
        let index = e["index"].as_u64().unwrap() as usize;
        let target = match role {
            "validation-compensated" | "validation-iterated" => &validation[index].1,
            "iso9283-compensated" => &iso_targets[index % 5],
            _ => continue,
        };
        let q: Vec<f64> = e["joints"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap().to_radians())
            .collect();
        let sent = nominal.chain().forward(&q, &[]);
        worst = worst.max(sent.rotation.angle_to(&target.rotation));
        job_joints.push((role.to_string(), index, q));
    }
    assert_eq!(job_joints.len(), 50 + 50 + 30 * 5);
    println!(
        "job: compensated targets turned by {:.2e}° at most",
        worst.to_degrees()
    );
    assert!(
        worst.to_degrees() <= 1e-6,
        "turned by {}°",
        worst.to_degrees()
    );

    // `robcal compensate` on the same targets, with the same model and seed, per target.
    let nominal_file = nominal_path();
    let compensate_one = |model: &Path, target: &Isometry3<f64>, seed: &[f64], extra: &[&str]| {
        let input = dir.path().join("target.csv");
        let output = dir.path().join("compensated.csv");
        std::fs::write(&input, format!("x,y,z,rx,ry,rz\n{}", pose_row(target))).unwrap();
        let seed: Vec<String> = seed.iter().map(|v| v.to_string()).collect();
        let seed = seed.join(",");
        let mut args = vec![
            "compensate",
            "--nominal",
            &nominal_file,
            "--calibrated",
            model.to_str().unwrap(),
            "--targets",
            input.to_str().unwrap(),
            "--frame",
            "controller",
            "--output",
            output.to_str().unwrap(),
            "--max-correction",
            "10",
            "--seed",
            &seed,
        ];
        args.extend_from_slice(extra);
        robcal_tests::assert_success(&robcal(&args));
        compensated_row(
            std::fs::read_to_string(&output)
                .unwrap()
                .lines()
                .nth(1)
                .unwrap(),
        )
    };
    let (mut worst_cli_turn, mut worst_joint) = (0.0f64, 0.0f64);
    for (role, index, q_job) in &job_joints {
        let (model, target, seed, extra): (PathBuf, _, Vec<f64>, &[&str]) = match role.as_str() {
            "validation-iterated" => {
                let (region, target, seed) = &validation[*index];
                (
                    out.join(format!("calibrated-{region}.toml")),
                    target,
                    seed.clone(),
                    &["--iterate"],
                )
            }
            // One cycle of the ISO 9283 poses (every cycle sends the same joints), seeded at
            // the job's joints.
            "iso9283-compensated" if *index < 5 => (
                out.join("calibrated.toml"),
                &iso_targets[*index],
                q_job.iter().map(|q| q.to_degrees()).collect(),
                &[],
            ),
            _ => continue,
        };
        let (pose, q_cli) = compensate_one(&model, target, &seed, extra);
        worst_cli_turn = worst_cli_turn.max(pose.rotation.angle_to(&target.rotation));
        let dq = q_cli
            .iter()
            .zip(q_job)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        worst_joint = worst_joint.max(dq);
    }
    println!(
        "robcal compensate: targets turned by {:.2e}° at most; joints differ from the job's by \
         {:.2e}° at most",
        worst_cli_turn.to_degrees(),
        worst_joint.to_degrees()
    );
    assert!(worst_cli_turn.to_degrees() <= 1e-6);
    assert!(
        worst_joint.to_degrees() <= 1e-5,
        "{}°",
        worst_joint.to_degrees()
    );
}
