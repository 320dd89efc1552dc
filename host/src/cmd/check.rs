//! `robcal check JOB`: validate a job and print its plan, without moving anything.

use std::path::PathBuf;
use std::process::ExitCode;

use robcal_sdk::kinematics::identifiability::analyze;

use crate::components::ComponentSource;
use crate::identification::analysis::stacked_jacobian;
use crate::job::Job;
use crate::pipeline::load_model;
use crate::plan::{Role, make_plan};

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
    let chain = model.chain();
    let names: Vec<String> = chain
        .error_parameters()
        .iter()
        .map(|p| p.name.clone())
        .collect();
    let cal: Vec<Vec<f64>> = plan
        .points
        .iter()
        .filter(|p| p.role == Role::Calibration)
        .map(|p| p.joints.clone())
        .collect();
    let jacobian = stacked_jacobian(chain, &cal, 3);
    let id = analyze(&jacobian, &names);
    println!(
        "identifiability (position only, all calibration points): rank {} of {}, condition number {:.3e}",
        id.rank, id.parameters, id.condition_number
    );
    // A 6-DoF device (a tracker's probe) also measures orientation: more directions.
    let with_orientation = analyze(&stacked_jacobian(chain, &cal, 6), &names);
    println!(
        "identifiability (with orientation, a 6-DoF device): rank {} of {}",
        with_orientation.rank, with_orientation.parameters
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
    let ratio = job.identification.min_singular_ratio;
    let (kept, not_fitted) = robcal_sdk::kinematics::identifiability::minimal_set_with_tolerance(
        &jacobian, &names, ratio,
    );
    println!(
        "identification would fit {} of {} without priors ([identification] min_singular_ratio = {ratio:e}){}",
        kept.len(),
        names.len(),
        if not_fitted.is_empty() {
            String::new()
        } else {
            format!("; not fitted: {}", not_fitted.join(", "))
        }
    );
    Ok(ExitCode::SUCCESS)
}
