//! `robcal check JOB`: validate a job and print its plan, without moving anything.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::components::ComponentSource;
use crate::identification::analysis::{Assumed, analyze_poses};
use crate::job::Job;
use crate::pipeline::load_model;
use crate::plan::accuracy::{predict, prior_magnitudes};
use crate::plan::{Plan, Role, make_plan};

/// Arguments of `robcal check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// The job file (TOML).
    pub job: PathBuf,
}

/// Runs `robcal check`: the plan per volume, reachability, and the identifiability of the
/// calibration points (position-only, at the nominal model).
pub fn run(job: &Job, components: &dyn ComponentSource) -> anyhow::Result<ExitCode> {
    let model = load_model(job, components)?;
    let plan = make_plan(job, &model)?;
    println!(
        "job `{}`: robot `{}`, {} joints",
        job.job.name,
        model.name(),
        model.chain().joint_count()
    );
    println!(
        "{:<16} {:>6} {:>12} {:>9} {:>11}",
        "volume", "side", "calibration", "held-out", "validation"
    );
    for volume in &job.volumes {
        let count = |role: Role| {
            plan.points
                .iter()
                .filter(|p| p.region == volume.name && p.role == role)
                .count()
        };
        let validation = plan
            .validation
            .iter()
            .find(|v| v.region == volume.name)
            .map_or(0, |v| v.targets.len());
        println!(
            "{:<16} {:>6.0} {:>12} {:>9} {:>11}",
            volume.name,
            volume.side,
            count(Role::Calibration),
            count(Role::HeldOut),
            validation
        );
    }
    println!(
        "all {} points reachable within the joint limits",
        plan.points.len()
    );
    if let Some(iso) = crate::pipeline::iso9283::plan(job, &model)? {
        println!(
            "ISO 9283: P1–P5 on plane {} of the {:.0} mm cube, reachable; {} cycles uncompensated and {} compensated ({} measurements)",
            iso.plane,
            iso.cube.side,
            iso.cycles,
            iso.cycles,
            2 * iso.cycles * iso.targets.len()
        );
    }
    // Controller joints, as a measurement file would give them.
    let cal: Vec<Vec<f64>> = plan
        .points
        .iter()
        .filter(|p| p.role == Role::Calibration)
        .map(|p| model.mapping().to_controller(&p.joints))
        .collect();
    // The rank at the identification's own guard, as `identify` and `analyze` report it.
    let ratio = job.identification.min_singular_ratio;
    let assumed = Assumed {
        noise_mm: noise_mm(job),
        length_mm: job.plan.prior_mm,
        angle_deg: job.plan.prior_deg,
    };
    let position = analyze_poses(&model, &cal, true, ratio, assumed);
    let id = &position.identifiability;
    println!(
        "identifiability (position only, all calibration points): rank {} of {}, condition number {:.3e}",
        id.rank, id.parameters, id.condition_number
    );
    // A 6-DoF device (a tracker's probe) also measures orientation: more directions.
    let with_orientation = analyze_poses(&model, &cal, false, ratio, assumed);
    println!(
        "identifiability (with orientation, a 6-DoF device): rank {} of {}",
        with_orientation.identifiability.rank, with_orientation.identifiability.parameters
    );
    if id.rank < id.parameters {
        println!(
            "warning: {} of {} parameter directions are not identifiable from this plan",
            id.parameters - id.rank,
            id.parameters
        );
        for group in &id.groups {
            println!("warning: cannot be told apart: {}", group.join(", "));
        }
    }
    println!("{}", job.identification_options(1.0)?.selection.statement());
    println!(
        "the guard lets identification fit {} of {} ([identification] min_singular_ratio = {ratio:e}){}",
        position.fitted_rank,
        id.parameters,
        if position.not_fitted.is_empty() {
            String::new()
        } else {
            format!("; never fitted: {}", position.not_fitted.join(", "))
        }
    );
    if !position.weak.is_empty() {
        let weak: Vec<String> = position
            .weak
            .iter()
            .map(|w| format!("{} ± {:.3} {}", w.name, w.std_error, w.unit))
            .collect();
        println!(
            "warning: weakly determined from all calibration points at {} mm noise (errors of {} mm / {}°): {}",
            assumed.noise_mm,
            assumed.length_mm,
            assumed.angle_deg,
            weak.join(", ")
        );
    }
    predicted_accuracy(job, &model, &plan);
    if !plan.designs.is_empty() {
        println!(
            "\n{:<16} {:>10} {:>5} {:>9} {:>12} {:>12} {:>12}",
            "orientations", "candidates", "dim", "criterion", "chosen", "fixed", "random"
        );
        let show = |v: f64| {
            if v.is_finite() {
                format!("{v:.3}")
            } else {
                "singular".to_string()
            }
        };
        for d in &plan.designs {
            println!(
                "{:<16} {:>10} {:>5} {:>9} {:>12} {:>12} {:>12}",
                d.region,
                d.candidates,
                d.dimension,
                d.criterion.as_str(),
                show(d.chosen),
                d.nominal.map_or("-".to_string(), show),
                show(d.random)
            );
        }
        println!(
            "(criterion on the column-scaled position Jacobian over the pool's identifiable \
             directions: the chosen orientations, the nominal orientation at every point, a \
             random feasible orientation per point; larger is better)"
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Per volume: the predicted error of the calibrated model at the plan's evaluation poses and
/// what the unidentified directions can still cause there; a warning names the regions off.
fn predicted_accuracy(job: &Job, model: &robcal_sdk::model::RobotModelFile, plan: &Plan) {
    let chain = model.chain();
    let noise = noise_mm(job);
    let prior = prior_magnitudes(chain, job.plan.prior_mm, job.plan.prior_deg);
    println!(
        "\npredicted accuracy (noise {noise} mm; directions left out at {} mm / {}°; a direction is fitted when the noise determines it better than that):",
        job.plan.prior_mm, job.plan.prior_deg
    );
    println!(
        "{:<16} {:>6} {:>22} {:>26}",
        "volume", "fitted", "from noise mean/max", "unidentified mean/max"
    );
    let mut off = Vec::new();
    for volume in &job.volumes {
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
        let p = predict(
            chain,
            &calibration,
            &evaluation,
            noise,
            &prior,
            job.identification.min_singular_ratio,
        );
        println!(
            "{:<16} {:>6} {:>22} {:>26}",
            volume.name,
            format!("{}/{}", p.rank, p.parameters),
            format!("{:.3} / {:.3} mm", p.noise_mean_mm, p.noise_max_mm),
            format!(
                "{:.3} / {:.3} mm",
                p.unidentified_mean_mm, p.unidentified_max_mm
            )
        );
        if p.unidentified_mean_mm > UNIDENTIFIED_WARNING_MM {
            off.push((volume.name.clone(), p));
        }
    }
    for (name, p) in off {
        println!(
            "warning: region `{name}` will be off: {} unidentified directions can still cause \
             {:.2} mm mean, {:.2} mm at worst, at the held-out and validation poses (for errors \
             of {} mm / {}°), though its own points will fit",
            p.parameters - p.rank,
            p.unidentified_mean_mm,
            p.unidentified_max_mm,
            job.plan.prior_mm,
            job.plan.prior_deg
        );
    }
}

/// 3-D RMS measurement noise when neither the plan nor the device states one (mm): the
/// ROMER arm's accuracy.
const DEFAULT_NOISE_MM: f64 = 0.087;

/// The measurement noise the plan is judged by (mm, 3-D RMS): `[plan] noise_mm`, else the
/// device's `noise_mm` / `sigma_mm` setting, else [`DEFAULT_NOISE_MM`].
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

/// Mean error from unidentified directions above which a region is named as off (mm).
const UNIDENTIFIED_WARNING_MM: f64 = 0.05;
