//! `robcal plan JOB --output plan.csv`: the job's planned points as a file, without moving.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::components::ComponentSource;
use crate::io::plan_file::write_plan;
use crate::job::Job;
use crate::pipeline::load_model;
use crate::plan::make_plan;

/// Arguments of `robcal plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// The job file (TOML).
    pub job: PathBuf,
    /// The plan file to write (CSV: region, role, joints, TCP pose).
    #[arg(long, short)]
    pub output: PathBuf,
}

/// Runs `robcal plan`: the plan `robcal run` executes, written as CSV.
pub fn run(
    args: &PlanArgs,
    job: &Job,
    components: &dyn ComponentSource,
) -> anyhow::Result<ExitCode> {
    let model = load_model(job, components)?;
    let plan = make_plan(job, &model)?;
    write_plan(&args.output, &model, &plan)?;
    let validation: usize = plan.validation.iter().map(|v| v.targets.len()).sum();
    println!(
        "{} points ({} calibration and held-out, {validation} validation) written to {}",
        plan.points.len() + validation,
        plan.points.len(),
        args.output.display()
    );
    // The design scores the directions identification can fit: the same guard, the same rule.
    println!(
        "orientations chosen on the directions the numerical guard keeps; {}",
        job.identification_options(1.0)?.selection.statement()
    );
    Ok(ExitCode::SUCCESS)
}
