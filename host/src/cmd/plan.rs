//! `robcal plan JOB --output plan.csv`: the job's planned points as a file, without moving.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::components::ComponentSource;
use crate::job::Job;
use crate::pipeline::write_plan_file;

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
    let counts = write_plan_file(job, components, &args.output)?;
    println!(
        "{} points ({} calibration and held-out, {} validation) written to {}",
        counts.points + counts.validation,
        counts.points,
        counts.validation,
        args.output.display()
    );
    // The design scores the directions identification can fit: the same guard, the same rule.
    println!(
        "orientations chosen on the directions the numerical guard keeps; {}",
        crate::pipeline::settings::identification_options(job, 1.0)?
            .selection
            .statement()
    );
    Ok(ExitCode::SUCCESS)
}
