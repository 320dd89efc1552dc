//! `robcal compensate`: compensated targets for a CSV of desired TCP poses (pose redefinition,
//! Eq. 7), written row for row to a CSV the controller side can use.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use nalgebra::{Isometry3, Translation3};

use robcal_sdk::kinematics::{JointKind, fixed_xyz_from_rotation, rotation_from_fixed_xyz};
use robcal_sdk::model::RobotModelFile;
use robcal_sdk::{CompensationRequest, Compensator};

/// Exit code when every row was read but some targets could not be compensated.
pub const EXIT_SOME_TARGETS_FAILED: u8 = 2;

/// The pose columns of the targets file, in order: mm, and degrees fixed-axis XYZ
/// (R = Rz(rz)·Ry(ry)·Rx(rx)).
const POSE_COLUMNS: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];

/// Arguments of `robcal compensate`.
#[derive(Debug, Clone, clap::Args)]
pub struct CompensateArgs {
    /// The controller's nominal robot model (TOML).
    #[arg(long, value_name = "FILE")]
    pub nominal: PathBuf,
    /// The calibrated robot model, in the measuring frame (TOML).
    #[arg(long, value_name = "FILE")]
    pub calibrated: PathBuf,
    /// Desired TCP poses in the measuring frame: CSV with header `x,y,z,rx,ry,rz`
    /// (mm; deg, fixed-axis XYZ R = Rz(rz)·Ry(ry)·Rx(rx)); other columns are ignored.
    #[arg(long, value_name = "FILE")]
    pub targets: PathBuf,
    /// Output CSV, one row per target: compensated `x,y,z,rx,ry,rz` in the controller's base
    /// frame, `q1..qN` (the controller's joints, deg or mm, as `robcal predict` reads them),
    /// `predicted_residual_mm`, `correction_mm`, `iterations`, `status`.
    #[arg(long, value_name = "FILE")]
    pub output: PathBuf,
    /// Repeat the correction until the calibrated model lands on the target (default: the
    /// linearised one-step Eq. 7).
    #[arg(long)]
    pub iterate: bool,
    /// Largest position correction accepted (mm; the compensator's default is 5 mm).
    #[arg(long, value_name = "MM")]
    pub max_correction: Option<f64>,
    /// Joints to start the first inverse kinematics from (the controller's joints, deg or mm,
    /// comma-separated; default: model joints all zero).
    #[arg(
        long,
        value_name = "Q1,..,QN",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub seed: Option<Vec<f64>>,
}

impl CompensateArgs {
    /// The compensator settings these arguments ask for, as the TOML table handed to the
    /// compensator plugin when it is created (only the keys given on the command line).
    pub fn settings_toml(&self) -> String {
        let mut settings = String::new();
        if self.iterate {
            settings.push_str("iterate = true\n");
        }
        if let Some(mm) = self.max_correction {
            // `{:?}` keeps a decimal point, so TOML reads a float even for whole numbers.
            let _ = writeln!(settings, "max_correction_mm = {mm:?}");
        }
        settings
    }
}

/// One desired pose read from the targets file.
struct TargetRow {
    line: u64,
    pose: Isometry3<f64>,
}

/// Runs `robcal compensate` with the given compensator (created from
/// [`CompensateArgs::settings_toml`]). Returns success when every target was compensated and
/// [`EXIT_SOME_TARGETS_FAILED`] when some were not (each reported on stderr as `file:line:
/// reason` and marked in the output); unreadable input is an error.
pub fn run(args: &CompensateArgs, compensator: &mut dyn Compensator) -> anyhow::Result<ExitCode> {
    let (nominal_text, nominal) = read_model(&args.nominal)?;
    let (calibrated_text, _) = read_model(&args.calibrated)?;
    let joint_kinds = nominal.chain().joint_kinds();
    let targets = read_targets(&args.targets)?;

    let seed = match &args.seed {
        None => Vec::new(),
        Some(values) => {
            if values.len() != joint_kinds.len() {
                bail!(
                    "--seed: expected {} joint values (deg or mm), found {}",
                    joint_kinds.len(),
                    values.len()
                );
            }
            let controller: Vec<f64> = values
                .iter()
                .zip(&joint_kinds)
                .map(|(&v, &kind)| from_file_units(v, kind))
                .collect();
            nominal.mapping().to_model(&controller)
        }
    };
    let request = CompensationRequest {
        nominal: nominal_text,
        calibrated: calibrated_text,
        targets: targets.iter().map(|t| t.pose).collect(),
        seed,
        controller_frame: None,
    };
    let results = compensator
        .compensate(&request)
        .context("compensation failed")?;
    if results.len() != targets.len() {
        bail!(
            "the compensator returned {} results for {} targets",
            results.len(),
            targets.len()
        );
    }

    let mut writer = csv::Writer::from_path(&args.output)
        .with_context(|| format!("cannot create {}", args.output.display()))?;
    let mut header: Vec<String> = POSE_COLUMNS.iter().map(|c| c.to_string()).collect();
    header.extend((1..=joint_kinds.len()).map(|i| format!("q{i}")));
    header.extend(
        [
            "predicted_residual_mm",
            "correction_mm",
            "iterations",
            "status",
        ]
        .map(String::from),
    );
    writer.write_record(&header)?;

    let mut failed = 0usize;
    for (row, result) in targets.iter().zip(&results) {
        let record: Vec<String> = match result {
            Ok(target) => {
                let p = target.pose.translation.vector;
                let r = fixed_xyz_from_rotation(&target.pose.rotation);
                let mut fields = vec![mm(p.x), mm(p.y), mm(p.z), deg(r[0]), deg(r[1]), deg(r[2])];
                // The controller's convention, through the nominal (controller) model's mapping.
                let joints = nominal.mapping().to_controller(&target.joints);
                fields.extend(
                    joints
                        .iter()
                        .zip(&joint_kinds)
                        .map(|(&q, &kind)| match kind {
                            JointKind::Revolute => deg(q),
                            JointKind::Prismatic => mm(q),
                        }),
                );
                fields.push(format!("{:.3e}", target.predicted_residual));
                fields.push(mm(target.correction));
                fields.push(target.iterations.to_string());
                fields.push("ok".to_string());
                fields
            }
            Err(err) => {
                failed += 1;
                eprintln!("{}:{}: {err}", args.targets.display(), row.line);
                let mut fields = vec![String::new(); header.len() - 1];
                fields.push(format!("error: {err}"));
                fields
            }
        };
        writer.write_record(&record)?;
    }
    writer
        .flush()
        .with_context(|| format!("cannot write {}", args.output.display()))?;

    if failed > 0 {
        eprintln!(
            "{failed} of {} targets could not be compensated",
            targets.len()
        );
        Ok(ExitCode::from(EXIT_SOME_TARGETS_FAILED))
    } else {
        Ok(ExitCode::SUCCESS)
    }
}

/// Reads and checks a robot model file; errors name the file, line and column.
fn read_model(path: &Path) -> anyhow::Result<(String, RobotModelFile)> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read robot model {}", path.display()))?;
    let model = RobotModelFile::from_toml(&text, &path.display().to_string())
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok((text, model))
}

/// Reads the targets CSV; every bad field is reported as `file:line:column: …`.
fn read_targets(path: &Path) -> anyhow::Result<Vec<TargetRow>> {
    let file = path.display().to_string();
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read targets {file}"))?;
    let lines: Vec<&str> = text.lines().collect();
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let headers = reader
        .headers()
        .with_context(|| format!("{file}:1: cannot read the header"))?
        .clone();
    let mut columns = [0usize; 6];
    for (slot, name) in columns.iter_mut().zip(POSE_COLUMNS) {
        *slot = headers.iter().position(|h| h == name).ok_or_else(|| {
            anyhow::anyhow!(
                "{file}:1: missing column `{name}` (expected a header with x,y,z,rx,ry,rz)"
            )
        })?;
    }

    let mut rows = Vec::new();
    let mut errors = Vec::new();
    for record in reader.records() {
        let record = match record {
            Ok(record) => record,
            Err(err) => {
                let line = err.position().map_or(0, |p| p.line());
                errors.push(format!("{file}:{line}: {}", csv_error_reason(&err)));
                continue;
            }
        };
        let line = record.position().map_or(0, |p| p.line());
        let raw = usize::try_from(line)
            .ok()
            .and_then(|l| lines.get(l.wrapping_sub(1)))
            .copied()
            .unwrap_or("");
        let mut values = [0.0; 6];
        let mut ok = true;
        for (k, (&index, name)) in columns.iter().zip(POSE_COLUMNS).enumerate() {
            let field = record.get(index).unwrap_or("");
            match field.parse::<f64>() {
                Ok(v) if v.is_finite() => values[k] = v,
                _ => {
                    ok = false;
                    let unit = if k < 3 { "mm" } else { "degrees" };
                    errors.push(format!(
                        "{file}:{line}:{}: `{name}`: expected a number in {unit}, found `{field}`",
                        field_column(raw, index)
                    ));
                }
            }
        }
        if ok {
            let [x, y, z, rx, ry, rz] = values;
            let pose = Isometry3::from_parts(
                Translation3::new(x, y, z),
                rotation_from_fixed_xyz(rx.to_radians(), ry.to_radians(), rz.to_radians()),
            );
            rows.push(TargetRow { line, pose });
        }
    }
    if !errors.is_empty() {
        bail!("{}", errors.join("\n"));
    }
    Ok(rows)
}

fn csv_error_reason(err: &csv::Error) -> String {
    match err.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("expected {expected_len} fields like the header, found {len}"),
        _ => err.to_string(),
    }
}

/// The 1-based character column where field `index` of a raw CSV line starts (after leading
/// blanks, which the reader trims).
fn field_column(line: &str, index: usize) -> usize {
    let mut field = 0;
    let mut in_quotes = false;
    let mut start = 0;
    for (i, c) in line.chars().enumerate() {
        if field == index {
            start = i;
            break;
        }
        match c {
            '"' => in_quotes = !in_quotes,
            ',' if !in_quotes => {
                field += 1;
                start = i + 1;
            }
            _ => {}
        }
    }
    let blanks = line
        .chars()
        .skip(start)
        .take_while(|c| c.is_whitespace())
        .count();
    start + blanks + 1
}

fn from_file_units(value: f64, kind: JointKind) -> f64 {
    match kind {
        JointKind::Revolute => value.to_radians(),
        JointKind::Prismatic => value,
    }
}

fn mm(value: f64) -> String {
    format!("{value:.6}")
}

fn deg(value: f64) -> String {
    format!("{:.9}", value.to_degrees())
}

#[cfg(test)]
mod tests {
    use super::*;
    use robcal_pose_redefinition::PoseRedefinition;

    const IRB2000: &str = include_str!("../../../configs/robots/irb2000.toml");

    /// A scratch directory for one test, removed when dropped.
    struct Scratch(PathBuf);

    impl Scratch {
        fn new(name: &str) -> Scratch {
            let dir = std::env::temp_dir()
                .join(format!("robcal-compensate-{}-{name}", std::process::id()));
            std::fs::create_dir_all(&dir).unwrap();
            Scratch(dir)
        }
        fn write(&self, name: &str, text: &str) -> PathBuf {
            let path = self.0.join(name);
            std::fs::write(&path, text).unwrap();
            path
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    /// The IRB2000 with a parallelogram mapping: its controller reports q3 against the ground.
    fn irb2000_parallelogram() -> String {
        format!(
            "{IRB2000}\n[mapping]\ncoupling = [[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], \
             [0, -1, 1, 0, 0, 0], [0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1]]\n"
        )
    }

    /// Nominal + a base placement and a few link errors, as a calibrated model.
    fn calibrated_model(nominal: &str) -> RobotModelFile {
        let nominal = RobotModelFile::from_toml(nominal, "nominal.toml").unwrap();
        let delta: Vec<f64> = nominal
            .chain()
            .error_parameters()
            .iter()
            .map(|p| match p.name.as_str() {
                "B.Tx" => 800.0,
                "B.Ty" => 150.0,
                "B.Rz" => 20f64.to_radians(),
                "2.Tx" => 0.6,
                "3.Tz" => -0.4,
                "4.Rx" => 0.03f64.to_radians(),
                _ => 0.0,
            })
            .collect();
        nominal.with_delta(&delta)
    }

    fn args_for(s: &Scratch, nominal: &str, targets: &str, iterate: bool) -> CompensateArgs {
        CompensateArgs {
            nominal: s.write("nominal.toml", nominal),
            calibrated: s.write("calibrated.toml", &calibrated_model(nominal).to_toml()),
            targets: s.write("targets.csv", targets),
            output: s.0.join("out.csv"),
            iterate,
            max_correction: None,
            seed: None,
        }
    }

    fn args(s: &Scratch, targets: &str, iterate: bool) -> CompensateArgs {
        args_for(s, IRB2000, targets, iterate)
    }

    fn csv_row(pose: &Isometry3<f64>) -> String {
        let p = pose.translation.vector;
        let r = fixed_xyz_from_rotation(&pose.rotation);
        format!(
            "{},{},{},{},{},{}",
            p.x,
            p.y,
            p.z,
            r[0].to_degrees(),
            r[1].to_degrees(),
            r[2].to_degrees()
        )
    }

    #[test]
    fn compensates_a_small_csv_row_for_row_and_marks_the_unreachable_row() {
        small_csv_round_trip("small", IRB2000);
    }

    #[test]
    fn writes_the_controllers_joints_through_the_mapping() {
        small_csv_round_trip("mapped", &irb2000_parallelogram());
    }

    /// Compensates three reachable targets and one unreachable one, then checks every written
    /// row against the models, reading the joints as `robcal predict` does.
    fn small_csv_round_trip(name: &str, nominal_text: &str) {
        let s = Scratch::new(name);
        let calibrated = calibrated_model(nominal_text);
        let chain = calibrated.chain();
        let joints: Vec<[f64; 6]> = vec![
            [10.0, 5.0, -5.0, 20.0, 40.0, 30.0],
            [-30.0, -10.0, 10.0, -45.0, -50.0, 10.0],
            [45.0, 15.0, 0.0, 60.0, 35.0, -60.0],
        ];
        let desired: Vec<Isometry3<f64>> = joints
            .iter()
            .map(|q| chain.forward(&q.map(f64::to_radians), &[]))
            .collect();
        let mut text = String::from("x,y,z,rx,ry,rz\n");
        text.push_str(&(csv_row(&desired[0]) + "\n"));
        text.push_str("5000,0,800,0,90,0\n"); // line 3: far out of reach
        text.push_str(&(csv_row(&desired[1]) + "\n"));
        text.push_str(&(csv_row(&desired[2]) + "\n"));
        let args = args_for(&s, nominal_text, &text, true);

        let mut compensator = PoseRedefinition::from_settings(&args.settings_toml()).unwrap();
        let code = run(&args, &mut compensator).unwrap();
        assert_eq!(code, ExitCode::from(EXIT_SOME_TARGETS_FAILED));

        let mut reader = csv::Reader::from_path(&args.output).unwrap();
        let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
        assert_eq!(
            header.join(","),
            "x,y,z,rx,ry,rz,q1,q2,q3,q4,q5,q6,predicted_residual_mm,correction_mm,iterations,status"
        );
        let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
        assert_eq!(rows.len(), 4);
        assert!(rows[1][15].starts_with("error: "), "{:?}", &rows[1]);
        assert!(rows[1][0].is_empty());

        let nominal = RobotModelFile::from_toml(nominal_text, "nominal").unwrap();
        for (row, p_d) in [&rows[0], &rows[2], &rows[3]].into_iter().zip(&desired) {
            assert_eq!(&row[15], "ok");
            let num = |i: usize| row[i].parse::<f64>().unwrap();
            let q_controller: Vec<f64> = (6..12).map(|i| num(i).to_radians()).collect();
            let q = calibrated.mapping().to_model(&q_controller);
            // The written joints put the calibrated robot on the desired pose…
            let landed = chain.forward(&q, &[]);
            let miss = (landed.translation.vector - p_d.translation.vector).norm();
            assert!(miss < 1e-5, "miss {miss} mm");
            // …and the written pose is what the nominal model gives for them (controller frame).
            let sent = nominal.chain().forward(&q, &[]);
            let p = sent.translation.vector;
            assert!((p.x - num(0)).abs() < 1e-5 && (p.y - num(1)).abs() < 1e-5);
            assert!((p.z - num(2)).abs() < 1e-5);
            let r = rotation_from_fixed_xyz(
                num(3).to_radians(),
                num(4).to_radians(),
                num(5).to_radians(),
            );
            assert!(r.angle_to(&sent.rotation) < 1e-7);
            assert!(num(12) < 1e-5 && num(13) > 0.1 && num(14) >= 1.0);
        }
    }

    #[test]
    fn bad_rows_are_reported_by_file_line_and_column() {
        let s = Scratch::new("bad");
        let text = "x,y,z,rx,ry,rz\n900,0,1500,0,90,0\n900, abc,1500,0,90,0\n900,0,1500,0,90\n";
        let args = args(&s, text, false);
        let mut compensator = PoseRedefinition::from_settings(&args.settings_toml()).unwrap();
        let err = run(&args, &mut compensator).unwrap_err().to_string();
        let file = args.targets.display().to_string();
        assert!(
            err.contains(&format!("{file}:3:6: `y`: expected a number in mm")),
            "{err}"
        );
        assert!(
            err.contains(&format!("{file}:4: expected 6 fields")),
            "{err}"
        );
        assert!(!args.output.exists(), "no output for unreadable input");
    }

    #[test]
    fn missing_column_is_named() {
        let s = Scratch::new("column");
        let args = args(&s, "x,y,z,rx,ry\n1,2,3,4,5\n", false);
        let mut compensator = PoseRedefinition::from_settings("").unwrap();
        let err = run(&args, &mut compensator).unwrap_err().to_string();
        assert!(err.contains(":1: missing column `rz`"), "{err}");
    }

    #[test]
    fn settings_follow_the_flags() {
        let s = Scratch::new("settings");
        let mut a = args(&s, "x,y,z,rx,ry,rz\n", true);
        a.max_correction = Some(3.0);
        let settings = PoseRedefinition::from_settings(&a.settings_toml()).unwrap();
        assert!(settings.settings().iterate);
        assert_eq!(settings.settings().max_correction_mm, 3.0);
    }
}
