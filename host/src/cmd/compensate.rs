//! `robcal compensate`: compensated targets for a CSV of desired TCP poses (pose redefinition,
//! Eq. 7), written row for row to a CSV the controller side can use; or, with `--program`, a
//! robot program file compensated in place ([`crate::program`]).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;
use robcal_sdk::{Compensator, ProgramFormat};

pub use crate::compensation::TargetFrame;
use crate::compensation::{TargetCompensation, compensate_targets};
use crate::identification::{EXIT_OUTSIDE_RANGE, range_summary, range_warning};
use crate::program::FrameArg;
use crate::program::file::{ProgramFileCompensation, compensate_program_file};

/// Exit code when every row was read but some targets could not be compensated.
pub const EXIT_SOME_TARGETS_FAILED: u8 = 2;

/// Arguments of `robcal compensate`.
#[derive(Debug, Clone, clap::Args)]
pub struct CompensateArgs {
    /// The controller's nominal robot model (TOML).
    #[arg(long, value_name = "FILE")]
    pub nominal: PathBuf,
    /// The calibrated robot model, in the measuring frame (TOML, as `robcal identify` or a job
    /// writes it, with the `[controller_frame]` its calibration registered).
    #[arg(long, value_name = "FILE")]
    pub calibrated: PathBuf,
    /// Desired TCP poses: CSV with header `x,y,z,rx,ry,rz` (mm; deg, fixed-axis XYZ
    /// R = Rz(rz)·Ry(ry)·Rx(rx)), in the frame `--frame` names; other columns are ignored.
    #[arg(long, value_name = "FILE", required_unless_present = "program")]
    pub targets: Option<PathBuf>,
    /// A robot program to compensate instead of a CSV, in a format a `program-format` plugin
    /// reads: its targets are written back into `--output`, every other byte kept.
    #[arg(long, value_name = "FILE", conflicts_with = "targets")]
    pub program: Option<PathBuf>,
    /// The program's format component (default: the one whose extensions include the
    /// program's).
    #[arg(long, value_name = "NAME", requires = "program")]
    pub format: Option<String>,
    /// A program's tool: `NAME` (declared in the program) or `x,y,z,rx,ry,rz` (mm, deg) for
    /// the targets whose program names none, or `NAME=x,y,z,rx,ry,rz` for a tool the program
    /// uses but does not declare. Repeatable.
    #[arg(
        long,
        value_name = "TOOL",
        allow_hyphen_values = true,
        requires = "program"
    )]
    pub tool: Vec<FrameArg>,
    /// A program's work object, as `--tool` (default: the robot's base frame).
    #[arg(
        long,
        value_name = "WOBJ",
        allow_hyphen_values = true,
        requires = "program"
    )]
    pub wobj: Vec<FrameArg>,
    /// The tool the model's tool link stands for, as `--tool` (default: each target's own
    /// tool, so the program's poses are poses of the model's tool link).
    #[arg(
        long,
        value_name = "TOOL",
        allow_hyphen_values = true,
        requires = "program"
    )]
    pub model_tool: Option<FrameArg>,
    /// A file in the program's format that declares tools and work objects the program uses
    /// by name (a controller's frame data); `--tool`/`--wobj` values given by name override
    /// it. Repeatable.
    #[arg(long, value_name = "FILE", requires = "program")]
    pub frames: Vec<PathBuf>,
    /// Per-target report of a program's compensation: JSON for `.json`, CSV otherwise
    /// (`name,line,correction_mm,predicted_residual_mm,outside_range,status`).
    #[arg(long, value_name = "FILE", requires = "program")]
    pub report: Option<PathBuf>,
    /// Largest joint change (deg) between the nominal IK of a programmed target and its
    /// compensated joints; beyond it the target changed configuration and is left as it was.
    #[arg(long, value_name = "DEG", default_value_t = 10.0)]
    pub max_joint_change: f64,
    /// The frame the targets are given in: `measuring` (the measuring device's) or
    /// `controller` (the controller's base frame, as an offline program has them).
    #[arg(long, value_enum, default_value_t = TargetFrame::Measuring)]
    pub frame: TargetFrame,
    /// Output CSV, one row per target: compensated `x,y,z,rx,ry,rz` in the controller's base
    /// frame, `q1..qN` (the controller's joints, deg or mm, as `robcal predict` reads them),
    /// `predicted_residual_mm`, `correction_mm`, `iterations`, `outside_range` (1 or 0, when
    /// the calibrated model records its calibrated range), `status`. With `--program`: the
    /// compensated program.
    #[arg(long, value_name = "FILE")]
    pub output: PathBuf,
    /// Repeat the correction until the calibrated model lands on the target (default: the
    /// linearised one-step Eq. 7).
    #[arg(long)]
    pub iterate: bool,
    /// Largest position correction accepted (mm; the compensator's default is 5 mm).
    #[arg(long, value_name = "MM")]
    pub max_correction: Option<f64>,
    /// Exit with code 3 when every target was compensated but some lie outside the calibrated
    /// model's calibrated range (otherwise a warning).
    #[arg(long)]
    pub strict: bool,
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
    /// compensator plugin when it is created (only the keys given on the command line). A
    /// calibrated model marked `position_only` needs none: the compensator reads the mark from
    /// the model in each request, as it does in a job.
    pub fn settings_toml(&self) -> anyhow::Result<String> {
        let mut settings = String::new();
        if self.iterate {
            settings.push_str("iterate = true\n");
        }
        if let Some(mm) = self.max_correction {
            // `{:?}` keeps a decimal point, so TOML reads a float even for whole numbers.
            let _ = writeln!(settings, "max_correction_mm = {mm:?}");
        }
        Ok(settings)
    }
}

/// Runs `robcal compensate` with the given compensator (created from
/// [`CompensateArgs::settings_toml`]). Returns success when every target was compensated and
/// [`EXIT_SOME_TARGETS_FAILED`] when some were not (each reported on stderr as `file:line:
/// reason` and marked in the output); unreadable input is an error.
pub fn run(args: &CompensateArgs, compensator: &mut dyn Compensator) -> anyhow::Result<ExitCode> {
    let Some(targets) = &args.targets else {
        bail!("--targets FILE or --program FILE is required");
    };
    let job = TargetCompensation {
        nominal: args.nominal.clone(),
        calibrated: args.calibrated.clone(),
        targets: targets.clone(),
        frame: args.frame,
        seed: args.seed.clone(),
        output: args.output.clone(),
    };
    let report = compensate_targets(&job, compensator)?;
    let source = targets.display().to_string();
    for t in &report.targets {
        if !t.outside_range.is_empty() {
            let at = format!("{source}:{}", t.line);
            eprintln!("warning: {}", range_warning(&at, &t.outside_range));
        }
        if let Some(err) = &t.error {
            eprintln!("{source}:{}: {err}", t.line);
        }
    }
    let (failed, outside, count) = (report.failed(), report.outside(), report.targets.len());
    if outside > 0 {
        eprintln!("warning: {}", range_summary(outside, count, "targets"));
    }
    if failed > 0 {
        eprintln!("{failed} of {count} targets could not be compensated");
        Ok(ExitCode::from(EXIT_SOME_TARGETS_FAILED))
    } else if args.strict && outside > 0 {
        Ok(ExitCode::from(EXIT_OUTSIDE_RANGE))
    } else {
        Ok(ExitCode::SUCCESS)
    }
}

/// Runs `robcal compensate --program`: the program's targets compensated through
/// `compensator` and written back by `format` (the component `format_name`) into `--output`.
/// Success when every target was compensated, [`EXIT_SOME_TARGETS_FAILED`] when some were left
/// as they were (each reported on stderr as `file:line: name: reason`).
pub fn run_program(
    args: &CompensateArgs,
    compensator: &mut dyn Compensator,
    format: &dyn ProgramFormat,
    format_name: &str,
) -> anyhow::Result<ExitCode> {
    let Some(path) = &args.program else {
        bail!("--program FILE is required");
    };
    let job = ProgramFileCompensation {
        nominal: args.nominal.clone(),
        calibrated: args.calibrated.clone(),
        program: path.clone(),
        frames: args.frames.clone(),
        tools: args.tool.clone(),
        work_objects: args.wobj.clone(),
        model_tool: args.model_tool.clone(),
        seed: args.seed.clone(),
        max_joint_change_deg: args.max_joint_change,
        output: args.output.clone(),
        report: args.report.clone(),
    };
    let result = compensate_program_file(&job, compensator, format, format_name)?;
    let failed: Vec<_> = result.targets.iter().filter(|t| !t.ok()).collect();
    for t in &failed {
        eprintln!("{}:{}: {}: {}", path.display(), t.line, t.name, t.status);
    }
    let source = path.display().to_string();
    let outside: Vec<_> = result
        .targets
        .iter()
        .filter(|t| !t.outside_range.is_empty())
        .collect();
    for t in &outside {
        let at = format!("{source}:{}: {}", t.line, t.name);
        eprintln!("warning: {}", range_warning(&at, &t.outside_range));
    }
    if !outside.is_empty() {
        eprintln!(
            "warning: {}",
            range_summary(outside.len(), result.targets.len(), "targets")
        );
    }
    if failed.is_empty() {
        if args.strict && !outside.is_empty() {
            return Ok(ExitCode::from(EXIT_OUTSIDE_RANGE));
        }
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "{} of {} targets could not be compensated and were left as they were",
            failed.len(),
            result.targets.len()
        );
        Ok(ExitCode::from(EXIT_SOME_TARGETS_FAILED))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::program::file::program_format;
    use crate::test_support::Scratch;
    use nalgebra::Isometry3;
    use robcal_pose_redefinition::PoseRedefinition;
    use robcal_sdk::kinematics::fixed_xyz_from_rotation;
    use robcal_sdk::kinematics::rotation_from_fixed_xyz;
    use robcal_sdk::model::ControllerFrame;
    use robcal_sdk::model::RobotModelFile;
    use std::path::PathBuf;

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
        // The base placement alone is the controller frame here (nominal base: identity).
        let calibrated = nominal.with_delta(&delta);
        let frame = robcal_pose_redefinition::base_transform(calibrated.chain(), "c").unwrap();
        calibrated.with_controller_frame(Some(ControllerFrame::from_isometry(&frame)))
    }

    fn args_for(s: &Scratch, nominal: &str, targets: &str, iterate: bool) -> CompensateArgs {
        CompensateArgs {
            nominal: s.write("nominal.toml", nominal),
            calibrated: s.write("calibrated.toml", &calibrated_model(nominal).to_toml()),
            targets: Some(s.write("targets.csv", targets)),
            program: None,
            format: None,
            tool: Vec::new(),
            wobj: Vec::new(),
            model_tool: None,
            frames: Vec::new(),
            report: None,
            max_joint_change: 10.0,
            output: s.0.join("out.csv"),
            frame: TargetFrame::Measuring,
            iterate,
            max_correction: None,
            seed: None,
            strict: false,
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

        let mut compensator =
            PoseRedefinition::from_settings(&args.settings_toml().unwrap()).unwrap();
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
        let mut compensator =
            PoseRedefinition::from_settings(&args.settings_toml().unwrap()).unwrap();
        let err = run(&args, &mut compensator).unwrap_err().to_string();
        let file = args.targets.as_ref().unwrap().display().to_string();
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
    fn a_calibrated_model_without_controller_frame_is_refused() {
        let s = Scratch::new("compensate-no-frame");
        let mut a = args(&s, "x,y,z,rx,ry,rz\n900,0,1500,0,90,0\n", false);
        a.calibrated = s.write("bare.toml", IRB2000);
        let mut compensator = PoseRedefinition::from_settings("").unwrap();
        let err = run(&a, &mut compensator).unwrap_err().to_string();
        assert!(
            err.contains("bare.toml: the calibrated model has no [controller_frame]"),
            "{err}"
        );
        assert!(!a.output.exists());
    }

    #[test]
    fn the_program_format_is_the_one_whose_extensions_include_the_programs() {
        let s = Scratch::new("compensate-format");
        let mut a = args(&s, "x,y,z,rx,ry,rz\n", false);
        let formats = |list: &[(&str, &[&str])]| -> Vec<(String, Vec<String>)> {
            list.iter()
                .map(|(n, e)| (n.to_string(), e.iter().map(|e| e.to_string()).collect()))
                .collect()
        };
        let two = formats(&[("alpha", &["al", "alx"]), ("beta", &[".be"])]);
        a.program = Some(PathBuf::from("cell.ALX"));
        assert_eq!(
            program_format(a.format.as_deref(), a.program.as_deref().unwrap(), &two).unwrap(),
            "alpha"
        );
        a.program = Some(PathBuf::from("cell.be"));
        assert_eq!(
            program_format(a.format.as_deref(), a.program.as_deref().unwrap(), &two).unwrap(),
            "beta"
        );

        a.program = Some(PathBuf::from("cell.txt"));
        assert_eq!(
            program_format(a.format.as_deref(), a.program.as_deref().unwrap(), &two)
                .unwrap_err()
                .to_string(),
            "cell.txt: cannot tell the program format from the extension `txt`: no program \
             format reads it (alpha: .al, .alx; beta: .be); give --format"
        );
        let err = program_format(a.format.as_deref(), a.program.as_deref().unwrap(), &[])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("(no program-format plugin is loaded)"),
            "{err}"
        );

        let clash = formats(&[("alpha", &["al"]), ("gamma", &["AL"])]);
        a.program = Some(PathBuf::from("cell.al"));
        assert_eq!(
            program_format(a.format.as_deref(), a.program.as_deref().unwrap(), &clash)
                .unwrap_err()
                .to_string(),
            "cell.al: cannot tell the program format from the extension `al`: the program \
             formats alpha, gamma all read it; give --format"
        );
        a.format = Some("gamma".into());
        assert_eq!(
            program_format(a.format.as_deref(), a.program.as_deref().unwrap(), &clash).unwrap(),
            "gamma"
        );
    }

    #[test]
    fn settings_follow_the_flags() {
        let s = Scratch::new("compensate-settings");
        let mut a = args(&s, "x,y,z,rx,ry,rz\n", true);
        a.max_correction = Some(3.0);
        let settings = PoseRedefinition::from_settings(&a.settings_toml().unwrap()).unwrap();
        assert!(settings.settings().iterate);
        assert_eq!(settings.settings().max_correction_mm, 3.0);
    }
}
