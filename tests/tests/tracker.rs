//! End to end with a laser tracker: the real `robcal` binary runs the `leica-emscon` device
//! against the virtual cell's emScon simulator over a loopback TCP socket
//! (configs/jobs/irb2000-virtual-tracker*.toml), clean, 6-DoF, with faults, and silent.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use robcal_tests::{assert_success, robcal_bin, set, workspace_root};
use robcal_virtual_cell::{ControllerSettings, SimulatedRobot};

fn read_job(name: &str) -> toml::Table {
    let path = workspace_root().join("configs/jobs").join(name);
    let text = std::fs::read_to_string(&path).unwrap();
    toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn write_job(dir: &Path, job: &toml::Table) -> PathBuf {
    let path = dir.join("job.toml");
    std::fs::write(&path, toml::to_string(job).unwrap()).unwrap();
    path
}

/// Runs `robcal` from the repository root (the 6-DoF job names robot files relative to it).
fn robcal(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(robcal_bin())
        .current_dir(workspace_root())
        .args(args)
        .output()
        .unwrap()
}

fn run(job: &Path, output: &Path) -> Output {
    robcal(&[
        "run".as_ref(),
        job.as_os_str(),
        "--output".as_ref(),
        output.as_os_str(),
        "--quiet".as_ref(),
    ])
}

fn report(output: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(output.join("report.json")).unwrap()).unwrap()
}

/// The journal's points as (role, index), checking that none is there twice.
fn journal_points(output: &Path) -> Vec<(String, u64)> {
    let text = std::fs::read_to_string(output.join("journal.jsonl")).unwrap();
    let points: Vec<(String, u64)> = text
        .lines()
        .skip(1)
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            (
                v["role"].as_str().unwrap().to_owned(),
                v["index"].as_u64().unwrap(),
            )
        })
        .collect();
    let unique: HashSet<_> = points.iter().collect();
    assert_eq!(unique.len(), points.len(), "a point journaled twice");
    points
}

/// The tracker job cut to two volumes with three held-out points each and no validation:
/// 12 + 3 + 27 + 3 = 45 planned points.
fn small_tracker_job() -> (toml::Table, usize) {
    let mut job = read_job("irb2000-virtual-tracker.toml");
    let volumes = job["volume"].as_array().unwrap().clone();
    let keep: Vec<toml::Value> = volumes
        .into_iter()
        .filter(|v| ["external-left", "internal-200"].contains(&v["name"].as_str().unwrap()))
        .collect();
    job.insert("volume".into(), toml::Value::Array(keep));
    job.remove("validation");
    job.remove("controller_model");
    set(&mut job, &["plan"], "held_out", 3);
    (job, 45)
}

#[test]
fn the_tracker_job_calibrates_every_region_to_the_trackers_precision() {
    let dir = tempfile::tempdir().unwrap();
    let mut job = read_job("irb2000-virtual-tracker.toml");
    let trace = dir.path().join("tracker.trace");
    set(
        &mut job,
        &["device", "settings"],
        "trace_file",
        trace.to_str().unwrap(),
    );
    let out_dir = dir.path().join("out");
    let out = run(&write_job(dir.path(), &job), &out_dir);
    assert_success(&out);
    let r = report(&out_dir);
    let regions = r["regions"].as_array().unwrap();
    assert_eq!(regions.len(), 5);
    for region in regions {
        let name = region["name"].as_str().unwrap();
        let before = region["before"]["mean"].as_f64().unwrap();
        let after = region["after"]["mean"].as_f64().unwrap();
        println!("{name}: before {before:.3} mm, after {after:.3} mm");
        assert!(before >= 1.4, "{name}: before {before} mm");
        assert!(
            after <= 0.1,
            "{name}: after {after} mm (≤ 0.3 with the arm)"
        );
        assert!(
            region["evaluation_points"].as_u64().unwrap() >= 10,
            "{name}"
        );
    }
    // After the first points the host predicts the TCP and the tracker points its beam there:
    // one GoPosition (40 bytes, command 55) per point but the first four.
    let trace = std::fs::read_to_string(&trace).unwrap();
    let go_positions = trace
        .lines()
        .filter(|l| l.contains("> 28 00 00 00 00 00 00 00 37 00 00 00"))
        .count();
    let points = journal_points(&out_dir).len();
    assert_eq!(go_positions, points - 4, "{points} points");
}

/// The virtual cell's seed for the 6-DoF test's true errors.
const TRUTH_SEED: i64 = 4;

#[test]
fn a_six_dof_probe_identifies_the_tool_orientation() {
    let dir = tempfile::tempdir().unwrap();
    // The job's cell with true tool tilts of 0.18° and 0.32° (seed 4): far enough above the
    // probe's standard errors (≈ 0.003°) that "within 3 standard errors" says something.
    let mut six_dof = read_job("irb2000-virtual-tracker-6dof.toml");
    set(
        &mut six_dof,
        &["controller", "settings"],
        "seed",
        TRUTH_SEED,
    );
    let job_path = write_job(dir.path(), &six_dof);
    let out_dir = dir.path().join("out");
    let out = run(&job_path, &out_dir);
    assert_success(&out);

    // `robcal check` states the rank with and without the orientation rows.
    let check = robcal(&["check".as_ref(), job_path.as_os_str()]);
    assert_success(&check);
    let text = String::from_utf8_lossy(&check.stdout).into_owned();
    let rank = |label: &str| -> usize {
        let line = text
            .lines()
            .find(|l| l.contains(label))
            .unwrap_or_else(|| panic!("no `{label}` in:\n{text}"));
        let after = line.split("rank ").nth(1).unwrap();
        after.split(' ').next().unwrap().parse().unwrap()
    };
    let (position_only, with_orientation) = (rank("position only"), rank("with orientation"));
    println!("check: rank {position_only} position only, {with_orientation} with orientation");
    assert!(with_orientation > position_only, "{text}");

    // The run's identification: more directions than position-only, and the tool orientation
    // within 3 standard errors of the cell's true errors.
    let r = report(&out_dir);
    let cal = &r["calibration"];
    let identified_rank = cal["identifiability"]["rank"].as_u64().unwrap() as usize;
    let mut settings = six_dof["controller"]["settings"]
        .as_table()
        .unwrap()
        .clone();
    let robot = workspace_root().join("configs/robots/irb2000-6dof.toml");
    settings.insert("robot".into(), robot.to_str().unwrap().into());
    let truth = SimulatedRobot::from_settings(
        &ControllerSettings::from_toml(&toml::to_string(&settings).unwrap()).unwrap(),
    )
    .unwrap();
    let names: Vec<String> = truth
        .nominal()
        .chain()
        .error_parameters()
        .iter()
        .map(|p| p.name.clone())
        .collect();
    for name in ["6.Rx", "6.Ry"] {
        let p = cal["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == name)
            .unwrap();
        assert!(p["identifiable"].as_bool().unwrap(), "{name}: {p}");
        let delta = p["delta"].as_f64().unwrap();
        let se = p["std_error"].as_f64().unwrap();
        let i = names.iter().position(|n| n == name).unwrap();
        let want = truth.true_delta()[i].to_degrees();
        println!("{name}: identified {delta:.5}° ± {se:.5}°, true {want:.5}°");
        assert!(
            (delta - want).abs() <= 3.0 * se,
            "{name}: {delta} vs {want} ± {se}"
        );
        assert!(
            want.abs() > 10.0 * se,
            "{name}: a true error too small to tell ({want}°)"
        );
    }
    // The same plan measured position-only.
    let plain = tempfile::tempdir().unwrap();
    let out3 = plain.path().join("out");
    let mut job = six_dof.clone();
    set(&mut job, &["simulator", "emscon"], "probe_6dof", false);
    set(&mut job, &["device", "settings"], "six_dof", false);
    job.remove("validation");
    let out = run(&write_job(plain.path(), &job), &out3);
    assert_success(&out);
    let position_rank = report(&out3)["calibration"]["identifiability"]["rank"]
        .as_u64()
        .unwrap() as usize;
    println!("run: rank {identified_rank} with orientation, {position_rank} position only");
    assert!(identified_rank > position_rank);
}

#[test]
fn beam_breaks_a_dropped_connection_and_garbage_lose_no_point_and_repeat_none() {
    let dir = tempfile::tempdir().unwrap();
    let (mut job, planned) = small_tracker_job();
    let faults = ["simulator", "emscon", "faults"];
    set(&mut job, &faults, "seed", 7);
    set(&mut job, &faults, "beam_break_share", 0.05);
    set(&mut job, &faults, "beam_break_requests", 3);
    set(
        &mut job,
        &faults,
        "disconnect_at",
        toml::Value::Array(vec![40.into()]),
    );
    set(&mut job, &faults, "garbage_share", 0.01);
    set(&mut job, &["device", "settings"], "reply_timeout_ms", 500);
    let out_dir = dir.path().join("out");
    let out = run(&write_job(dir.path(), &job), &out_dir);
    assert_success(&out);
    assert_eq!(journal_points(&out_dir).len(), planned);
}

#[test]
fn a_tracker_that_never_answers_is_named_and_the_journal_kept() {
    let dir = tempfile::tempdir().unwrap();
    let (mut job, planned) = small_tracker_job();
    // Setup and Initialize (6 requests), then 10 points of two requests each, then silence.
    set(
        &mut job,
        &["simulator", "emscon", "faults"],
        "silent_after",
        26,
    );
    set(&mut job, &["device", "settings"], "reply_timeout_ms", 300);
    set(&mut job, &["device", "settings"], "reconnects", 2);
    let out_dir = dir.path().join("out");
    let out = run(&write_job(dir.path(), &job), &out_dir);
    assert!(!out.status.success(), "a silent tracker must fail the run");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("127.0.0.1:") && stderr.contains("3 connections"),
        "{stderr}"
    );
    let points = journal_points(&out_dir);
    assert!(
        !points.is_empty() && points.len() < planned,
        "{}",
        points.len()
    );
}

#[test]
fn the_real_cell_template_passes_check() {
    let job = workspace_root().join("configs/jobs/irb2000-at960.toml");
    let out = robcal(&["check".as_ref(), job.as_os_str()]);
    assert_success(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("with orientation"), "{text}");
}
