//! `robcal run JOB`: the whole calibration experiment from a job file.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use crate::components::ComponentSource;
use crate::io::journal::JournalEntry;
use crate::job::Job;
use crate::pipeline::{Observer, RunOptions, Silent, Stage, StageTimer, run_job_observed};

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
    /// Print the wall time of each stage (ms) on standard error at the end.
    #[arg(long)]
    pub timings: bool,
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
    let (mut bar, mut silent) = (ProgressBar::default(), Silent);
    let mut timer = StageTimer::new(if show { &mut bar } else { &mut silent });
    let pipeline_started = Instant::now();
    let outcome = run_job_observed(job, components, &options, &mut timer)?;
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
    if args.timings {
        eprint!("{}", timings(timer.times(), pipeline_started));
    }
    Ok(ExitCode::SUCCESS)
}

/// The stage timings as a table (ms): before the pipeline (since the command started: the job
/// file, the plugin search), each stage, and the total.
fn timings(stages: &[(Stage, Duration)], pipeline_started: Instant) -> String {
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let mut out = format!("{:<24}{:>12}\n", "stage", "wall (ms)");
    let before = pipeline_started.saturating_duration_since(super::started());
    out.push_str(&format!(
        "{:<24}{:>12.3}\n",
        "job file, plugin search",
        ms(before)
    ));
    for (stage, time) in stages {
        out.push_str(&format!("{:<24}{:>12.3}\n", stage.as_str(), ms(*time)));
    }
    out.push_str(&format!(
        "{:<24}{:>12.3}\n",
        "total",
        ms(super::started().elapsed())
    ));
    out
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
