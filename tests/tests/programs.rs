//! `robcal identify` → `robcal compensate --program` with the real binary and plugins: a RAPID
//! module and a KRL data file compensated in place, the compensated targets run through the
//! true (synthetic) robot, and targets that cannot be compensated reported by line.

use std::path::{Path, PathBuf};
use std::process::Output;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use robcal_sdk::ProgramFormat;
use robcal_sdk::kinematics::Chain;
use robcal_sdk::kinematics::ik::{IkOptions, inverse_kinematics};
use robcal_sdk::kinematics::rotation_from_fixed_xyz;
use robcal_sdk::model::RobotModelFile;
use robcal_tests::{far_base, nominal_path, robcal};
use robcal_virtual_cell::robot::ErrorSigma;
use robcal_virtual_cell::synthetic::{CubeLayout, Scenario, cube_points, joints_for_points};

fn data(name: &str) -> String {
    robcal_tests::workspace_root()
        .join("tests/data/programs")
        .join(name)
        .display()
        .to_string()
}

/// The work object of both test programs (RAPID's `wTable`, KRL's `$BASE`): 150, −100, −50 mm,
/// turned 5° about z.
const BASE: &str = "150,-100,-50,0,0,5";

/// Calibrates the IRB2000 (≈ 1 mm errors) on 27 points by `robcal identify`; returns the
/// truth and the calibrated model's path.
fn identify(dir: &Path) -> (Chain, String) {
    let nominal = robcal::io::load_robot(Path::new(&nominal_path())).unwrap();
    let chain = nominal.chain().clone();
    let sigma = ErrorSigma {
        length: 0.5,
        angle: 0.05f64.to_radians(),
    };
    let scenario = Scenario::with_random_errors(chain.clone(), sigma, 5, far_base());
    let truth = chain.with_delta(&scenario.delta);
    let down = rotation_from_fixed_xyz(0.0, 90f64.to_radians(), 0.0);
    let grid = cube_points(&Point3::new(1100.0, 0.0, 900.0), 600.0, CubeLayout::Grid27);
    let seed = [0.0, 0.0, 0.0, 0.0, 0.5, 0.0];
    let q = joints_for_points(&truth, &grid, &down, &seed, &IkOptions::default()).unwrap();
    let rows = scenario.generate(&q).unwrap();
    let cal = robcal_tests::identify_rows(dir, &rows, &chain.joint_kinds());
    (truth, cal.display().to_string())
}

/// [`identify`] on the 27 points in both wrist configurations (axes 4 and 6 half a turn
/// round, axis 5 negated), so that the calibration predicts either.
fn identify_both_wrists(dir: &Path) -> (Chain, String) {
    let nominal = robcal::io::load_robot(Path::new(&nominal_path())).unwrap();
    let chain = nominal.chain().clone();
    let sigma = ErrorSigma {
        length: 0.5,
        angle: 0.05f64.to_radians(),
    };
    let scenario = Scenario::with_random_errors(chain.clone(), sigma, 5, far_base());
    let truth = chain.with_delta(&scenario.delta);
    let down = rotation_from_fixed_xyz(0.0, 90f64.to_radians(), 0.0);
    let grid = cube_points(&Point3::new(1100.0, 0.0, 900.0), 600.0, CubeLayout::Grid27);
    let seed = [0.0, 0.0, 0.0, 0.0, 0.5, 0.0];
    let mut q = joints_for_points(&truth, &grid, &down, &seed, &IkOptions::default()).unwrap();
    let flipped: Vec<Vec<f64>> = q.iter().map(|q| other_wrist(q).to_vec()).collect();
    q.extend(flipped);
    let rows = scenario.generate(&q).unwrap();
    let cal = robcal_tests::identify_rows(dir, &rows, &chain.joint_kinds());
    (truth, cal.display().to_string())
}

/// The same pose in the other wrist: axes 4 and 6 half a turn round, axis 5 negated.
fn other_wrist(q: &[f64]) -> [f64; 6] {
    let pi = std::f64::consts::PI;
    let half = |v: f64| if v > 0.0 { v - pi } else { v + pi };
    [q[0], q[1], q[2], half(q[3]), -q[4], half(q[5])]
}

fn format(name: &str) -> Box<dyn ProgramFormat> {
    robcal_tests::registry()
        .create::<dyn ProgramFormat>(name, "", "test")
        .unwrap()
}

/// Checks that `output` equals `input` byte for byte outside the number spans of the targets.
fn only_spans_differ(format: &dyn ProgramFormat, input: &str, output: &str) {
    let program = format.parse(input).unwrap();
    let compensated = format.parse(output).unwrap();
    assert_eq!(program.targets.len(), compensated.targets.len());
    let spans = |p: &robcal_sdk::Program| {
        let mut s: Vec<(usize, usize)> = p
            .targets
            .iter()
            .flat_map(|t| t.spans.iter().copied())
            .collect();
        s.sort();
        s
    };
    let (a, b) = (spans(&program), spans(&compensated));
    let (mut i, mut j) = (0, 0);
    for (sa, sb) in a.iter().zip(&b) {
        assert_eq!(&input[i..sa.0], &output[j..sb.0], "outside the spans");
        i = sa.1;
        j = sb.1;
    }
    assert_eq!(&input[i..], &output[j..]);
}

/// The calibrated model's controller frame (measuring ← controller), as its calibration
/// registered it.
fn controller_frame(cal: &str) -> Isometry3<f64> {
    let calibrated =
        RobotModelFile::from_toml(&std::fs::read_to_string(cal).unwrap(), "cal.toml").unwrap();
    calibrated.controller_frame().unwrap().isometry()
}

/// Where the true robot lands when the controller runs `sent` (its base frame) by its nominal
/// IK from `seed`: the distance (mm) from `desired` (measuring frame), and the joints.
fn landing(
    truth: &Chain,
    sent: &Isometry3<f64>,
    seed: &[f64],
    desired: &Isometry3<f64>,
) -> (f64, Vec<f64>) {
    let nominal = robcal::io::load_robot(Path::new(&nominal_path())).unwrap();
    let q = inverse_kinematics(nominal.chain(), sent, seed, &[], &IkOptions::default()).unwrap();
    let landed = far_base() * truth.forward(&q, &[]);
    (
        (landed.translation.vector - desired.translation.vector).norm(),
        q,
    )
}

/// Runs the program's targets as the controller would (its nominal IK of `wobj · target`) on
/// the true robot; the largest distance (mm) from the programmed positions, as the calibration
/// registered the controller's frame in the measuring frame. `skip`: targets not compared.
fn worst_landing(
    truth: &Chain,
    cal: &str,
    format: &dyn ProgramFormat,
    programmed: &str,
    compensated: &str,
    wobj: &Isometry3<f64>,
    skip: &[&str],
) -> (f64, f64) {
    let frame = controller_frame(cal);
    let before = format.parse(programmed).unwrap();
    let after = format.parse(compensated).unwrap();
    let mut seed = vec![0.0; 6];
    let (mut worst_before, mut worst_after) = (0.0f64, 0.0f64);
    for (p, c) in before.targets.iter().zip(&after.targets) {
        if skip.contains(&p.name.as_str()) {
            continue;
        }
        let desired = frame * wobj * p.pose;
        let (miss_before, _) = landing(truth, &(wobj * p.pose), &seed, &desired);
        let (miss_after, q) = landing(truth, &(wobj * c.pose), &seed, &desired);
        seed = q;
        worst_before = worst_before.max(miss_before);
        worst_after = worst_after.max(miss_after);
    }
    (worst_before, worst_after)
}

fn wobj() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(150.0, -100.0, -50.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 5f64.to_radians()),
    )
}

fn compensate(extra: &[&str]) -> Output {
    let mut args = vec!["compensate", "--nominal"];
    let nominal = nominal_path();
    args.push(&nominal);
    args.extend_from_slice(extra);
    args.push("--iterate");
    robcal(&args)
}

/// Compensates the test program `name` with the calibrated model `cal` into `dir`, with a JSON
/// report; asserts success. The input text, the output text and the report's path.
fn compensate_with_report(dir: &Path, cal: &str, name: &str) -> (String, String, PathBuf) {
    let output = dir.join(name);
    let report = dir.join("report.json");
    let o = compensate(&[
        "--calibrated",
        cal,
        "--program",
        &data(name),
        "--output",
        output.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let input = std::fs::read_to_string(data(name)).unwrap();
    let out = std::fs::read_to_string(&output).unwrap();
    (input, out, report)
}

#[test]
fn a_rapid_module_is_compensated_in_place_and_lands_the_true_robot_on_its_targets() {
    let dir = tempfile::tempdir().unwrap();
    let (truth, cal) = identify(dir.path());
    let (input, out, report) = compensate_with_report(dir.path(), &cal, "cell.mod");
    assert_ne!(input, out);
    let rapid = format("rapid");
    only_spans_differ(rapid.as_ref(), &input, &out);

    let (before, after) = worst_landing(&truth, &cal, rapid.as_ref(), &input, &out, &wobj(), &[]);
    println!("RAPID: worst landing error before {before:.3} mm, after {after:.4} mm");
    assert!(before > 0.5, "the robot is off by {before:.3} mm only");
    assert!(after <= 0.15, "worst landing error {after:.4} mm");
    // The Offs target alone: its offsets carry its correction on top of p10's.
    let program = rapid.parse(&input).unwrap();
    let others: Vec<&str> = program
        .targets
        .iter()
        .map(|t| t.name.as_str())
        .filter(|n| *n != "Offs(p10)")
        .collect();
    let (offs_before, offs_after) =
        worst_landing(&truth, &cal, rapid.as_ref(), &input, &out, &wobj(), &others);
    println!("RAPID Offs(p10): landing error before {offs_before:.3} mm, after {offs_after:.4} mm");
    assert!(
        offs_before > 0.2,
        "Offs(p10) is off by {offs_before:.3} mm only"
    );
    assert!(offs_after <= 0.15, "Offs(p10) lands {offs_after:.4} mm off");

    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let rows = report.as_array().unwrap();
    assert_eq!(rows.len(), 23);
    assert_eq!(rows[0]["name"], "p10");
    // `Offs(p10, 0, 0, 50)` is a target of its own, landed above (p10 is used directly too).
    assert!(
        rows.iter()
            .any(|r| r["name"] == "Offs(p10)" && r["line"] == 56 && r["status"] == "ok")
    );
    assert_eq!(rows[0]["line"], 16);
    assert!(rows.iter().all(|r| r["status"] == "ok"));
    assert!(
        rows.iter()
            .all(|r| r["correction_mm"].as_f64().unwrap() > 0.1)
    );

    // With the correction limit below the median correction, the larger half is refused by
    // line and left as it was; the rest is still written.
    let mut corrections: Vec<f64> = rows
        .iter()
        .map(|r| r["correction_mm"].as_f64().unwrap())
        .collect();
    corrections.sort_by(f64::total_cmp);
    let limit = 0.5 * (corrections[11] + corrections[12]);
    let limited = dir.path().join("limited.mod");
    let csv_report = dir.path().join("limited.csv");
    let o = compensate(&[
        "--calibrated",
        &cal,
        "--program",
        &data("cell.mod"),
        "--output",
        limited.to_str().unwrap(),
        "--report",
        csv_report.to_str().unwrap(),
        "--max-correction",
        &format!("{limit}"),
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    let limited_text = std::fs::read_to_string(&limited).unwrap();
    only_spans_differ(rapid.as_ref(), &input, &limited_text);
    let before = rapid.parse(&input).unwrap();
    let after = rapid.parse(&limited_text).unwrap();
    let mut refused = 0;
    for (row, (b, a)) in rows.iter().zip(before.targets.iter().zip(&after.targets)) {
        // An Offs target keeps its pose: its offsets take back a correction of its base.
        let unchanged = if b.spans.len() == 3 {
            (a.pose.translation.vector - b.pose.translation.vector).norm() < 1.5e-3
        } else {
            b.spans
                .iter()
                .zip(&a.spans)
                .all(|(sb, sa)| input[sb.0..sb.1] == limited_text[sa.0..sa.1])
        };
        if row["correction_mm"].as_f64().unwrap() > limit {
            refused += 1;
            assert!(unchanged, "{} was changed", b.name);
            let line = format!("cell.mod:{}: {}: ", b.line, b.name);
            assert!(stderr.contains(&line), "{line} not in\n{stderr}");
        } else {
            assert!(!unchanged, "{} was not compensated", b.name);
        }
    }
    assert!(refused >= 10, "{refused}");
    let csv = std::fs::read_to_string(&csv_report).unwrap();
    assert!(
        csv.starts_with("name,line,correction_mm,predicted_residual_mm,outside_range,status\n")
    );
    assert_eq!(
        csv.lines().filter(|l| l.ends_with(",ok")).count(),
        23 - refused
    );
}

#[test]
fn a_rapid_robtarget_array_is_compensated_element_by_element_in_place() {
    let dir = tempfile::tempdir().unwrap();
    let (truth, cal) = identify(dir.path());
    let (input, out, report) = compensate_with_report(dir.path(), &cal, "array.mod");
    let rapid = format("rapid");
    only_spans_differ(rapid.as_ref(), &input, &out);
    let (before, after) = worst_landing(&truth, &cal, rapid.as_ref(), &input, &out, &wobj(), &[]);
    println!("RAPID array: worst landing error before {before:.3} mm, after {after:.4} mm");
    assert!(before > 0.2, "the robot is off by {before:.3} mm only");
    assert!(after <= 0.15, "worst landing error {after:.4} mm");

    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let rows = report.as_array().unwrap();
    let named: Vec<(&str, u64)> = rows
        .iter()
        .map(|r| (r["name"].as_str().unwrap(), r["line"].as_u64().unwrap()))
        .collect();
    assert_eq!(
        named,
        [
            ("path{1}", 7),
            ("path{2}", 8),
            ("path{3}", 9),
            ("path{4}", 10)
        ]
    );
    assert!(rows.iter().all(|r| r["status"] == "ok"));
    assert!(
        rows.iter()
            .all(|r| r["correction_mm"].as_f64().unwrap() > 0.1)
    );
}

/// Compensates the test data file `cell.dat` with the calibrated model `cal` into `output`,
/// its `$BASE` given with `--wobj`, and `extra` arguments.
fn compensate_cell_dat(cal: &str, output: &Path, extra: &[&str]) -> Output {
    let program = data("cell.dat");
    let mut args = vec![
        "--calibrated",
        cal,
        "--program",
        &program,
        "--output",
        output.to_str().unwrap(),
        "--wobj",
        BASE,
    ];
    args.extend_from_slice(extra);
    compensate(&args)
}

#[test]
fn a_krl_data_file_is_compensated_and_its_unreachable_point_reported_by_line() {
    let dir = tempfile::tempdir().unwrap();
    let (truth, cal) = identify(dir.path());
    let output = dir.path().join("cell.dat");
    let o = compensate_cell_dat(&cal, &output, &["--frames", &data("config.dat")]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    let input = std::fs::read_to_string(data("cell.dat")).unwrap();
    let out = std::fs::read_to_string(&output).unwrap();
    let krl = format("krl");
    only_spans_differ(krl.as_ref(), &input, &out);
    let far_line = input.lines().position(|l| l.contains("XFAR")).unwrap() + 1;
    assert!(
        stderr.contains(&format!("cell.dat:{far_line}: XFAR: ")),
        "{stderr}"
    );
    assert!(
        stderr.contains("1 of 23 targets could not be compensated"),
        "{stderr}"
    );
    let far = input.lines().nth(far_line - 1).unwrap();
    assert_eq!(out.lines().nth(far_line - 1).unwrap(), far);

    let (before, after) =
        worst_landing(&truth, &cal, krl.as_ref(), &input, &out, &wobj(), &["XFAR"]);
    println!("KRL: worst landing error before {before:.3} mm, after {after:.4} mm");
    assert!(before > 0.5, "the robot is off by {before:.3} mm only");
    assert!(after <= 0.15, "worst landing error {after:.4} mm");
}

/// `FDAT` records name their points' tools and bases by number: without the controller's
/// `$config.dat` (given with `--frames`) the program is refused naming the frame and the flag;
/// a `$config.dat` whose `BASE_DATA[1]` is not where `--wobj` says the base is lands the robot
/// elsewhere.
#[test]
fn krl_tool_and_base_numbers_come_from_the_config_dat() {
    let dir = tempfile::tempdir().unwrap();
    let (_, cal) = identify(dir.path());
    let output = dir.path().join("cell.dat");
    let o = compensate_cell_dat(&cal, &output, &[]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    let first = std::fs::read_to_string(data("cell.dat"))
        .unwrap()
        .lines()
        .position(|l| l.contains("XP1="))
        .unwrap()
        + 1;
    assert!(
        stderr.contains(&format!("line {first}"))
            && stderr.contains("`BASE_DATA[1]`")
            && stderr.contains("--frames"),
        "{stderr}"
    );
    assert!(!output.exists());

    // A `$config.dat` with its base moved by 40 mm: every FDAT point is placed there.
    let moved = std::fs::read_to_string(data("config.dat"))
        .unwrap()
        .replace("X 150.0,Y -100.0", "X 190.0,Y -100.0");
    let dat = dir.path().join("moved-config.dat");
    std::fs::write(&dat, moved).unwrap();
    let report = dir.path().join("report.json");
    let run = |config: &str, report: &Path| {
        compensate_cell_dat(
            &cal,
            &output,
            &["--frames", config, "--report", report.to_str().unwrap()],
        )
    };
    let corrections = |report: &Path| -> Vec<Option<f64>> {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(report).unwrap()).unwrap();
        v.as_array()
            .unwrap()
            .iter()
            .map(|t| t["correction_mm"].as_f64())
            .collect()
    };
    let same_report = dir.path().join("same.json");
    run(&data("config.dat"), &same_report);
    run(dat.to_str().unwrap(), &report);
    let (same, moved) = (corrections(&same_report), corrections(&report));
    assert_eq!(same.len(), moved.len());
    let differ = same
        .iter()
        .zip(&moved)
        .filter(|(a, b)| matches!((a, b), (Some(a), Some(b)) if (*a - *b).abs() > 1e-3))
        .count();
    assert!(
        differ >= 10,
        "{differ} corrections changed: {same:?} vs {moved:?}"
    );
}

#[test]
fn malformed_programs_and_unknown_frames_are_refused_by_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.mod");
    std::fs::write(
        &bad,
        "MODULE M\n  CONST robtarget p1 := [[1,2],[1,0,0,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];\nENDMODULE\n",
    )
    .unwrap();
    let (_, cal) = identify(dir.path());
    let out = dir.path().join("out.mod");
    let o = compensate(&[
        "--calibrated",
        &cal,
        "--program",
        bad.to_str().unwrap(),
        "--output",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.mod:2:26: expected the position [x, y, z] (mm) of 3 numbers, found 2"),
        "{err}"
    );
    assert!(!out.exists());

    let undeclared = dir.path().join("undeclared.mod");
    std::fs::write(
        &undeclared,
        "MODULE M\n  PROC main()\n    MoveL [[1000,0,900],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]], v100, fine, tool0\\WObj:=wFixture;\n  ENDPROC\nENDMODULE\n",
    )
    .unwrap();
    let o = compensate(&[
        "--calibrated",
        &cal,
        "--program",
        undeclared.to_str().unwrap(),
        "--output",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("line 3: target `MoveL`: work object `wFixture` is neither declared in the program nor given with --wobj wFixture=x,y,z,rx,ry,rz"),
        "{err}"
    );
    let o = compensate(&[
        "--calibrated",
        &cal,
        "--program",
        dir.path().join("prog.txt").to_str().unwrap(),
        "--output",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cannot tell the program format from the extension `txt`"),
        "{err}"
    );
}

/// `--frames` is read with the program's own format: a RAPID module that declares only a
/// `wobjdata` gives the work object a program uses without declaring it; without it the program
/// is refused naming the frame and the flag, and a file that declares no frame is refused by
/// name.
#[test]
fn a_frames_file_is_read_with_the_programs_format() {
    let dir = tempfile::tempdir().unwrap();
    let (_, cal) = identify(dir.path());
    let program = dir.path().join("probe.mod");
    let text = "MODULE Probe\n  PROC main()\n    MoveL [[1000,50,900],[0.707106781,0,0.707106781,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]], v100, fine, tool0\\WObj:=wProbe;\n  ENDPROC\nENDMODULE\n";
    std::fs::write(&program, text).unwrap();
    let frames = dir.path().join("frames.sys");
    std::fs::write(
        &frames,
        "MODULE Frames(SYSMODULE)\n  PERS wobjdata wProbe := [FALSE, TRUE, \"\", [[100, 0, 0], [1, 0, 0, 0]], [[0, 0, 0], [1, 0, 0, 0]]];\nENDMODULE\n",
    )
    .unwrap();
    let empty = dir.path().join("empty.sys");
    std::fs::write(&empty, "MODULE Empty(SYSMODULE)\nENDMODULE\n").unwrap();
    let output = dir.path().join("out.mod");
    let run = |frames: Option<&Path>| {
        let mut args = vec![
            "--calibrated",
            &cal,
            "--program",
            program.to_str().unwrap(),
            "--output",
            output.to_str().unwrap(),
        ];
        if let Some(f) = frames {
            args.extend(["--frames", f.to_str().unwrap()]);
        }
        compensate(&args)
    };
    for (frames, expected) in [
        (
            None,
            "line 3: target `MoveL`: work object `wProbe` is neither declared in the program nor \
             given with --wobj wProbe=x,y,z,rx,ry,rz or in a file given with --frames",
        ),
        (
            Some(empty.as_path()),
            "empty.sys: declares no tool or work object that the program format `rapid` reads",
        ),
    ] {
        let o = run(frames);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{stderr}");
        assert!(stderr.contains(expected), "{stderr}");
        assert!(!output.exists());
    }
    let o = run(Some(&frames));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = std::fs::read_to_string(&output).unwrap();
    only_spans_differ(format("rapid").as_ref(), text, &out);
    assert_ne!(out, text);
}

#[test]
fn a_rapid_targets_configuration_picks_its_solution_and_one_no_solution_has_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (truth, cal) = identify_both_wrists(dir.path());
    let nominal = robcal::io::load_robot(Path::new(&nominal_path())).unwrap();
    let down = rotation_from_fixed_xyz(0.0, 90f64.to_radians(), 0.0);
    let pose = |x: f64, y: f64, z: f64| Isometry3::from_parts(Translation3::new(x, y, z), down);
    let opts = IkOptions::default();
    let seed = [0.0, 0.0, 0.0, 0.0, 0.5, 0.0];
    let pa = pose(1100.0, 50.0, 900.0);
    let pb = pose(1350.0, 250.0, 1150.0);
    let qa = inverse_kinematics(nominal.chain(), &pa, &seed, &[], &opts).unwrap();
    let qb = inverse_kinematics(nominal.chain(), &pb, &qa, &[], &opts).unwrap();
    let qb_flip = other_wrist(&qb);
    let robtarget = |name: &str, p: &Isometry3<f64>, configuration: &str| {
        let t = p.translation.vector;
        let r = p.rotation.quaternion();
        format!(
            "  CONST robtarget {name} := [[{:.3},{:.3},{:.3}],[{:.9},{:.9},{:.9},{:.9}],{configuration},[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];\n",
            t.x, t.y, t.z, r.w, r.i, r.j, r.k
        )
    };
    let program = format!(
        "MODULE Config\n{}{}{}  PROC main()\n    MoveJ pA, v100, fine, tool0;\n    MoveJ pB, v100, fine, tool0;\n    MoveJ pC, v100, fine, tool0;\n  ENDPROC\nENDMODULE\n",
        robtarget("pA", &pa, &robcal_tests::rapid_configuration(&qa, 0)),
        robtarget("pB", &pb, &robcal_tests::rapid_configuration(&qb_flip, 0)),
        // Behind axis 1: no solution of a target in front of it.
        robtarget("pC", &pb, &robcal_tests::rapid_configuration(&qb, 4)),
    );
    let input = dir.path().join("config.mod");
    std::fs::write(&input, &program).unwrap();
    let output = dir.path().join("config-compensated.mod");
    let o = compensate(&[
        "--calibrated",
        &cal,
        "--program",
        input.to_str().unwrap(),
        "--output",
        output.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains(
            "config.mod:4: pC: no inverse kinematics solution has the program's configuration"
        ),
        "{stderr}"
    );
    assert!(
        stderr.contains("1 of 3 targets could not be compensated"),
        "{stderr}"
    );
    let out = std::fs::read_to_string(&output).unwrap();
    let rapid = format("rapid");
    only_spans_differ(rapid.as_ref(), &program, &out);
    assert_eq!(
        out.lines().nth(3),
        program.lines().nth(3),
        "pC is left as it was"
    );

    // pB compensated in its own wrist lands the true robot on it, run by the controller's
    // nominal IK from that wrist.
    let desired = controller_frame(&cal) * pb;
    let compensated = rapid.parse(&out).unwrap();
    let (before, _) = landing(&truth, &pb, &qb_flip, &desired);
    let (after, q) = landing(&truth, &compensated.targets[1].pose, &qb_flip, &desired);
    println!("pB in the other wrist: landing error before {before:.3} mm, after {after:.4} mm");
    assert!(q[4] * qb[4] < 0.0, "the other wrist: {q:?}");
    assert!(before > 0.2, "the robot is off by {before:.3} mm only");
    assert!(after <= 0.15, "landing error {after:.4} mm");
}

#[test]
fn the_compensated_program_never_replaces_its_input_and_is_written_whole() {
    let dir = tempfile::tempdir().unwrap();
    let (_, cal) = identify(dir.path());
    let program = dir.path().join("cell.mod");
    let input = std::fs::read_to_string(data("cell.mod")).unwrap();
    std::fs::write(&program, &input).unwrap();
    let o = compensate(&[
        "--calibrated",
        &cal,
        "--program",
        program.to_str().unwrap(),
        "--output",
        program.to_str().unwrap(),
        "--wobj",
        &format!("wTable={BASE}"),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("it is the input file"), "{err}");
    assert_eq!(std::fs::read_to_string(&program).unwrap(), input);

    // A report that cannot be written leaves no compensated program either.
    let output = dir.path().join("out.mod");
    let o = compensate(&[
        "--calibrated",
        &cal,
        "--program",
        program.to_str().unwrap(),
        "--output",
        output.to_str().unwrap(),
        "--report",
        dir.path().join("missing/report.csv").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("missing/report.csv"), "{err}");
    assert!(!output.exists());
    let partial = std::fs::read_dir(dir.path())
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .contains("partial")
        })
        .count();
    assert_eq!(partial, 0, "no temporary file is left");
}

/// The program format of `examples/vendor-format` (ACME point lists, `.pts`), built out of tree
/// as a vendor would and loaded from its own folder: robcal picks it by the extension,
/// compensates the list in place, and each compensated target lands the true robot on the
/// programmed one in the wrist its configuration names; a target no solution of which has its
/// configuration is refused by line, and configuration letters the format cannot read are
/// refused by line and column.
#[test]
fn a_program_format_built_out_of_tree_compensates_its_own_programs() {
    let plugins = robcal_tests::fixture_plugin_dir().display().to_string();
    let dir = tempfile::tempdir().unwrap();
    let (truth, cal) = identify_both_wrists(dir.path());
    let nominal = robcal::io::load_robot(Path::new(&nominal_path())).unwrap();
    let opts = IkOptions::default();
    let seed = [0.0, 0.0, 0.0, 0.0, 0.5, 0.0];
    let positions = [
        [1100.0, 50.0, 900.0],
        [1350.0, 250.0, 1150.0],
        [900.0, -200.0, 700.0],
        [1250.0, -150.0, 1000.0],
        [1000.0, 200.0, 1100.0],
        [1200.0, 100.0, 800.0],
    ];
    // Tool down; every other target in the other wrist. The programmed joints are where the
    // controller's IK starts for the target's configuration.
    let down = rotation_from_fixed_xyz(0.0, 90f64.to_radians(), 0.0);
    let mut list = String::from("# ACME point list: name x y z rx ry rz configuration\n");
    let mut programmed = Vec::new();
    for (i, [x, y, z]) in positions.into_iter().enumerate() {
        let pose = Isometry3::from_parts(Translation3::new(x, y, z), down);
        let q = inverse_kinematics(nominal.chain(), &pose, &seed, &[], &opts).unwrap();
        let q = if i % 2 == 1 {
            other_wrist(&q).to_vec()
        } else {
            q
        };
        let wrist = if q[4] < 0.0 { 'F' } else { 'N' };
        list.push_str(&format!("P{} {x} {y} {z} 0 90 0 {wrist}UT\n", i + 1));
        programmed.push((pose, q));
    }
    // In front of axis 1: no solution has the wrist centre behind it. The warm start is P6's,
    // in the other wrist.
    list.push_str("PB 1100 0 1000 0 90 0 NUB\n");
    // Compensates the list `text` as `name`, with the format's folder on the plugin path;
    // the output's path.
    let compensate_list = |name: &str, text: &str| {
        let input = dir.path().join(name);
        std::fs::write(&input, text).unwrap();
        let output = dir.path().join(format!("compensated-{name}"));
        let o = compensate(&[
            "--calibrated",
            &cal,
            "--program",
            input.to_str().unwrap(),
            "--output",
            output.to_str().unwrap(),
            "--plugin-dir",
            &plugins,
        ]);
        (o, output)
    };
    let (o, output) = compensate_list("cell.pts", &list);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains(
            "cell.pts:8: PB: no inverse kinematics solution has the program's configuration \
             NUB (the nearest has FUT)"
        ),
        "{stderr}"
    );
    assert!(
        stderr.contains("1 of 7 targets could not be compensated"),
        "{stderr}"
    );
    let out = std::fs::read_to_string(&output).unwrap();
    let registry = robcal::plugins::PluginRegistry::discover(&[plugins.clone().into()]).unwrap();
    let acme = registry
        .create::<dyn ProgramFormat>("acme-points", "", "test")
        .unwrap();
    only_spans_differ(acme.as_ref(), &list, &out);
    assert_eq!(
        out.lines().nth(7),
        list.lines().nth(7),
        "PB is left as it was"
    );

    let frame = controller_frame(&cal);
    let compensated = acme.parse(&out).unwrap();
    let (mut worst_before, mut worst_after) = (0.0f64, 0.0f64);
    for ((pose, q), target) in programmed.iter().zip(&compensated.targets) {
        let land = |sent: &Isometry3<f64>| {
            let (miss, joints) = landing(&truth, sent, q, &(frame * pose));
            assert!(joints[4] * q[4] > 0.0, "{}: the wrist changed", target.name);
            miss
        };
        worst_before = worst_before.max(land(pose));
        worst_after = worst_after.max(land(&target.pose));
    }
    println!(
        "ACME point list (both wrists): worst landing error before {worst_before:.3} mm, after \
         {worst_after:.4} mm"
    );
    assert!(
        worst_before > 0.2,
        "the robot is off by {worst_before:.3} mm only"
    );
    assert!(
        worst_after <= 0.15,
        "worst landing error {worst_after:.4} mm"
    );

    // Letters the format does not read: the list is refused, nothing is written.
    let (o, refused) = compensate_list("bad.pts", "P1 1100 50 900 0 90 0 NXT\n");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("bad.pts:1:23: target `P1`: configuration `NXT`: expected N or F"),
        "{stderr}"
    );
    assert!(!refused.exists());
}
