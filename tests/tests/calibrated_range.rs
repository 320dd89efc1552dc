//! Where a calibration holds: `robcal identify --output` records the joint ranges and TCP box
//! of its points (`[calibrated_range]`), and `evaluate`, `predict`, `compensate` and
//! `compensate --program` flag, by line, every point or target outside them.

use std::path::Path;
use std::process::Output;

use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use robcal_sdk::kinematics::Chain;
use robcal_sdk::kinematics::ik::IkOptions;
use robcal_sdk::kinematics::{fixed_xyz_from_rotation, rotation_from_fixed_xyz};
use robcal_sdk::model::RobotModelFile;
use robcal_tests::{nominal_path, robcal};
use robcal_virtual_cell::robot::ErrorSigma;
use robcal_virtual_cell::synthetic::{CubeLayout, Scenario, cube_points, joints_for_points};

const CENTER: Point3<f64> = Point3::new(1100.0, 0.0, 900.0);

fn base() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(2000.0, 300.0, -400.0),
        rotation_from_fixed_xyz(0.0, 0.0, 45f64.to_radians()),
    )
}

/// The synthetic truth and its calibrated model, identified on a 27-point grid of a 400 mm
/// cube at one tool orientation.
fn calibrated(dir: &Path) -> (Scenario, RobotModelFile, String) {
    let nominal = robcal::io::load_robot(Path::new(&nominal_path())).unwrap();
    let chain = nominal.chain().clone();
    let sigma = ErrorSigma {
        length: 0.5,
        angle: 0.05f64.to_radians(),
    };
    let scenario = Scenario::with_random_errors(chain.clone(), sigma, 3, base());
    let truth = chain.with_delta(&scenario.delta);
    let grid = cube_points(&CENTER, 400.0, CubeLayout::Grid27);
    let q = joints_for_points(&truth, &grid, &down(), &SEED, &IkOptions::default()).unwrap();
    let rows = scenario.generate(&q).unwrap();
    let path = robcal_tests::identify_rows(dir, &rows, &chain.joint_kinds());
    let text = std::fs::read_to_string(&path).unwrap();
    let model = RobotModelFile::from_toml(&text, "cal.toml").unwrap();
    (scenario, model, path.display().to_string())
}

fn down() -> nalgebra::UnitQuaternion<f64> {
    rotation_from_fixed_xyz(0.0, 90f64.to_radians(), 0.0)
}

const SEED: [f64; 6] = [0.0, 0.0, 0.0, 0.0, 0.5, 0.0];

/// Held-out postures (model joints, rad) and whether each lies outside the calibration's
/// ranges: inside the cube (shrunk towards its centre), and three ways outside — the TCP
/// 150 mm beyond a face, the wrist turned 60° further than any calibration point, and axis 1
/// turned 25° (both).
fn postures(truth: &Chain) -> Vec<(Vec<f64>, bool)> {
    let inner: Vec<Point3<f64>> = cube_points(&CENTER, 400.0, CubeLayout::Grid27)
        .iter()
        .step_by(4)
        .map(|p| CENTER + (p - CENTER) * 0.6)
        .collect();
    let ik = |points: &[Point3<f64>]| {
        joints_for_points(truth, points, &down(), &SEED, &IkOptions::default()).unwrap()
    };
    let mut out: Vec<(Vec<f64>, bool)> = ik(&inner).into_iter().map(|q| (q, false)).collect();
    let beyond = [CENTER + Vector3::new(350.0, 0.0, 0.0)];
    out.push((ik(&beyond)[0].clone(), true));
    let mut wrist = ik(&[CENTER])[0].clone();
    wrist[5] += 60f64.to_radians();
    out.push((wrist, true));
    let mut shoulder = ik(&[CENTER + Vector3::new(0.0, 100.0, 0.0)])[0].clone();
    shoulder[0] += 25f64.to_radians();
    out.push((shoulder, true));
    // Outside postures between inside ones, so that lines are told apart.
    let beyond_at = out.len() - 3;
    out.swap(1, beyond_at);
    out
}

/// Lines (1 is the header) of the postures outside.
fn outside_lines(postures: &[(Vec<f64>, bool)]) -> Vec<u64> {
    postures
        .iter()
        .enumerate()
        .filter(|(_, (_, outside))| *outside)
        .map(|(i, _)| i as u64 + 2)
        .collect()
}

/// The lines `file:LINE: outside the calibrated range` that `stderr` warns about.
fn warned_lines(stderr: &str, file: &str) -> Vec<u64> {
    stderr
        .lines()
        .filter_map(|l| {
            let rest = l.split(&format!("{file}:")).nth(1)?;
            let (line, after) = rest.split_once(':')?;
            after
                .contains("outside the calibrated range")
                .then(|| line.parse().unwrap())
        })
        .collect()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn identify_records_where_the_model_holds_and_every_command_flags_what_lies_outside() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, model, cal) = calibrated(dir.path());
    let range = model
        .calibrated_range()
        .expect("identify writes [calibrated_range]");
    println!("calibrated range: {range:?}");
    // The box is the cube in the controller's frame, within the robot's error.
    for axis in 0..3 {
        let (lo, hi) = (range.tcp_min[axis], range.tcp_max[axis]);
        assert!((lo - (CENTER[axis] - 200.0)).abs() < 5.0, "{axis}: {lo}");
        assert!((hi - (CENTER[axis] + 200.0)).abs() < 5.0, "{axis}: {hi}");
    }
    let truth = scenario.chain.with_delta(&scenario.delta);
    let postures = postures(&truth);
    let expected = outside_lines(&postures);

    // A held-out measurement file of those postures.
    let joints: Vec<Vec<f64>> = postures.iter().map(|(q, _)| q.clone()).collect();
    let rows = scenario.generate(&joints).unwrap();
    let kinds = truth.joint_kinds();
    let held = dir.path().join("held-out.csv");
    std::fs::write(
        &held,
        robcal_virtual_cell::synthetic::to_csv(&rows, &kinds).unwrap(),
    )
    .unwrap();
    let held = held.to_str().unwrap();

    // evaluate: a warning per line, the split in the JSON report, `--strict` exits 3.
    let o = robcal(&["evaluate", "--robot", &cal, "--data", held, "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let err = stderr(&o);
    assert_eq!(warned_lines(&err, "held-out.csv"), expected, "{err}");
    assert!(
        err.contains(&format!(
            "{} of {} points lie outside",
            expected.len(),
            postures.len()
        )),
        "{err}"
    );
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let all = &report[0];
    let points = all["points"].as_array().unwrap();
    let mean = |outside: bool| {
        let e: Vec<f64> = points
            .iter()
            .filter(|p| p["outside_range"].as_array().unwrap().is_empty() != outside)
            .map(|p| p["as_given_mm"].as_f64().unwrap())
            .collect();
        (e.len(), e.iter().sum::<f64>() / e.len() as f64)
    };
    for (key, outside) in [("inside", false), ("outside", true)] {
        let (n, m) = mean(outside);
        println!("{key}: {n} points, mean error {m:.4} mm");
        assert_eq!(all[key]["n"].as_u64().unwrap() as usize, n);
        assert!((all[key]["mean"].as_f64().unwrap() - m).abs() < 1e-9);
    }
    assert_eq!(
        all["outside"]["n"].as_u64().unwrap() as usize,
        expected.len()
    );
    let kinds_of = |line: u64| -> Vec<String> {
        points.iter().find(|p| p["line"] == line).unwrap()["outside_range"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["kind"].as_str().unwrap().to_string())
            .collect()
    };
    // The wrist turned further: its joints, not its TCP; the TCP beyond a face: its TCP.
    assert!(kinds_of(expected[0]).contains(&"tcp".to_string()));
    assert!(kinds_of(expected[1]).iter().all(|k| k == "joint"));
    let o = robcal(&["evaluate", "--robot", &cal, "--data", held, "--strict"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));

    // A refit of the base on these points keeps the range of the calibration it refits.
    let refit = dir.path().join("refit.toml");
    let o = robcal(&[
        "identify",
        "--robot",
        &cal,
        "--data",
        held,
        "--refit",
        "base",
        "--output",
        refit.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let refitted =
        RobotModelFile::from_toml(&std::fs::read_to_string(&refit).unwrap(), "refit").unwrap();
    assert_eq!(refitted.calibrated_range(), Some(range));

    // predict: the same lines warned about and marked in `outside_range`.
    let predicted = dir.path().join("predicted.csv");
    let o = robcal(&[
        "predict",
        "--robot",
        &cal,
        "--joints",
        held,
        "--output",
        predicted.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(warned_lines(&stderr(&o), "held-out.csv"), expected);
    let text = std::fs::read_to_string(&predicted).unwrap();
    assert!(text.starts_with("x,y,z,rx,ry,rz,outside_range\n"), "{text}");
    let marked: Vec<u64> = text
        .lines()
        .skip(1)
        .enumerate()
        .filter(|(_, l)| l.ends_with(",1"))
        .map(|(i, _)| i as u64 + 2)
        .collect();
    assert_eq!(marked, expected);

    // compensate: the nominal poses at those joints as controller-frame targets.
    let nominal = robcal::io::load_robot(Path::new(&nominal_path())).unwrap();
    let poses: Vec<Isometry3<f64>> = joints
        .iter()
        .map(|q| nominal.chain().forward(q, &[]))
        .collect();
    let mut targets = String::from("x,y,z,rx,ry,rz\n");
    for p in &poses {
        let t = p.translation.vector;
        let r = fixed_xyz_from_rotation(&p.rotation).map(f64::to_degrees);
        targets.push_str(&format!(
            "{},{},{},{},{},{}\n",
            t.x, t.y, t.z, r[0], r[1], r[2]
        ));
    }
    let targets_path = dir.path().join("targets.csv");
    std::fs::write(&targets_path, targets).unwrap();
    let compensated = dir.path().join("compensated.csv");
    let nominal_file = nominal_path();
    let compensate = |strict: bool| {
        let mut args = vec![
            "compensate",
            "--nominal",
            &nominal_file,
            "--calibrated",
            &cal,
            "--targets",
            targets_path.to_str().unwrap(),
            "--frame",
            "controller",
            "--output",
            compensated.to_str().unwrap(),
            "--iterate",
        ];
        if strict {
            args.push("--strict");
        }
        robcal(&args)
    };
    let o = compensate(false);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(warned_lines(&stderr(&o), "targets.csv"), expected);
    let text = std::fs::read_to_string(&compensated).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let column = header.iter().position(|c| *c == "outside_range").unwrap();
    assert_eq!(header.last(), Some(&"status"));
    let marked: Vec<u64> = text
        .lines()
        .skip(1)
        .enumerate()
        .filter(|(_, l)| l.split(',').nth(column) == Some("1"))
        .map(|(i, _)| i as u64 + 2)
        .collect();
    assert_eq!(marked, expected);
    assert_eq!(compensate(true).status.code(), Some(3));

    // A RAPID module of the same poses: flagged by program line in the report and on stderr.
    let mut module = String::from("MODULE Held\n");
    for (k, (p, q)) in poses.iter().zip(&joints).enumerate() {
        let t = p.translation.vector;
        let r = p.rotation.quaternion();
        module.push_str(&format!(
            "  CONST robtarget p{k} := [[{:.3},{:.3},{:.3}],[{:.9},{:.9},{:.9},{:.9}],{},[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];\n",
            t.x, t.y, t.z, r.w, r.i, r.j, r.k, robcal_tests::rapid_configuration(q, 0)
        ));
    }
    module.push_str("ENDMODULE\n");
    let program = dir.path().join("held.mod");
    std::fs::write(&program, module).unwrap();
    let report = dir.path().join("report.json");
    let o = robcal(&[
        "compensate",
        "--nominal",
        &nominal_file,
        "--calibrated",
        &cal,
        "--program",
        program.to_str().unwrap(),
        "--output",
        dir.path().join("out.mod").to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--iterate",
    ]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    // Program line k + 2 holds p{k}, as the measurement file's line k + 2 holds row k.
    assert_eq!(warned_lines(&err, "held.mod"), expected, "{err}");
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let flagged: Vec<u64> = rows
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| !r["outside_range"].as_array().unwrap().is_empty())
        .map(|r| r["line"].as_u64().unwrap())
        .collect();
    assert_eq!(flagged, expected);
}
