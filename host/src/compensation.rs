//! Compensated targets for a CSV of desired TCP poses (pose redefinition, Eq. 7): the use-case
//! behind `robcal compensate --targets`. The targets file is read, every target compensated,
//! the output CSV written row for row; what happened to each target comes back for the caller
//! to report.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use nalgebra::Isometry3;
use robcal_sdk::kinematics::{JointKind, fixed_xyz_from_rotation};
use robcal_sdk::model::{RangeExcess, RobotModelFile};
use robcal_sdk::{CompensatedTarget, CompensationRequest, Compensator};

use crate::io::targets::POSE_COLUMNS;
use crate::io::units::model_joints_from_file;
use crate::io::{OutputFiles, read_robot, read_targets};

/// The frame desired poses are given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TargetFrame {
    /// The measuring device's frame, the calibrated model's.
    Measuring,
    /// The controller's base frame, the nominal model's.
    Controller,
}

/// What to compensate and where to write it.
#[derive(Debug, Clone)]
pub struct TargetCompensation {
    /// The controller's nominal robot model (TOML).
    pub nominal: PathBuf,
    /// The calibrated robot model, with its `[controller_frame]`.
    pub calibrated: PathBuf,
    /// Desired TCP poses (`x,y,z,rx,ry,rz`; mm, deg).
    pub targets: PathBuf,
    /// The frame the targets are given in.
    pub frame: TargetFrame,
    /// Controller joints (deg or mm) to start the first inverse kinematics from.
    pub seed: Option<Vec<f64>>,
    /// The output CSV.
    pub output: PathBuf,
}

/// What happened to one target.
#[derive(Debug, Clone)]
pub struct TargetOutcome {
    /// Its line in the targets file.
    pub line: u64,
    /// How the compensated joints or the target lie outside the calibrated range (empty:
    /// inside, or no range recorded).
    pub outside_range: Vec<RangeExcess>,
    /// Why it could not be compensated (`None`: it was).
    pub error: Option<String>,
}

/// What a compensation of a targets file did (the output is written).
#[derive(Debug, Clone)]
pub struct TargetsReport {
    /// Per target, in file order.
    pub targets: Vec<TargetOutcome>,
}

impl TargetsReport {
    /// Targets that could not be compensated.
    pub fn failed(&self) -> usize {
        self.targets.iter().filter(|t| t.error.is_some()).count()
    }

    /// Targets outside the calibrated range.
    pub fn outside(&self) -> usize {
        self.targets
            .iter()
            .filter(|t| !t.outside_range.is_empty())
            .count()
    }
}

/// Compensates every target of `job.targets` through `compensator` and writes the output CSV:
/// compensated pose in the controller's base frame, controller joints, predicted residual,
/// correction, iterations, `outside_range` (when the calibrated model records its range) and
/// status. Unreadable input is an error and writes nothing.
pub fn compensate_targets(
    job: &TargetCompensation,
    compensator: &mut dyn Compensator,
) -> anyhow::Result<TargetsReport> {
    let (nominal_text, nominal) = read_robot(&job.nominal)?;
    let (calibrated_text, calibrated) = read_robot(&job.calibrated)?;
    let frame = calibrated_controller_frame(&job.calibrated, &calibrated)?;
    let targets = read_targets(&job.targets)?;
    let to_measuring = match job.frame {
        TargetFrame::Measuring => Isometry3::identity(),
        TargetFrame::Controller => frame,
    };
    let request = CompensationRequest {
        nominal: nominal_text,
        calibrated: calibrated_text,
        targets: targets.iter().map(|t| to_measuring * t.pose).collect(),
        seed: seed_joints(&nominal, job.seed.as_deref())?,
        controller_frame: Some(frame),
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
    let with_range = calibrated.calibrated_range().is_some();
    let mut writer = csv::Writer::from_writer(Vec::new());
    let header = output_header(&nominal, with_range);
    writer.write_record(&header)?;
    let mut outcomes = Vec::new();
    for ((row, result), desired) in targets.iter().zip(&results).zip(&request.targets) {
        // Where the calibration holds: the joints the robot will take, the target's position.
        let outside_range = calibrated.outside_calibrated_range(
            result.as_ref().ok().map(|t| t.joints.as_slice()),
            Some(&desired.translation.vector.into()),
        );
        let mut record = match result {
            Ok(target) => output_fields(&nominal, target),
            Err(_) => vec![String::new(); header.len() - 1 - usize::from(with_range)],
        };
        if with_range {
            record.push(if outside_range.is_empty() { "0" } else { "1" }.to_string());
        }
        record.push(match result {
            Ok(_) => "ok".to_string(),
            Err(err) => format!("error: {err}"),
        });
        writer.write_record(&record)?;
        outcomes.push(TargetOutcome {
            line: row.line,
            outside_range,
            error: result.as_ref().err().map(ToString::to_string),
        });
    }
    let text = String::from_utf8(writer.into_inner()?)?;
    let mut outputs = OutputFiles::new(&[&job.nominal, &job.calibrated, &job.targets]);
    outputs.add(&job.output, &text)?;
    outputs.commit()?;
    Ok(TargetsReport { targets: outcomes })
}

/// The output CSV's header for `nominal`'s joints.
fn output_header(nominal: &RobotModelFile, with_range: bool) -> Vec<String> {
    let mut header: Vec<String> = POSE_COLUMNS.iter().map(|c| c.to_string()).collect();
    header.extend((1..=nominal.chain().joint_count()).map(|i| format!("q{i}")));
    header.extend(
        ["predicted_residual_mm", "correction_mm", "iterations"]
            .into_iter()
            .chain(with_range.then_some("outside_range"))
            .chain(["status"])
            .map(String::from),
    );
    header
}

/// A compensated target's fields: pose (mm, deg), controller joints (deg or mm), predicted
/// residual, correction and iterations.
fn output_fields(nominal: &RobotModelFile, target: &CompensatedTarget) -> Vec<String> {
    let p = target.pose.translation.vector;
    let r = fixed_xyz_from_rotation(&target.pose.rotation);
    let mut fields = vec![mm(p.x), mm(p.y), mm(p.z), deg(r[0]), deg(r[1]), deg(r[2])];
    // The controller's convention, through the nominal (controller) model's mapping.
    let joints = nominal.mapping().to_controller(&target.joints);
    let kinds = nominal.chain().joint_kinds();
    fields.extend(joints.iter().zip(&kinds).map(|(&q, &kind)| match kind {
        JointKind::Revolute => deg(q),
        JointKind::Prismatic => mm(q),
    }));
    fields.push(format!("{:.3e}", target.predicted_residual));
    fields.push(mm(target.correction));
    fields.push(target.iterations.to_string());
    fields
}

/// The IK seed `seed` (controller joints, deg or mm) gives, in model joints (empty: none).
pub fn seed_joints(nominal: &RobotModelFile, seed: Option<&[f64]>) -> anyhow::Result<Vec<f64>> {
    let joint_count = nominal.chain().joint_count();
    match seed {
        None => Ok(Vec::new()),
        Some(values) if values.len() != joint_count => bail!(
            "--seed: expected {joint_count} joint values (deg or mm), found {}",
            values.len()
        ),
        Some(values) => Ok(model_joints_from_file(nominal, values)),
    }
}

/// The calibrated model's `[controller_frame]` (measuring ← controller), which the
/// compensation needs: the base a calibration fits absorbs link errors the data cannot tell
/// apart from it, so the calibrated base is not the controller's frame.
pub fn calibrated_controller_frame(
    path: &Path,
    calibrated: &RobotModelFile,
) -> anyhow::Result<Isometry3<f64>> {
    calibrated
        .controller_frame()
        .map(|f| f.isometry())
        .with_context(|| {
            format!(
                "{}: the calibrated model has no [controller_frame] (the controller's base frame \
                 in the measuring frame); write it with `robcal identify --output` or take a \
                 job's calibrated.toml",
                path.display()
            )
        })
}

fn mm(value: f64) -> String {
    format!("{value:.6}")
}

fn deg(value: f64) -> String {
    format!("{:.9}", value.to_degrees())
}
