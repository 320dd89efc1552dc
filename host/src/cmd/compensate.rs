//! `robcal compensate`: compensated targets for a CSV of desired TCP poses (pose redefinition,
//! Eq. 7), written row for row to a CSV the controller side can use.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use robcal_sdk::kinematics::{JointKind, fixed_xyz_from_rotation};
use robcal_sdk::{CompensationRequest, Compensator};

use crate::io::targets::POSE_COLUMNS;
use crate::io::units::model_joints_from_file;
use crate::io::{read_robot, read_targets};

/// Exit code when every row was read but some targets could not be compensated.
pub const EXIT_SOME_TARGETS_FAILED: u8 = 2;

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

/// Runs `robcal compensate` with the given compensator (created from
/// [`CompensateArgs::settings_toml`]). Returns success when every target was compensated and
/// [`EXIT_SOME_TARGETS_FAILED`] when some were not (each reported on stderr as `file:line:
/// reason` and marked in the output); unreadable input is an error.
pub fn run(args: &CompensateArgs, compensator: &mut dyn Compensator) -> anyhow::Result<ExitCode> {
    let (nominal_text, nominal) = read_robot(&args.nominal)?;
    let (calibrated_text, _) = read_robot(&args.calibrated)?;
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
            model_joints_from_file(&nominal, values)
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

fn mm(value: f64) -> String {
    format!("{value:.6}")
}

fn deg(value: f64) -> String {
    format!("{:.9}", value.to_degrees())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::Scratch;
    use nalgebra::Isometry3;
    use robcal_pose_redefinition::PoseRedefinition;
    use robcal_sdk::kinematics::rotation_from_fixed_xyz;
    use robcal_sdk::model::RobotModelFile;

    const IRB2000: &str = include_str!("../../../configs/robots/irb2000.toml");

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
        let s = Scratch::new(&format!("compensate-{name}"));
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
        let s = Scratch::new("compensate-bad");
        let text = "x,y,z,rx,ry,rz\n900,0,1500,0,90,0\n900, abc,1500,0,90,0\n900,0,1500,0,90\n";
        let args = args(&s, text, false);
        let mut compensator = PoseRedefinition::from_settings(&args.settings_toml()).unwrap();
        let err = run(&args, &mut compensator).unwrap_err().to_string();
        let file = args.targets.display().to_string();
        assert!(
            err.contains(&format!("{file}:3:2: `y` is `abc`, expected a number (mm)")),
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
        let s = Scratch::new("compensate-column");
        let args = args(&s, "x,y,z,rx,ry\n1,2,3,4,5\n", false);
        let mut compensator = PoseRedefinition::from_settings("").unwrap();
        let err = run(&args, &mut compensator).unwrap_err().to_string();
        assert!(err.contains(":1: missing column `rz`"), "{err}");
    }

    #[test]
    fn settings_follow_the_flags() {
        let s = Scratch::new("compensate-settings");
        let mut a = args(&s, "x,y,z,rx,ry,rz\n", true);
        a.max_correction = Some(3.0);
        let settings = PoseRedefinition::from_settings(&a.settings_toml()).unwrap();
        assert!(settings.settings().iterate);
        assert_eq!(settings.settings().max_correction_mm, 3.0);
    }
}
