//! A job checked before anything moves (`robcal check`): its plan per volume, the ISO 9283
//! poses, the identifiability of the calibration points at the nominal model, the predicted
//! accuracy per region and the orientation design against fixed and random orientations.

use robcal_sdk::model::RobotModelFile;

use super::resolve::load_model;
use super::settings::IdentificationSettings;
use crate::components::ComponentSource;
use crate::identification::analysis::{Assumed, PoseSetAnalysis, analyze_poses};
use crate::job::Job;
use crate::plan::accuracy::{PredictedAccuracy, predict, prior_magnitudes};
use crate::plan::{Plan, VolumeDesign, make_plan};
use crate::role::Role;

/// 3-D RMS measurement noise when neither the plan nor the device states one (mm): the
/// ROMER arm's accuracy.
pub const DEFAULT_NOISE_MM: f64 = 0.087;

/// Mean error from unidentified directions above which a region is named as off (mm).
pub const UNIDENTIFIED_WARNING_MM: f64 = 0.05;

/// One volume's planned points.
#[derive(Debug, Clone, PartialEq)]
pub struct VolumeCounts {
    /// The volume's name.
    pub name: String,
    /// Cube side (mm).
    pub side_mm: f64,
    /// Calibration points.
    pub calibration: usize,
    /// Held-out points.
    pub held_out: usize,
    /// Validation targets.
    pub validation: usize,
}

/// The ISO 9283 poses of the job, placed and reachable.
#[derive(Debug, Clone, PartialEq)]
pub struct Iso9283Check {
    /// The diagonal plane (`C1-C2-C7-C8`, …).
    pub plane: String,
    /// The cube's side (mm).
    pub side_mm: f64,
    /// Cycles per series.
    pub cycles: usize,
    /// Measurements of both series.
    pub measurements: usize,
}

/// One region's predicted accuracy.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionPrediction {
    /// The region.
    pub name: String,
    /// What the plan predicts there (mm).
    pub accuracy: PredictedAccuracy,
    /// The unidentified directions can cause more than [`UNIDENTIFIED_WARNING_MM`] on average.
    pub off: bool,
}

/// What `robcal check` finds.
#[derive(Debug, Clone)]
pub struct CheckReport {
    /// The job's name.
    pub job: String,
    /// The robot model's name.
    pub robot: String,
    /// The robot's joints.
    pub joints: usize,
    /// Per volume, in job order.
    pub volumes: Vec<VolumeCounts>,
    /// Calibration and held-out points, every one reachable within the joint limits.
    pub points: usize,
    /// The ISO 9283 poses, when the job has `[iso9283]`.
    pub iso9283: Option<Iso9283Check>,
    /// Every calibration point analysed, position only, at the identification's own guard and
    /// the job's noise and error magnitudes, as `identify` and `analyze` report it.
    pub position: PoseSetAnalysis,
    /// The same with orientation rows (a 6-DoF device).
    pub with_orientation: PoseSetAnalysis,
    /// The selection rule, in identify's words.
    pub selection: String,
    /// The rank threshold (`[identification] min_singular_ratio`).
    pub min_singular_ratio: f64,
    /// Measurement noise of the prediction (mm, 3-D RMS).
    pub noise_mm: f64,
    /// Prior magnitudes of the unidentified directions (mm, deg).
    pub prior: (f64, f64),
    /// Per volume, the predicted accuracy.
    pub predicted: Vec<RegionPrediction>,
    /// Per volume with an orientation design, how it was chosen.
    pub designs: Vec<VolumeDesign>,
}

/// Checks `job` without moving anything: every point planned and reachable, then what the
/// plan lets identification see.
pub fn check(job: &Job, components: &dyn ComponentSource) -> anyhow::Result<CheckReport> {
    let model = load_model(job, components)?;
    let identification = IdentificationSettings::resolve(job, &model)?;
    let plan = make_plan(job, &model)?;
    let iso9283 = super::iso9283::plan(job, &model)?.map(|iso| Iso9283Check {
        plane: iso.plane.clone(),
        side_mm: iso.cube.side,
        cycles: iso.cycles,
        measurements: 2 * iso.cycles * iso.targets.len(),
    });
    let chain = model.chain();
    // Controller joints, as a measurement file would give them.
    let cal: Vec<Vec<f64>> = plan
        .points
        .iter()
        .filter(|p| p.role == Role::Calibration)
        .map(|p| model.mapping().to_controller(&p.joints))
        .collect();
    // The rank at the identification's own guard, as `identify` and `analyze` report it.
    let ratio = identification.min_singular_ratio();
    let assumed = Assumed {
        noise_mm: noise_mm(job),
        length_mm: job.plan.prior_mm,
        angle_deg: job.plan.prior_deg,
    };
    Ok(CheckReport {
        job: job.job.name.clone(),
        robot: model.name().to_string(),
        joints: chain.joint_count(),
        volumes: volume_counts(job, &plan),
        points: plan.points.len(),
        iso9283,
        position: analyze_poses(&model, &cal, true, ratio, assumed),
        // A 6-DoF device (a tracker's probe) also measures orientation: more directions.
        with_orientation: analyze_poses(&model, &cal, false, ratio, assumed),
        selection: identification.options(None).selection.statement(),
        min_singular_ratio: ratio,
        noise_mm: assumed.noise_mm,
        prior: (job.plan.prior_mm, job.plan.prior_deg),
        predicted: predicted_accuracy(job, &model, &plan, ratio),
        designs: plan.designs.clone(),
    })
}

fn volume_counts(job: &Job, plan: &Plan) -> Vec<VolumeCounts> {
    job.volumes
        .iter()
        .map(|volume| {
            let count = |role: Role| {
                plan.points
                    .iter()
                    .filter(|p| p.region == volume.name && p.role == role)
                    .count()
            };
            VolumeCounts {
                name: volume.name.clone(),
                side_mm: volume.side,
                calibration: count(Role::Calibration),
                held_out: count(Role::HeldOut),
                validation: plan
                    .validation
                    .iter()
                    .find(|v| v.region == volume.name)
                    .map_or(0, |v| v.targets.len()),
            }
        })
        .collect()
}

/// The prediction's noise: `[plan] noise_mm`, else the device's `noise_mm` or `sigma_mm`
/// setting, else [`DEFAULT_NOISE_MM`].
fn noise_mm(job: &Job) -> f64 {
    job.plan
        .noise_mm
        .or_else(|| {
            ["noise_mm", "sigma_mm"]
                .iter()
                .find_map(|k| job.device.settings.get(*k).and_then(|v| v.as_float()))
        })
        .unwrap_or(DEFAULT_NOISE_MM)
}

/// Per volume: the predicted error of the calibrated model at the plan's evaluation poses
/// (held-out and validation, else its calibration points) and what the unidentified
/// directions can still cause there; `guard` is the identification's numerical guard.
fn predicted_accuracy(
    job: &Job,
    model: &RobotModelFile,
    plan: &Plan,
    guard: f64,
) -> Vec<RegionPrediction> {
    let chain = model.chain();
    let prior = prior_magnitudes(chain, job.plan.prior_mm, job.plan.prior_deg);
    let noise = noise_mm(job);
    job.volumes
        .iter()
        .map(|volume| {
            let joints = |held_out: bool| -> Vec<Vec<f64>> {
                plan.points
                    .iter()
                    .filter(|p| p.region == volume.name && (p.role == Role::HeldOut) == held_out)
                    .map(|p| p.joints.clone())
                    .collect()
            };
            let calibration = joints(false);
            let mut evaluation = joints(true);
            if let Some(v) = plan.validation.iter().find(|v| v.region == volume.name) {
                evaluation.extend(v.joints.iter().cloned());
            }
            if evaluation.is_empty() {
                evaluation = calibration.clone();
            }
            let accuracy = predict(chain, &calibration, &evaluation, noise, &prior, guard);
            RegionPrediction {
                name: volume.name.clone(),
                off: accuracy.unidentified_mean_mm > UNIDENTIFIED_WARNING_MM,
                accuracy,
            }
        })
        .collect()
}
