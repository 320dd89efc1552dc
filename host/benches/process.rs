//! Whole-process times of the release `robcal`, as a user sees them: each command run as a
//! child process, its wall time, user + system time and peak resident memory from `wait4`.
//!
//! - `robcal --version` (the floor: starting the process) and `robcal plugins` (every plugin
//!   library loaded and checked);
//! - `robcal identify` on 27 poses with the plugin index, and with no index (every library
//!   loaded, as `robcal plugins` does): the baseline in the same run;
//! - `robcal identify` on synthetic IRB2000 data of 27, 1 000, 10 000 and 100 000 poses, and the
//!   least-squares fit of wall time against poses;
//! - the default job (`robcal run configs/jobs/irb2000-virtual.toml`) and its stages, as the
//!   run itself times them (`--timings`).
//!
//! Runs are interleaved (one of each measurement per round) so that a change in the machine's
//! load reaches every figure alike; figures are medians over the rounds. Each command is
//! started from a small launcher process (this benchmark run with `--launch`), so its peak
//! memory is its own and not the benchmark's.
//!
//! `cargo bench -p robcal --bench process [-- --runs N] [--sizes 27,1000,...] [--no-job] [--keep DIR]`

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use robcal_virtual_cell::synthetic::write_csv;

const ROBCAL: &str = env!("CARGO_BIN_EXE_robcal");

/// One finished child process.
#[derive(Debug, Clone, Copy)]
struct Usage {
    wall: Duration,
    cpu: Duration,
    peak_kib: i64,
}

/// Runs `command` to its end with stdout and stderr to files: its usage from `wait4`, and
/// whether it exited with status 0.
#[allow(clippy::zombie_processes)] // reaped by wait4, which std's `Child` does not know of
fn run(command: &mut Command, stdout: &Path, stderr: &Path) -> (Usage, bool) {
    command
        .stdin(Stdio::null())
        .stdout(File::create(stdout).expect("stdout file"))
        .stderr(File::create(stderr).expect("stderr file"));
    let started = Instant::now();
    let child = command.spawn().expect("robcal starts");
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value for wait4 to overwrite.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: `child` is our own child, not yet waited for; std's `Child` does not wait on drop.
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    let wall = started.elapsed();
    assert_eq!(pid, child.id() as libc::pid_t, "wait4 failed");
    let time = |t: libc::timeval| {
        Duration::from_secs(t.tv_sec as u64) + Duration::from_micros(t.tv_usec as u64)
    };
    let usage = Usage {
        wall,
        cpu: time(usage.ru_utime) + time(usage.ru_stime),
        peak_kib: usage.ru_maxrss,
    };
    (
        usage,
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
    )
}

/// The launcher: `--launch STDOUT STDERR PROGRAM ARGS…` runs the program and prints its
/// usage as `wall_ns cpu_ns peak_kib ok`. A child's peak resident memory counts the memory of
/// the process it was started from (Linux keeps the high-water mark across exec), so the
/// commands are started from this small process, not from the benchmark holding the data.
fn launch(args: &[String]) {
    let [stdout, stderr, program, rest @ ..] = args else {
        panic!("--launch STDOUT STDERR PROGRAM ARGS…")
    };
    let mut command = Command::new(program);
    command.args(rest);
    let (usage, ok) = run(&mut command, Path::new(stdout), Path::new(stderr));
    println!(
        "{} {} {} {ok}",
        usage.wall.as_nanos(),
        usage.cpu.as_nanos(),
        usage.peak_kib
    );
}

/// Runs `command` through the launcher; its usage. Panics with its standard error if it fails.
fn measure(command: &Command, stdout: &Path, stderr: &Path) -> Usage {
    let mut launcher = Command::new(std::env::current_exe().expect("the benchmark's path"));
    launcher
        .arg("--launch")
        .arg(stdout)
        .arg(stderr)
        .arg(command.get_program())
        .args(command.get_args());
    if let Some(dir) = command.get_current_dir() {
        launcher.current_dir(dir);
    }
    for (key, value) in command.get_envs() {
        match value {
            Some(value) => launcher.env(key, value),
            None => launcher.env_remove(key),
        };
    }
    let out = launcher.output().expect("the launcher runs");
    let line = String::from_utf8_lossy(&out.stdout);
    let fields: Vec<&str> = line.split_whitespace().collect();
    let [wall, cpu, peak, ok] = fields[..] else {
        panic!("launcher: {line}{}", String::from_utf8_lossy(&out.stderr))
    };
    assert!(
        ok == "true",
        "{command:?} failed:\n{}",
        std::fs::read_to_string(stderr).unwrap_or_default()
    );
    let nanos = |v: &str| Duration::from_nanos(v.parse().expect("nanoseconds"));
    Usage {
        wall: nanos(wall),
        cpu: nanos(cpu),
        peak_kib: peak.parse().expect("KiB"),
    }
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

mod synthetic;

/// [`synthetic::rows`] of `n` poses written as the measurement CSV.
fn write_poses(model: &robcal_sdk::model::RobotModelFile, n: usize, path: &Path) {
    let out = BufWriter::new(File::create(path).expect("CSV file"));
    write_csv(
        &synthetic::rows(model, n),
        &model.chain().joint_kinds(),
        out,
    )
    .expect("CSV written");
}

/// What one round measures: a name, and the command.
struct Case {
    name: String,
    poses: Option<usize>,
    command: Command,
}

/// Least-squares line y = a + b·x and its R².
fn fit(points: &[(f64, f64)]) -> (f64, f64, f64) {
    let n = points.len() as f64;
    let (mx, my) = (
        points.iter().map(|p| p.0).sum::<f64>() / n,
        points.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = points.iter().map(|p| (p.1 - my).powi(2)).sum();
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let r2 = if syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        1.0
    };
    (intercept, slope, r2)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).is_some_and(|a| a == "--launch") {
        return launch(&args[2..]);
    }
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let runs: usize = value("--runs").map_or(5, |v| v.parse().expect("--runs N"));
    let sizes: Vec<usize> = value("--sizes").map_or(vec![27, 1_000, 10_000, 100_000], |v| {
        v.split(',')
            .map(|s| s.parse().expect("--sizes N,N"))
            .collect()
    });
    let with_job = !args.iter().any(|a| a == "--no-job");

    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let robot = root.join("configs/robots/irb2000.toml");
    let model = synthetic::irb2000();
    let temporary = tempfile::tempdir().expect("temporary folder");
    // `--keep DIR`: the data, outputs and index go there and stay, to look at or rerun.
    let dir = value("--keep").map_or_else(|| temporary.path().to_path_buf(), PathBuf::from);
    std::fs::create_dir_all(&dir).expect("the --keep folder");
    let index = dir.join("plugin-index.json");
    let data: BTreeMap<usize, PathBuf> = sizes
        .iter()
        .map(|&n| {
            let path = dir.join(format!("poses-{n}.csv"));
            write_poses(&model, n, &path);
            (n, path)
        })
        .collect();
    drop(model);

    let robcal = |index: &Path| {
        let mut c = Command::new(ROBCAL);
        c.current_dir(&root).env("ROBCAL_PLUGIN_INDEX", index);
        c
    };
    let identify = |index: &Path, n: usize| {
        let mut c = robcal(index);
        c.arg("identify")
            .arg("--robot")
            .arg(&robot)
            .arg("--data")
            .arg(&data[&n])
            .arg("--output")
            .arg(dir.join(format!("calibrated-{n}.toml")));
        c
    };
    let mut cases = vec![
        Case {
            name: "robcal --version".into(),
            poses: None,
            command: {
                let mut c = robcal(&index);
                c.arg("--version");
                c
            },
        },
        Case {
            name: "robcal plugins (every library)".into(),
            poses: None,
            command: {
                let mut c = robcal(&index);
                c.arg("plugins");
                c
            },
        },
    ];
    if let Some(&n) = sizes.first() {
        cases.push(Case {
            name: format!("identify {n}, no index"),
            poses: None,
            command: identify(Path::new(""), n),
        });
    }
    for &n in &sizes {
        cases.push(Case {
            name: format!("identify {n}"),
            poses: Some(n),
            command: identify(&index, n),
        });
    }
    let job_case = cases.len();
    if with_job {
        let mut c = robcal(&index);
        c.args([
            "run",
            "configs/jobs/irb2000-virtual.toml",
            "--force",
            "--quiet",
        ])
        .arg("--timings")
        .arg("--output")
        .arg(dir.join("job"));
        cases.push(Case {
            name: "run irb2000-virtual.toml".into(),
            poses: None,
            command: c,
        });
    }

    println!(
        "robcal {ROBCAL}\n{runs} runs of each, interleaved; load average at start {}",
        load_average()
    );
    // Writes the index the other cases use.
    let (out, err) = (dir.join("stdout"), dir.join("stderr"));
    measure(robcal(&index).arg("plugins"), &out, &err);
    let mut usages: Vec<Vec<Usage>> = vec![Vec::new(); cases.len()];
    let mut stages: BTreeMap<String, (usize, Vec<f64>)> = BTreeMap::new();
    for _ in 0..runs {
        for (i, case) in cases.iter().enumerate() {
            usages[i].push(measure(&case.command, &out, &err));
            if i == job_case {
                let text = std::fs::read_to_string(&err).unwrap_or_default();
                // `--timings` table: a header line, then `<stage>  <ms>`.
                for (order, line) in text.lines().skip(1).enumerate() {
                    if let Some((name, ms)) = line.trim_end().rsplit_once(' ')
                        && let Ok(ms) = ms.trim().parse::<f64>()
                    {
                        let entry = stages
                            .entry(name.trim().to_owned())
                            .or_insert((order, Vec::new()));
                        entry.1.push(ms);
                    }
                }
            }
        }
    }

    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    println!(
        "\n{:<34}{:>8}{:>12}{:>14}{:>14}{:>12}",
        "command", "poses", "wall (ms)", "min wall (ms)", "user+sys (ms)", "peak (MiB)"
    );
    let mut medians = Vec::new();
    let mut cpu_medians = Vec::new();
    for (case, usage) in cases.iter().zip(&usages) {
        let wall = median(usage.iter().map(|u| ms(u.wall)).collect());
        let min = usage
            .iter()
            .map(|u| ms(u.wall))
            .fold(f64::INFINITY, f64::min);
        let cpu = median(usage.iter().map(|u| ms(u.cpu)).collect());
        let peak = usage.iter().map(|u| u.peak_kib).max().unwrap_or(0) as f64 / 1024.0;
        println!(
            "{:<34}{:>8}{:>12.2}{:>14.2}{:>14.2}{:>12.1}",
            case.name,
            case.poses.map_or("".into(), |n| n.to_string()),
            wall,
            min,
            cpu,
            peak
        );
        medians.push(wall);
        cpu_medians.push(cpu);
    }
    if let Some(&n) = sizes.first() {
        let (no_index, indexed) = (medians[2], medians[3]);
        println!(
            "\nidentify {n}: wall {indexed:.2} ms with the index, {no_index:.2} ms with none \
             (every library loaded): {:.2}× faster; user+sys {:.2} vs {:.2} ms",
            no_index / indexed,
            cpu_medians[3],
            cpu_medians[2]
        );
    }
    for (what, values) in [("wall", &medians), ("user+sys", &cpu_medians)] {
        let points: Vec<(f64, f64)> = cases
            .iter()
            .zip(values.iter())
            .filter_map(|(c, &t)| c.poses.map(|n| (n as f64, t)))
            .collect();
        if points.len() < 2 {
            continue;
        }
        let (intercept, slope, r2) = fit(&points);
        println!(
            "identify {what} ≈ {intercept:.2} ms + {:.3} ms per 1 000 poses (least squares over \
             {} sizes, R² = {r2:.5})",
            slope * 1000.0,
            points.len()
        );
        for pair in points.windows(2) {
            let ((n0, t0), (n1, t1)) = (pair[0], pair[1]);
            println!(
                "  {n0:>7} → {n1:<7} poses: ×{:.2} for ×{:.0} the poses (exponent {:.2}; 1 is linear)",
                t1 / t0,
                n1 / n0,
                (t1 / t0).ln() / (n1 / n0).ln()
            );
        }
    }
    if with_job {
        println!(
            "\ndefault job, stages as `robcal run --timings` reports them (median of {runs} runs):"
        );
        let mut rows: Vec<(&String, &(usize, Vec<f64>))> = stages.iter().collect();
        rows.sort_by_key(|(_, (order, _))| *order);
        for (name, (_, values)) in rows {
            println!("  {name:<26}{:>10.2} ms", median(values.clone()));
        }
        println!(
            "  {:<26}{:>10.2} ms (whole process, as measured from outside)",
            "wall", medians[job_case]
        );
    }
    println!("\nload average at end {}", load_average());
}
