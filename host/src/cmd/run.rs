//! `robcal run JOB`: the whole calibration experiment from a job file.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::components::ComponentSource;
use crate::job::Job;
use crate::run::{RunOptions, run_job};

/// Arguments of `robcal run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The job file (TOML).
    pub job: PathBuf,
    /// Continue an interrupted run from its journal, without repeating a point.
    #[arg(long)]
    pub resume: bool,
    /// Output folder (default: the job's `output`).
    #[arg(long)]
    pub output: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Record the raw bytes of the serial sessions: the controller's to FILE, the device's
    /// to FILE with `.device` before the extension.
    #[arg(long, value_name = "FILE")]
    pub trace_serial: Option<PathBuf>,
}

/// Runs `robcal run`.
pub fn run(
    args: &RunArgs,
    job: &Job,
    components: &dyn ComponentSource,
) -> anyhow::Result<ExitCode> {
    let options = RunOptions {
        resume: args.resume,
        progress: !args.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr()),
        output: args.output.clone(),
        trace_serial: args.trace_serial.clone(),
    };
    let outcome = run_job(job, components, &options)?;
    println!("{}", job.job.name);
    print!("{}", outcome.report.region_table());
    println!("outputs in {}", outcome.output.display());
    Ok(ExitCode::SUCCESS)
}
