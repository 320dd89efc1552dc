//! The bad-input corpus (`tests/bad-inputs/*.toml`, one case per file) against the `robcal`
//! binary. A case names its command line, the files it writes into a fresh folder first, the
//! exit code and a fragment of the message. Every case must end within 5 s (the child is
//! killed otherwise), never panic, leave every input file as it was, and no output file may
//! hold `NaN` or `null`.
//!
//! Case format:
//! ```toml
//! args = ["predict", "--robot", "{dir}/robot.toml", "--joints", "{root}/…"]
//! exit = 1                       # expected exit code
//! message = "robot.toml:49"      # fragment of stderr (of stdout and stderr when exit = 0)
//! [files]                        # written into {dir} before the run
//! "robot.toml" = { copy = "configs/robots/irb2000.toml", replace = [["d = 750.0", "d = 1e300"]] }
//! "joints.csv" = { text = "q1,q2\n0,0\n" }
//! ```
//! with `absent = ["out.toml"]` before `[files]` for files the command must not leave behind.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde::Deserialize;

const TIME_LIMIT: Duration = Duration::from_secs(5);

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    args: Vec<String>,
    exit: i32,
    message: String,
    #[serde(default)]
    files: BTreeMap<String, FileSpec>,
    /// Files (relative to {dir}) the command must not have created.
    #[serde(default)]
    absent: Vec<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSpec {
    text: Option<String>,
    copy: Option<String>,
    #[serde(default)]
    replace: Vec<[String; 2]>,
    /// Make a folder of this name instead of a file.
    #[serde(default)]
    folder: bool,
}

fn expand(text: &str, dir: &Path) -> String {
    text.replace("{dir}", &dir.display().to_string()).replace(
        "{root}",
        &robcal_tests::workspace_root().display().to_string(),
    )
}

fn write_files(case: &Case, dir: &Path) -> Result<(), String> {
    for (name, spec) in &case.files {
        let path = dir.join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| e.to_string())?;
        }
        if spec.folder {
            std::fs::create_dir_all(&path).map_err(|e| e.to_string())?;
            continue;
        }
        let mut text = match (&spec.text, &spec.copy) {
            (Some(t), None) => expand(t, dir),
            (None, Some(from)) => {
                std::fs::read_to_string(robcal_tests::workspace_root().join(from))
                    .map_err(|e| format!("{from}: {e}"))?
            }
            _ => return Err(format!("{name}: give exactly one of `text` and `copy`")),
        };
        for [from, to] in &spec.replace {
            if !text.contains(from.as_str()) {
                return Err(format!("{name}: `{from}` not found to replace"));
            }
            text = text.replacen(from.as_str(), &expand(to, dir), 1);
        }
        std::fs::write(&path, text).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Every regular file under `dir` with its contents (the inputs before a run; after it, the
/// inputs and what the command wrote, whose numbers must all be finite).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = entry.path();
            if p.is_dir() {
                stack.push(p);
            } else if let Ok(bytes) = std::fs::read(&p) {
                out.insert(p, bytes);
            }
        }
    }
    out
}

fn run_case(file: &Path) -> Result<(), String> {
    let case: Case = toml::from_str(&std::fs::read_to_string(file).map_err(|e| e.to_string())?)
        .map_err(|e| format!("not a case: {e}"))?;
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    write_files(&case, dir.path())?;
    let before = snapshot(dir.path());
    let args: Vec<String> = case.args.iter().map(|a| expand(a, dir.path())).collect();
    let mut child = Command::new(robcal_tests::robcal_bin())
        .args(&args)
        .current_dir(dir.path())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| e.to_string())?;
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().map_err(|e| e.to_string())? {
            break status;
        }
        if start.elapsed() > TIME_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("still running after {TIME_LIMIT:?}: killed"));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let output = child.wait_with_output().map_err(|e| e.to_string())?;
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    let shown = format!("stdout:\n{stdout}\nstderr:\n{stderr}");
    if stderr.contains("panicked") {
        return Err(format!("panicked\n{shown}"));
    }
    if status.code() != Some(case.exit) {
        return Err(format!(
            "exit {:?}, expected {}\n{shown}",
            status.code(),
            case.exit
        ));
    }
    let message = expand(&case.message, dir.path());
    let said = if case.exit == 0 {
        format!("{stdout}{stderr}")
    } else {
        stderr.to_string()
    };
    if !said.contains(&message) {
        return Err(format!("message lacks `{message}`\n{shown}"));
    }
    if case.exit != 0 && !stderr.starts_with("error: ") {
        return Err(format!("no `error: ` message\n{shown}"));
    }
    for name in &case.absent {
        if dir.path().join(name).exists() {
            return Err(format!("{name} was written by a failed command"));
        }
    }
    let after = snapshot(dir.path());
    for (path, bytes) in &before {
        if after.get(path) != Some(bytes) {
            return Err(format!("{} was changed or removed", path.display()));
        }
    }
    for (path, bytes) in after.iter().filter(|(p, _)| !before.contains_key(*p)) {
        let text = String::from_utf8_lossy(bytes);
        if text.contains("NaN") || text.contains("null") || text.to_lowercase().contains("inf,") {
            return Err(format!("{} holds NaN, inf or null", path.display()));
        }
    }
    if stdout.contains("NaN") {
        return Err(format!("NaN on standard output\n{shown}"));
    }
    Ok(())
}

#[test]
fn every_bad_input_is_refused_cleanly() {
    let corpus = robcal_tests::workspace_root().join("tests/bad-inputs");
    let mut cases: Vec<PathBuf> = std::fs::read_dir(&corpus)
        .expect("tests/bad-inputs exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    cases.sort();
    assert!(cases.len() >= 30, "only {} cases", cases.len());
    let failures: Vec<String> = cases
        .iter()
        .filter_map(|c| {
            run_case(c)
                .err()
                .map(|e| format!("{}: {e}", c.file_name().unwrap().to_string_lossy()))
        })
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n\n")
    );
}
