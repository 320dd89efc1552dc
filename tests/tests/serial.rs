//! End to end over serial links: the real `robcal` binary runs `irb2000-arap` and `romer`
//! against the ARAP and ROMER simulators of the virtual cell on pseudo-terminals
//! (configs/jobs/irb2000-virtual-serial.toml), clean, with line faults, killed and resumed,
//! and with a silent device.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use robcal_tests::{assert_success, robcal_bin, set, workspace_root};

fn read_job(name: &str) -> toml::Table {
    let path = workspace_root().join("configs/jobs").join(name);
    let text = std::fs::read_to_string(&path).unwrap();
    toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Writes `job` into `dir` and returns its path.
fn write_job(dir: &Path, job: &toml::Table) -> PathBuf {
    let path = dir.join("job.toml");
    std::fs::write(&path, toml::to_string(job).unwrap()).unwrap();
    path
}

fn run(job: &Path, output: &Path, extra: &[&str]) -> Output {
    Command::new(robcal_bin())
        .arg("run")
        .arg(job)
        .arg("--output")
        .arg(output)
        .arg("--quiet")
        .args(extra)
        .output()
        .unwrap()
}

/// The serial job cut down for the fault tests: two volumes, three held-out points each, no
/// validation step, short link timeouts so a lost frame costs little.
fn small_serial_job() -> toml::Table {
    let mut job = read_job("irb2000-virtual-serial.toml");
    let volumes = job["volume"].as_array().unwrap().clone();
    let keep: Vec<toml::Value> = volumes
        .into_iter()
        .filter(|v| ["external-left", "internal-200"].contains(&v["name"].as_str().unwrap()))
        .collect();
    job.insert("volume".into(), toml::Value::Array(keep));
    job.remove("validation");
    set(&mut job, &["plan"], "held_out", 3);
    for side in [
        &["simulator", "arap", "server", "link"][..],
        &["controller", "settings", "link"][..],
    ] {
        set(&mut job, side, "ack_timeout_ms", 300);
        set(&mut job, side, "char_timeout_ms", 50);
    }
    set(
        &mut job,
        &["controller", "settings"],
        "reply_timeout_ms",
        400,
    );
    set(&mut job, &["controller", "settings"], "request_retries", 4);
    set(&mut job, &["device", "settings"], "reply_timeout_ms", 300);
    set(&mut job, &["device", "settings"], "retries", 4);
    job
}

/// Points of the small job: Σ (pattern points + held-out) over its volumes.
fn planned_points(job: &toml::Table) -> usize {
    let held_out = job["plan"]["held_out"].as_integer().unwrap() as usize;
    job["volume"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["points"].as_integer().unwrap() as usize + held_out)
        .sum()
}

/// The journal's complete lines: the header, then one JSON object per point.
fn journal_lines(output: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(output.join("journal.jsonl")).unwrap();
    text.split_inclusive('\n')
        .filter(|l| l.ends_with('\n'))
        .map(str::to_owned)
        .collect()
}

/// Checks every line parses and no point appears twice; returns the (role, index) keys.
fn journal_points(output: &Path) -> Vec<(String, u64)> {
    let text = std::fs::read_to_string(output.join("journal.jsonl")).unwrap();
    assert!(text.ends_with('\n'), "the journal ends in a partial line");
    let mut lines = text.lines();
    let header: serde_json::Value = serde_json::from_str(lines.next().unwrap()).unwrap();
    assert_eq!(header["robcal_journal"], 1);
    let mut seen = HashSet::new();
    let mut keys = Vec::new();
    for line in lines {
        let e: serde_json::Value = serde_json::from_str(line)
            .unwrap_or_else(|err| panic!("bad journal line {line}: {err}"));
        let key = (
            e["role"].as_str().unwrap().to_owned(),
            e["index"].as_u64().unwrap(),
        );
        assert!(seen.insert(key.clone()), "point {key:?} journaled twice");
        keys.push(key);
    }
    keys
}

fn report(output: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(output.join("report.json")).unwrap()).unwrap()
}

/// Same seed, same simulated robot and noise: the serial job's per-region numbers equal the
/// in-process job's to within what the encodings round away. Commands travel as 0.001 deg
/// steps (the ARAP joint scale), so the robot reaches targets rounded by up to 0.0005 deg
/// (≈ 0.02 mm at the TCP); ROMER positions carry 0.0001 mm. Measured: mean and σ differ by at
/// most ~0.004 mm; the test allows 0.01 mm.
#[test]
fn serial_job_matches_the_in_process_job() {
    let dir = tempfile::tempdir().unwrap();
    let jobs = workspace_root().join("configs/jobs");
    let serial_out = dir.path().join("serial");
    let trace = dir.path().join("session.trace");
    let out = run(
        &jobs.join("irb2000-virtual-serial.toml"),
        &serial_out,
        &["--trace-serial", trace.to_str().unwrap()],
    );
    assert_success(&out);
    // The in-process job with the serial job's plan (the serial job keeps the paper's fixed
    // orientation, which its other tests count points by).
    let serial_job: toml::Table =
        toml::from_str(&std::fs::read_to_string(jobs.join("irb2000-virtual-serial.toml")).unwrap())
            .unwrap();
    let mut local_job: toml::Table =
        toml::from_str(&std::fs::read_to_string(jobs.join("irb2000-virtual.toml")).unwrap())
            .unwrap();
    local_job.insert("plan".to_string(), serial_job["plan"].clone());
    let local_file = dir.path().join("in-process.toml");
    std::fs::write(&local_file, toml::to_string(&local_job).unwrap()).unwrap();
    let local_out = dir.path().join("in-process");
    assert_success(&run(&local_file, &local_out, &[]));

    let (a, b) = (report(&serial_out), report(&local_out));
    let (ra, rb) = (
        a["regions"].as_array().unwrap(),
        b["regions"].as_array().unwrap(),
    );
    assert_eq!(ra.len(), 5);
    assert_eq!(ra.len(), rb.len());
    for (x, y) in ra.iter().zip(rb) {
        assert_eq!(x["name"], y["name"]);
        assert_eq!(x["calibration_points"], y["calibration_points"]);
        assert_eq!(x["evaluation_points"], y["evaluation_points"]);
        assert_eq!(x["rank"], y["rank"], "{}", x["name"]);
        for stage in ["before", "after"] {
            for stat in ["mean", "std_dev"] {
                let (u, v) = (
                    x[stage][stat].as_f64().unwrap(),
                    y[stage][stat].as_f64().unwrap(),
                );
                assert!(
                    (u - v).abs() < 0.01,
                    "region {} {stage} {stat}: serial {u} mm, in-process {v} mm",
                    x["name"]
                );
            }
        }
        // Calibration did something: a real cross-check, not two empty reports.
        assert!(x["after"]["mean"].as_f64().unwrap() < 0.3 * x["before"]["mean"].as_f64().unwrap());
    }
    for (x, y) in a["validation"]
        .as_array()
        .unwrap()
        .iter()
        .zip(b["validation"].as_array().unwrap())
    {
        for stage in ["uncompensated", "compensated"] {
            let (u, v) = (
                x[stage]["mean"].as_f64().unwrap(),
                y[stage]["mean"].as_f64().unwrap(),
            );
            assert!(
                (u - v).abs() < 0.01,
                "validation {} {stage}: {u} vs {v}",
                x["region"]
            );
        }
    }

    // --trace-serial: both sessions recorded, as hex lines in both directions.
    for file in [trace.clone(), dir.path().join("session.device.trace")] {
        let text =
            std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let mut lines = text.lines();
        assert!(
            lines
                .next()
                .unwrap()
                .starts_with("# robcal serial trace of /dev/"),
            "{text:.200}"
        );
        let (mut sent, mut received) = (0, 0);
        for l in lines {
            match l.split(' ').nth(1) {
                Some(">") => sent += 1,
                Some("<") => received += 1,
                _ => panic!("{}: bad trace line {l}", file.display()),
            }
        }
        assert!(
            sent >= 155 && received >= 155,
            "{}: {sent} sent, {received} received lines",
            file.display()
        );
    }
}

/// 1 % of bytes corrupted and 1 % of frames dropped in both directions on both links. The
/// ADLP10 XOR block check and an unchecked ROMER record would let some corrupted values
/// through (two flipped bits cancel in an XOR; a flipped digit is still a number), so this
/// job uses CRC-16 on both: then the job completes and every point is journaled exactly once.
/// (Measured with XOR and no record check on the full serial job at these rates: one of 115
/// calibration points was journaled with a ROMER x coordinate 0.93 mm off, a flipped digit.)
#[test]
fn noisy_lines_lose_no_point_and_repeat_none() {
    let mut job = small_serial_job();
    for sim in ["arap", "romer"] {
        for (path, seed) in [
            (vec!["simulator", sim, "server", "faults"], 11),
            (vec!["simulator", sim, "receive_faults"], 12),
        ] {
            set(&mut job, &path, "seed", seed);
            set(&mut job, &path, "corrupt_probability", 0.01);
            set(&mut job, &path, "drop_probability", 0.01);
        }
    }
    set(
        &mut job,
        &["simulator", "arap", "server", "link"],
        "block_check",
        "crc16",
    );
    set(
        &mut job,
        &["controller", "settings", "link"],
        "block_check",
        "crc16",
    );
    set(
        &mut job,
        &["simulator", "romer", "server", "format"],
        "checksum",
        "crc16",
    );
    set(
        &mut job,
        &["device", "settings", "format"],
        "checksum",
        "crc16",
    );
    let dir = tempfile::tempdir().unwrap();
    let job_path = write_job(dir.path(), &job);
    let output = dir.path().join("out");
    let trace = dir.path().join("noisy.trace");
    let started = Instant::now();
    assert_success(&run(
        &job_path,
        &output,
        &["--trace-serial", trace.to_str().unwrap()],
    ));
    let points = journal_points(&output);
    assert_eq!(points.len(), planned_points(&job), "{points:?}");

    // The faults did happen: the controller saw NAKs (0x15) for spoiled blocks, and the arm
    // was asked for more records than there are points.
    let controller = std::fs::read_to_string(&trace).unwrap();
    let naks = controller.lines().filter(|l| l.ends_with(" < 15")).count();
    let device = std::fs::read_to_string(dir.path().join("noisy.device.trace")).unwrap();
    let requests = device.lines().filter(|l| l.contains(" > ")).count();
    assert!(naks > 0, "no NAK in the controller session");
    assert!(
        requests > points.len(),
        "{requests} record requests for {} points",
        points.len()
    );
    eprintln!(
        "noisy job: {} points in {:?}, {naks} NAKs received, {requests} record requests",
        points.len(),
        started.elapsed()
    );
}

/// SIGKILL mid-acquisition, then `--resume` with the same output: no point lost or repeated,
/// and the lines written before the kill are kept byte for byte.
#[test]
fn killed_run_resumes_without_repeating_a_point() {
    let mut job = small_serial_job();
    // Late answers (5 ms per frame) stretch acquisition so the kill lands in the middle.
    set(
        &mut job,
        &["simulator", "arap", "server", "faults"],
        "delay_ms",
        5,
    );
    let dir = tempfile::tempdir().unwrap();
    let job_path = write_job(dir.path(), &job);
    let output = dir.path().join("out");
    let planned = planned_points(&job);

    let mut child = Command::new(robcal_bin())
        .arg("run")
        .arg(&job_path)
        .arg("--output")
        .arg(&output)
        .arg("--quiet")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let n = std::fs::read_to_string(output.join("journal.jsonl"))
            .map(|t| t.lines().count())
            .unwrap_or(0);
        if n > 10 {
            break;
        }
        assert!(Instant::now() < deadline, "no journal progress");
        assert!(
            child.try_wait().unwrap().is_none(),
            "robcal ended before the kill"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    let before = journal_lines(&output);
    assert!(
        before.len() - 1 < planned,
        "the kill came after acquisition ({} of {planned} points)",
        before.len() - 1
    );

    assert_success(&run(&job_path, &output, &["--resume"]));
    let after = journal_lines(&output);
    assert_eq!(
        &after[..before.len()],
        &before[..],
        "lines recorded before the kill changed"
    );
    let points = journal_points(&output);
    assert_eq!(points.len(), planned);
    assert!(output.join("report.json").exists());
}

/// A device that stops answering is reported after its retries, naming the port; the run
/// fails and the journal holds exactly the points measured before, all complete.
#[test]
fn silent_device_fails_the_run_naming_the_port() {
    let mut job = small_serial_job();
    let faults = ["simulator", "romer", "server", "faults"];
    set(&mut job, &faults, "silent_after", 5);
    set(&mut job, &faults, "silent_requests", 1000);
    set(&mut job, &["device", "settings"], "retries", 2);
    let dir = tempfile::tempdir().unwrap();
    let job_path = write_job(dir.path(), &job);
    let output = dir.path().join("out");
    let out = run(&job_path, &output, &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "a silent device must fail the run: {stderr}"
    );
    assert!(
        stderr.contains("ROMER arm on /dev/") && stderr.contains("after 3 requests"),
        "{stderr}"
    );
    assert!(
        stderr.contains("point 5"),
        "the failing point is named: {stderr}"
    );
    assert_eq!(journal_points(&output).len(), 5);
}

/// A port that cannot be opened is reported once, with the job file, the component and the
/// plugin's reason (the plugin's error is the source of the host's, not repeated in it).
#[test]
fn a_device_port_that_cannot_be_opened_is_reported_once() {
    let dir = tempfile::tempdir().unwrap();
    let mut job = small_serial_job();
    set(
        &mut job,
        &["device", "settings", "port"],
        "path",
        "/dev/robcal-no-such-port",
    );
    let path = write_job(dir.path(), &job);
    let out = run(&path, &dir.path().join("out"), &[]);
    assert!(!out.status.success(), "a missing port must fail the run");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        stderr
            .matches("cannot open serial port /dev/robcal-no-such-port")
            .count(),
        1,
        "{stderr}"
    );
    assert!(
        stderr.contains("device `romer` (plugin ") && stderr.contains("job.toml"),
        "{stderr}"
    );
}
