//! `robcal run JOB`: the whole calibration experiment from a job file.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::components::ComponentSource;
use crate::io::journal::JournalEntry;
use crate::job::Job;
use crate::pipeline::{Observer, RunOptions, Silent, Stage, run_job_observed};

/// Arguments of `robcal run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The job file (TOML).
    pub job: PathBuf,
    /// Continue an interrupted run from its journal, without repeating a point.
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Start over even if the output folder holds a run of this job (its journal is removed).
    /// Without it, a finished run of the same plan is re-analysed from its journal.
    #[arg(long)]
    pub force: bool,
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
        force: args.force,
        output: args.output.clone(),
        trace_serial: args.trace_serial.clone(),
    };
    let show = !args.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let outcome = if show {
        run_job_observed(job, components, &options, &mut ProgressBar::default())?
    } else {
        run_job_observed(job, components, &options, &mut Silent)?
    };
    if outcome.reanalysed {
        println!(
            "{} holds a finished run of this plan: re-analysed from its journal without moving the robot (--force starts over)",
            outcome.output.display()
        );
    }
    println!("{}", job.job.name);
    print!("{}", outcome.report.region_table());
    println!("{}", outcome.report.calibration.selection.statement());
    println!("outputs in {}", outcome.output.display());
    Ok(ExitCode::SUCCESS)
}

/// The terminal's progress bar: one bar per stage that moves the robot.
#[derive(Default)]
struct ProgressBar {
    bar: Option<indicatif::ProgressBar>,
}

impl Observer for ProgressBar {
    fn stage_started(&mut self, stage: Stage, points: usize) {
        if points == 0 {
            return;
        }
        let bar = indicatif::ProgressBar::new(points as u64);
        if let Ok(style) =
            indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} points")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message(stage.as_str());
        self.bar = Some(bar);
    }

    fn point_acquired(&mut self, _entry: &JournalEntry, _resumed: bool) {
        if let Some(bar) = &self.bar {
            bar.inc(1);
        }
    }

    fn stage_finished(&mut self, _stage: Stage) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}
