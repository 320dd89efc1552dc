//! The calibration job end to end: the real `robcal` binary on the default job (virtual cell,
//! plugins loaded by dlopen), its headline numbers, determinism, and bad jobs.

use std::path::{Path, PathBuf};

use robcal_tests::{robcal, run_job};
use serde_json::Value;

fn default_job() -> PathBuf {
    robcal_tests::workspace_root().join("configs/jobs/irb2000-virtual.toml")
}

fn run_default(out: &Path) -> Value {
    let o = robcal(&[
        "run",
        default_job().to_str().unwrap(),
        "--quiet",
        "--output",
        out.to_str().unwrap(),
    ]);
    assert!(
        o.status.success(),
        "robcal run failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("before") && stdout.contains("internal-200"),
        "no region table:\n{stdout}"
    );
    for f in [
        "calibrated.toml",
        "measurements.csv",
        "held-out.csv",
        "journal.jsonl",
        "regions.txt",
    ] {
        assert!(out.join(f).is_file(), "{f} not written");
    }
    serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap()
}

fn mean(v: &Value) -> f64 {
    v["mean"].as_f64().expect("a mean")
}

/// The paper's headline on the virtual cell: ≥ 1.4 mm before, ≤ 0.3 mm after, in every region;
/// compensated validation targets land within 0.3 mm where uncompensated ones miss by ≥ 1.4 mm.
#[test]
fn default_job_reproduces_the_papers_headline() {
    let dir = tempfile::tempdir().unwrap();
    let report = run_default(dir.path());
    for c in report["job"]["components"].as_array().unwrap() {
        let version = c["library"]["version"].as_str();
        assert!(
            version.is_some_and(|v| !v.is_empty()),
            "no library version for {c}"
        );
    }
    let regions = report["regions"].as_array().unwrap();
    assert_eq!(regions.len(), 5);
    for r in regions {
        let (before, after) = (mean(&r["before"]), mean(&r["after"]));
        println!("{}: before {before:.3} mm, after {after:.3} mm", r["name"]);
        assert!(before >= 1.4, "{}: before {before:.3} mm < 1.4", r["name"]);
        assert!(after <= 0.3, "{}: after {after:.3} mm > 0.3", r["name"]);
        // The headline holds across orientations: held-out points at random orientations
        // (30° cone, wrist turned) are as good as those at the calibration orientation.
        let across = mean(&r["across_orientations"]["after"]);
        let at = mean(&r["at_orientation"]["after"]);
        assert_eq!(
            across, after,
            "{}: before/after are the across set",
            r["name"]
        );
        assert!(
            across <= 1.5 * at,
            "{}: across orientations {across:.3} mm > 1.5 × {at:.3} mm at the orientation",
            r["name"]
        );
        assert!(mean(&r["across_orientations"]["before"]) >= 1.4);
        assert!(
            mean(&r["outside"]["after"]) <= 0.3,
            "{}: outside the cube {}",
            r["name"],
            r["outside"]
        );
    }
    let validation = report["validation"].as_array().unwrap();
    assert_eq!(validation.len(), 5);
    let avg =
        |key: &str| validation.iter().map(|v| mean(&v[key])).sum::<f64>() / validation.len() as f64;
    let (uncomp, comp, iter) = (avg("uncompensated"), avg("compensated"), avg("iterated"));
    println!("validation: uncompensated {uncomp:.3}, compensated {comp:.3}, iterated {iter:.3} mm");
    assert!(
        uncomp >= 1.4,
        "uncompensated targets miss by only {uncomp:.3} mm"
    );
    for v in validation {
        assert!(
            mean(&v["compensated"]) <= 0.3,
            "{}: compensated {}",
            v["region"],
            v["compensated"]
        );
        assert!(
            mean(&v["iterated"]) <= 0.3,
            "{}: iterated {}",
            v["region"],
            v["iterated"]
        );
        // Measured landings differ by the arm's noise; the model's prediction shows the method.
        assert!(
            mean(&v["iterated_predicted"]) <= mean(&v["compensated_predicted"]),
            "{}: iterated predicted {} > linearised {}",
            v["region"],
            v["iterated_predicted"],
            v["compensated_predicted"]
        );
    }
    // The calibrated model is a robot file the tools accept.
    let o = robcal(&[
        "evaluate",
        "--robot",
        dir.path().join("calibrated.toml").to_str().unwrap(),
        "--data",
        dir.path().join("held-out.csv").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn without_date(mut report: Value) -> Value {
    report["job"]["date"] = Value::Null;
    report
}

/// Same seed, same outputs, byte for byte (the report's date aside); resuming a finished run
/// repeats no point.
#[test]
fn same_seed_gives_identical_outputs_and_resume_repeats_nothing() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let ra = run_default(a.path());
    let rb = run_default(b.path());
    for f in [
        "measurements.csv",
        "held-out.csv",
        "calibrated.toml",
        "calibrated-internal-200.toml",
        "regions.txt",
    ] {
        let (x, y) = (
            std::fs::read(a.path().join(f)).unwrap(),
            std::fs::read(b.path().join(f)).unwrap(),
        );
        assert!(x == y, "{f} differs between two runs with the same seed");
    }
    assert!(
        without_date(ra) == without_date(rb),
        "report.json differs between two runs with the same seed"
    );
    let journal = std::fs::read(a.path().join("journal.jsonl")).unwrap();
    let o = robcal(&[
        "run",
        default_job().to_str().unwrap(),
        "--quiet",
        "--resume",
        "--output",
        a.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(a.path().join("journal.jsonl")).unwrap(),
        journal,
        "resume re-acquired points"
    );
    // A second plain run into the same folder recognises the finished run: it re-analyses it
    // from the journal, moving nothing, and writes the same outputs.
    let calibrated = std::fs::read(a.path().join("calibrated.toml")).unwrap();
    let o = robcal(&[
        "run",
        default_job().to_str().unwrap(),
        "--quiet",
        "--output",
        a.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("re-analysed from its journal"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert_eq!(
        std::fs::read(a.path().join("journal.jsonl")).unwrap(),
        journal
    );
    assert_eq!(
        std::fs::read(a.path().join("calibrated.toml")).unwrap(),
        calibrated
    );
    // An unfinished run is not taken for a finished one: it needs --resume (or --force).
    let text = String::from_utf8(journal.clone()).unwrap();
    let half: String = text.lines().take(20).map(|l| format!("{l}\n")).collect();
    std::fs::write(a.path().join("journal.jsonl"), &half).unwrap();
    let o = robcal(&[
        "run",
        default_job().to_str().unwrap(),
        "--quiet",
        "--output",
        a.path().to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--resume") && err.contains("--force"), "{err}");
    assert_eq!(
        std::fs::read_to_string(a.path().join("journal.jsonl")).unwrap(),
        half
    );
}

/// The README's main command, twice into one folder: both runs succeed (the second re-analyses
/// the first's journal), and `--force` starts over.
#[test]
fn the_main_command_runs_twice() {
    let dir = tempfile::tempdir().unwrap();
    run_default(dir.path());
    run_default(dir.path());
    let o = robcal(&[
        "run",
        default_job().to_str().unwrap(),
        "--quiet",
        "--force",
        "--output",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!String::from_utf8_lossy(&o.stdout).contains("re-analysed"));
}

/// A run stopped after some points and resumed (a fresh virtual cell, as after a kill) writes
/// the same outputs byte for byte as one that never stopped (the report's date aside): the
/// cell's noise is keyed to the commanded pose, not to the number of draws before it.
#[test]
fn a_resumed_run_gives_the_unbroken_runs_outputs() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let ra = run_default(a.path());
    run_default(b.path());
    let journal = std::fs::read_to_string(b.path().join("journal.jsonl")).unwrap();
    let lines: Vec<&str> = journal.lines().collect();
    for entry in std::fs::read_dir(b.path()).unwrap() {
        std::fs::remove_file(entry.unwrap().path()).unwrap();
    }
    // The header and the first 40 points survived the stop; the 41st was being written.
    let kept: String = lines[..41].iter().map(|l| format!("{l}\n")).collect();
    std::fs::write(b.path().join("journal.jsonl"), kept + &lines[41][..20]).unwrap();
    let o = robcal(&[
        "run",
        default_job().to_str().unwrap(),
        "--quiet",
        "--resume",
        "--output",
        b.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "measurements.csv",
        "held-out.csv",
        "calibrated.toml",
        "calibrated-external-left.toml",
        "controller-model.toml",
        "regions.txt",
    ] {
        let (x, y) = (
            std::fs::read(a.path().join(f)).unwrap(),
            std::fs::read(b.path().join(f)).unwrap(),
        );
        assert!(x == y, "{f} differs between a resumed and an unbroken run");
    }
    let rb: Value =
        serde_json::from_str(&std::fs::read_to_string(b.path().join("report.json")).unwrap())
            .unwrap();
    assert!(without_date(ra) == without_date(rb), "report.json differs");
}

/// `--resume` checks every journal entry against the plan before anything is fitted.
#[test]
fn resume_refuses_journal_entries_that_are_not_the_plans() {
    let dir = tempfile::tempdir().unwrap();
    run_default(dir.path());
    let journal = std::fs::read_to_string(dir.path().join("journal.jsonl")).unwrap();
    let lines: Vec<&str> = journal.lines().collect();
    let entry: Value = serde_json::from_str(lines[3]).unwrap();
    type Change = Box<dyn Fn(&mut Value)>;
    let cases: Vec<(&str, Change, &str)> = vec![
        (
            "five joints",
            Box::new(|e| {
                e["joints"].as_array_mut().unwrap().pop();
            }),
            "5 joint values",
        ),
        (
            "far joints",
            Box::new(|e| e["joints"][1] = Value::from(80.0)),
            "q2 = 80",
        ),
        (
            "huge x",
            Box::new(|e| e["measured"][0] = Value::from(1e300)),
            "`measured` holds 1e300",
        ),
        (
            "unplanned",
            Box::new(|e| e["index"] = Value::from(100000)),
            "not in this job's plan",
        ),
    ];
    for (what, change, expect) in cases {
        let mut bad = entry.clone();
        change(&mut bad);
        let mut text: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
        text[3] = serde_json::to_string(&bad).unwrap();
        std::fs::write(dir.path().join("journal.jsonl"), text.join("\n") + "\n").unwrap();
        let o = robcal(&[
            "run",
            default_job().to_str().unwrap(),
            "--quiet",
            "--resume",
            "--output",
            dir.path().to_str().unwrap(),
        ]);
        assert!(!o.status.success(), "{what}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("journal.jsonl:4") && err.contains(expect),
            "{what}: {err}"
        );
    }
}

fn job_variant(dir: &Path, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(default_job()).unwrap();
    assert!(
        text.contains(from),
        "the default job no longer contains {from:?}"
    );
    let path = dir.join("job.toml");
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    path
}

/// `robcal check` rejects an unreachable volume, naming it, before anything moves.
#[test]
fn unreachable_volume_is_rejected_before_any_move() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let job = job_variant(
        dir.path(),
        "center = [900.0, 600.0, 900.0]",
        "center = [2500.0, 600.0, 900.0]",
    );
    let o = robcal(&["check", job.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("external-left") && err.contains("not reachable"),
        "{err}"
    );
    let o = run_job(&job, &out);
    assert!(!o.status.success());
    assert!(
        !out.join("journal.jsonl").exists(),
        "nothing may be acquired for an unreachable plan"
    );
    // The fixed-orientation job checks out and warns about its blind spots.
    let o = robcal(&["check", fixed_job().to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("rank 17 of 25") && text.contains("8 of 25"),
        "{text}"
    );
    // The default job's orientations leave only the structural pair: base height and link
    // 1's offset lie on the same axis whatever the pose.
    let o = robcal(&["check", default_job().to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("rank 24 of 25") && text.contains("B.Tz, 1.Tz"),
        "{text}"
    );
}

fn fixed_job() -> PathBuf {
    robcal_tests::workspace_root().join("configs/jobs/irb2000-paper-fixed-orientation.toml")
}

/// The paper's fixed-orientation plan fits its own orientation but not others: held-out
/// error at random orientations is at least 3× that at the calibration orientation.
#[test]
fn fixed_orientation_plan_fails_across_orientations() {
    let dir = tempfile::tempdir().unwrap();
    let o = robcal(&[
        "run",
        fixed_job().to_str().unwrap(),
        "--quiet",
        "--output",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap())
            .unwrap();
    for r in report["regions"].as_array().unwrap() {
        let at = mean(&r["at_orientation"]["after"]);
        let across = mean(&r["across_orientations"]["after"]);
        println!("{}: at {at:.3} mm, across {across:.3} mm", r["name"]);
        assert!(at <= 0.3, "{}: at the orientation {at:.3} mm", r["name"]);
        assert!(
            across >= 3.0 * at,
            "{}: across {across:.3} mm < 3 × at {at:.3} mm",
            r["name"]
        );
    }
}

/// A typo'd key is rejected with the file, the line and the key.
#[test]
fn typo_in_a_job_names_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let job = job_variant(dir.path(), "held_out = 10", "held_uot = 10");
    let line = std::fs::read_to_string(&job)
        .unwrap()
        .lines()
        .position(|l| l.starts_with("held_uot"))
        .unwrap()
        + 1;
    let o = robcal(&["check", job.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("job.toml")
            && err.contains(&format!("line {line}"))
            && err.contains("held_uot"),
        "{err}"
    );
}

/// A solve that hits its iteration limit fails the job's calibrate stage with the reason, and
/// `[identification] accept_unconverged` lets the job finish, marked in the report.
#[test]
fn an_unconverged_fit_fails_the_job_unless_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let job = job_variant(
        dir.path(),
        "lambda = 5.0",
        "lambda = 5.0\nmax_iterations = 2",
    );
    let o = run_job(&job, &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(
        err.contains("did not converge") && err.contains("iteration-limit"),
        "{err}"
    );
    assert!(!out.join("calibrated.toml").exists());

    let text = std::fs::read_to_string(&job).unwrap();
    let accepted = dir.path().join("accepted.toml");
    std::fs::write(
        &accepted,
        text.replacen(
            "[solver]",
            "[identification]\naccept_unconverged = true\n\n[solver]",
            1,
        ),
    )
    .unwrap();
    let out2 = dir.path().join("out2");
    let o = run_job(&accepted, &out2);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out2.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["calibration"]["converged"], false);
}

/// The command and the library run a job through the same stages: `robcal run` and
/// `pipeline::run_job` in-process write the same report (date aside), table and models, byte
/// for byte.
#[test]
fn the_command_and_the_library_run_the_same_job() {
    let dir = tempfile::tempdir().unwrap();
    let command = dir.path().join("command");
    let from_command = without_date(run_default(&command));
    let library = robcal_tests::run_into_temp(&default_job());
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(library.join("report.json")).unwrap())
            .unwrap();
    assert_eq!(without_date(report), from_command);
    for file in [
        "regions.txt",
        "calibrated.toml",
        "calibrated-internal-600.toml",
        "measurements.csv",
        "held-out.csv",
    ] {
        let read = |dir: &Path| std::fs::read(dir.join(file)).unwrap();
        assert!(read(&library) == read(&command), "{file} differs");
    }
}

/// `robcal check` prints what `pipeline::check::check` finds for the same job.
#[test]
fn check_prints_the_library_s_check_report() {
    let job = robcal::job::Job::read(&default_job()).unwrap();
    let report = robcal::pipeline::check::check(&job, &robcal_tests::registry()).unwrap();
    let o = robcal(&["check", default_job().to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let id = &report.position.identifiability;
    for line in [
        format!(
            "identifiability (position only, all calibration points): rank {} of {}, condition number {:.3e}",
            id.rank, id.parameters, id.condition_number
        ),
        format!(
            "the guard lets identification fit {} of {}",
            report.position.fitted_rank, id.parameters
        ),
        report.selection.clone(),
        format!(
            "all {} points reachable within the joint limits",
            report.points
        ),
    ] {
        assert!(stdout.contains(&line), "{line}\nnot in\n{stdout}");
    }
    assert_eq!(report.volumes.len(), job.volumes.len());
    for (v, p) in report.volumes.iter().zip(&report.predicted) {
        let row = format!(
            "{:<16} {:>6.0} {:>12} {:>9} {:>11}",
            v.name, v.side_mm, v.calibration, v.held_out, v.validation
        );
        assert!(stdout.contains(&row), "{row}\nnot in\n{stdout}");
        let noise = format!(
            "{:.3} / {:.3} mm",
            p.accuracy.noise_mean_mm, p.accuracy.noise_max_mm
        );
        assert!(stdout.contains(&noise), "{noise}\nnot in\n{stdout}");
    }
}

/// A bad `[identification]` value is found when the job is resolved, before anything moves:
/// no output folder, no journal.
#[test]
fn a_bad_identification_setting_stops_the_run_before_the_first_point() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let job = job_variant(
        dir.path(),
        "[solver]",
        "[identification]\nloss = \"cauchy\"\n\n[solver]",
    );
    let o = run_job(&job, &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(
        err.contains("[identification] loss `cauchy`: expected \"huber\" or \"squared\""),
        "{err}"
    );
    assert!(!out.join("journal.jsonl").exists(), "a point was acquired");
}
