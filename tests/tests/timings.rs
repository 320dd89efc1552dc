//! `robcal run --timings`: the run's own wall time per stage, on standard error.

use robcal_tests::{assert_success, robcal};

#[test]
fn timings_name_every_stage_of_the_default_job_in_order_and_add_up() {
    let dir = tempfile::tempdir().unwrap();
    let job = robcal_tests::workspace_root().join("configs/jobs/irb2000-virtual.toml");
    let out = robcal(&[
        "run",
        job.to_str().unwrap(),
        "--quiet",
        "--timings",
        "--output",
        dir.path().to_str().unwrap(),
    ]);
    assert_success(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    let rows: Vec<(&str, f64)> = err
        .lines()
        .skip_while(|l| !l.starts_with("stage"))
        .skip(1)
        .map(|l| {
            let (name, ms) = l.trim_end().rsplit_once(' ').expect("`name  ms`");
            (name.trim(), ms.trim().parse().expect("a number of ms"))
        })
        .collect();
    let names: Vec<&str> = rows.iter().map(|(n, _)| *n).collect();
    assert_eq!(
        names,
        [
            "job file, plugin search",
            "resolving",
            "acquiring",
            "calibrating",
            "validating",
            "ISO 9283",
            "writing",
            "total"
        ],
        "{err}"
    );
    let (parts, total) = rows.split_at(rows.len() - 1);
    let sum: f64 = parts.iter().map(|(_, ms)| ms).sum();
    // The stages run one after another inside the command, so they cannot take longer than it;
    // what is left is the printing of the tables.
    assert!(parts.iter().all(|(_, ms)| *ms > 0.0), "{err}");
    assert!(sum <= total[0].1, "{err}");
    // The tables still go to standard output, not mixed with the timings.
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("internal-200") && !stdout.contains("wall (ms)"));
}
