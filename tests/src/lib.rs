//! Support for the end-to-end tests: where the built binary and plugins are, and the test
//! fixture plugins (each its own crate, built on demand into `target/fixtures`).

pub mod poses;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The repository root (the workspace's directory).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent directory")
        .to_path_buf()
}

/// `target/<profile>` of the build running these tests (the test executable lives in its
/// `deps/`), so a custom `CARGO_TARGET_DIR` or `--release` is followed.
pub fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test executable has a path");
    exe.parent()
        .and_then(Path::parent)
        .expect("the test executable lives in target/<profile>/deps")
        .to_path_buf()
}

/// The `robcal` binary of this build (`target/<profile>/robcal`).
///
/// # Panics
/// If it has not been built, with what to run.
pub fn robcal_bin() -> PathBuf {
    let bin = profile_dir().join(format!("robcal{}", std::env::consts::EXE_SUFFIX));
    assert!(
        bin.is_file(),
        "{} is missing: run the tests with `cargo test --workspace` (which builds it), or run \
         `cargo build -p robcal` first",
        bin.display()
    );
    bin
}

/// Where `cargo test --workspace` leaves the first-party plugin cdylibs (`target/<profile>/deps`).
pub fn plugin_dir() -> PathBuf {
    profile_dir().join("deps")
}

/// The one target directory shared by all fixture builds (abi_stable etc. compile once). It is
/// not the outer cargo's target directory, whose lock is held while tests run.
pub fn fixtures_target_dir() -> PathBuf {
    workspace_root().join("target").join("fixtures")
}

/// The fixture and example plugin crates, by directory relative to the workspace root.
pub const FIXTURE_CRATES: [&str; 6] = [
    "examples/vendor-device",
    "examples/vendor-format",
    "tests/fixtures/second-device",
    "tests/fixtures/panicking-plugin",
    "tests/fixtures/sdk-skew-layout",
    "tests/fixtures/sdk-skew-version",
];

/// Builds every crate of [`FIXTURE_CRATES`] once per test process (debug profile) and returns
/// the directory holding their libraries (`target/fixtures/debug`).
///
/// # Panics
/// If a build fails, with cargo's output.
pub fn fixture_plugin_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let target_dir = fixtures_target_dir();
        for krate in FIXTURE_CRATES {
            let manifest = workspace_root().join(krate).join("Cargo.toml");
            let output = Command::new(&cargo)
                .arg("build")
                .arg("--manifest-path")
                .arg(&manifest)
                .arg("--target-dir")
                .arg(&target_dir)
                .env_remove("CARGO_TARGET_DIR")
                .output()
                .unwrap_or_else(|e| panic!("could not run cargo to build {krate}: {e}"));
            assert!(
                output.status.success(),
                "building the fixture {krate} failed:\n{}",
                String::from_utf8_lossy(&output.stderr)
            );
        }
        target_dir.join("debug")
    })
}

/// The path of a fixture library by its crate's library name (e.g. `robcal_fixture_second`).
pub fn fixture_library(lib_name: &str) -> PathBuf {
    let file = format!(
        "{}{lib_name}{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    fixture_plugin_dir().join(file)
}

/// The plugin registry over the first-party plugins built with the workspace.
pub fn registry() -> robcal::plugins::PluginRegistry {
    robcal::plugins::PluginRegistry::discover(&[plugin_dir()])
        .expect("the workspace's plugin folder exists")
}

/// Runs `job_file` in-process through the plugin registry into a fresh temporary folder,
/// kept after the test; returns the folder.
pub fn run_into_temp(job_file: &Path) -> PathBuf {
    let job = robcal::job::Job::read(job_file).expect("job file reads");
    let out = tempfile::tempdir().expect("temp dir").keep();
    let options = robcal::pipeline::RunOptions {
        output: Some(out.clone()),
        ..Default::default()
    };
    robcal::pipeline::run_job(&job, &registry(), &options).expect("the job runs");
    out
}

/// `robcal run JOB --quiet --output OUT` with the built binary.
pub fn run_job(job: &Path, out: &Path) -> std::process::Output {
    robcal(&[
        "run",
        job.to_str().unwrap(),
        "--quiet",
        "--output",
        out.to_str().unwrap(),
    ])
}

/// Position-only observations of `scenario`'s synthetic measurements at joints `q`.
pub fn observations(
    scenario: &robcal_virtual_cell::synthetic::Scenario,
    q: &[Vec<f64>],
) -> Vec<robcal::identification::Observation> {
    scenario
        .generate(q)
        .expect("synthetic rows for valid joints")
        .into_iter()
        .map(|r| robcal::identification::Observation {
            joints: r.q,
            position: r.measured,
            orientation: None,
            sigma: None,
            rotation_sigma: None,
            line: 0,
        })
        .collect()
}

/// Fails the test with the command's exit status, standard output and error unless it
/// succeeded.
pub fn assert_success(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "robcal failed ({}):\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A mutable sub-table of a job, created if missing (`path` like `["simulator", "arap"]`).
pub fn table<'a>(job: &'a mut toml::Table, path: &[&str]) -> &'a mut toml::Table {
    let mut t = job;
    for key in path {
        t = t
            .entry(key.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .expect("a table on the path");
    }
    t
}

/// Sets `key` in the sub-table at `path` of a job.
pub fn set(job: &mut toml::Table, path: &[&str], key: &str, value: impl Into<toml::Value>) {
    table(job, path).insert(key.to_string(), value.into());
}

/// Runs the `robcal` binary with `args` in the workspace root.
pub fn robcal(args: &[&str]) -> std::process::Output {
    std::process::Command::new(robcal_bin())
        .args(args)
        .current_dir(workspace_root())
        .output()
        .expect("robcal runs")
}

/// The shipped IRB2000 model (Table 1), as a path string.
pub fn nominal_path() -> String {
    workspace_root()
        .join("configs/robots/irb2000.toml")
        .display()
        .to_string()
}

/// Writes `rows` as `dir/measurements.csv` and calibrates the shipped IRB2000 on them with
/// `robcal identify`; returns the calibrated model's path (`dir/cal.toml`).
pub fn identify_rows(
    dir: &std::path::Path,
    rows: &[robcal_virtual_cell::synthetic::SyntheticRow],
    kinds: &[robcal_sdk::kinematics::JointKind],
) -> PathBuf {
    let data = dir.join("measurements.csv");
    let csv = robcal_virtual_cell::synthetic::to_csv(rows, kinds).expect("rows as CSV");
    std::fs::write(&data, csv).expect("measurements written");
    let cal = dir.join("cal.toml");
    let o = robcal(&[
        "identify",
        "--robot",
        &nominal_path(),
        "--data",
        data.to_str().unwrap(),
        "--output",
        cal.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    cal
}

/// RAPID configuration data `[cf1,cf4,cf6,cfx]` of IRB2000 model joints (rad) in front of axis
/// 1 and with the elbow as at the zero joints: the quadrants of axes 1, 4 and 6, and `cfx` the
/// sign bit of axis 5 plus `cfx_extra`.
pub fn rapid_configuration(q: &[f64], cfx_extra: i64) -> String {
    let quadrant = |v: f64| (v / std::f64::consts::FRAC_PI_2).floor() as i64;
    format!(
        "[{},{},{},{}]",
        quadrant(q[0]),
        quadrant(q[3]),
        quadrant(q[5]),
        i64::from(q[4] < 0.0) + cfx_extra
    )
}

/// The robot stands 2 m from the measuring device, turned 45° and slightly tilted.
pub fn far_base() -> nalgebra::Isometry3<f64> {
    nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(2000.0, 300.0, -400.0),
        robcal_sdk::kinematics::rotation_from_fixed_xyz(
            0.2f64.to_radians(),
            -0.1f64.to_radians(),
            45f64.to_radians(),
        ),
    )
}
