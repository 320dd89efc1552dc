//! `robcal run`: a job as a pipeline of stages, one module each, in the order the data flows:
//!
//! 1. [`resolve`]: job → robot model, plan, journal, simulators, components, and the
//!    [`settings`] every later stage takes instead of the job;
//! 2. [`acquire`]: plan → journaled points (each on disk before the robot moves again);
//! 3. [`calibrate`]: points → per-region and overall calibrations (and the controller model);
//! 4. [`validate`]: validation targets sent uncompensated and compensated, and measured;
//! 5. [`iso9283`]: ISO 9283 pose accuracy and repeatability, uncompensated and compensated;
//! 6. [`outputs`]: measurement files, calibrated models, report.
//!
//! Progress goes to an [`Observer`]; nothing here prints.

pub mod acquire;
pub mod calibrate;
pub mod check;
pub mod expected;
pub mod iso9283;
pub mod observer;
pub mod outputs;
pub mod resolve;
pub mod settings;
pub mod validate;

use std::path::PathBuf;

pub use acquire::check_limits;
pub use observer::{Observer, Silent, Stage, StageTimer};
pub use resolve::{PlanFileCounts, load_model, write_plan_file};
pub use settings::{IdentificationSettings, Region, Settings};

use crate::components::ComponentSource;
use crate::job::Job;
use crate::report::{CalibrationSummary, Report};

/// How to run a job.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Continue an interrupted run from its journal.
    pub resume: bool,
    /// Start over: remove the output folder's journal first.
    pub force: bool,
    /// Output folder instead of the job's.
    pub output: Option<PathBuf>,
    /// Record the serial sessions' raw bytes here (`crate::serial_trace`).
    pub trace_serial: Option<PathBuf>,
}

/// What a run produced.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// The report (also written as `report.json`).
    pub report: Report,
    /// The output folder.
    pub output: PathBuf,
    /// The output folder held a finished run of the same plan, re-analysed from its journal
    /// without moving the robot.
    pub reanalysed: bool,
}

/// Runs a job end to end, silently, and writes its outputs.
pub fn run_job(
    job: &Job,
    components: &dyn ComponentSource,
    options: &RunOptions,
) -> anyhow::Result<RunOutcome> {
    run_job_observed(job, components, options, &mut Silent)
}

/// Runs a job end to end, telling `observer` what it does, and writes its outputs.
pub fn run_job_observed(
    job: &Job,
    components: &dyn ComponentSource,
    options: &RunOptions,
    observer: &mut dyn Observer,
) -> anyhow::Result<RunOutcome> {
    observer.stage_started(Stage::Resolve, 0);
    let mut r = resolve::resolve(job, components, options)?;
    observer.stage_finished(Stage::Resolve);
    let (model, plan) = (&r.model, &r.plan);

    observer.stage_started(Stage::Acquire, plan.points.len());
    let acquisition = acquire::acquire(&mut r.cell, plan, observer)?;
    outputs::write_measurement_files(&r.output, plan, &acquisition)?;
    observer.stage_finished(Stage::Acquire);

    observer.stage_started(Stage::Calibrate, 0);
    let calibrated =
        calibrate::calibrate_regions(&r.settings, plan, &acquisition, r.solver.as_mut(), observer)?;
    observer.stage_finished(Stage::Calibrate);

    let compensators = r.compensators.as_mut().filter(|_| r.settings.validate);
    let validation = validation_stage(
        &mut r.cell,
        model,
        plan,
        &calibrated,
        compensators,
        observer,
    )?;
    let iso9283 = match (&r.iso9283, &mut r.compensators) {
        (Some(iso), Some(compensators)) => {
            observer.stage_started(Stage::Iso9283, 2 * iso.cycles * iso.targets.len());
            let result = iso9283::run(
                &mut r.cell,
                model,
                iso,
                &calibrated,
                compensators.linear.as_mut(),
                observer,
            )?;
            observer.stage_finished(Stage::Iso9283);
            Some(result)
        }
        _ => None,
    };
    observer.stage_started(Stage::Write, 0);
    let report = Report {
        job: r.job_info,
        regions: calibrated.regions.clone(),
        calibration: CalibrationSummary::from(&calibrated.overall),
        validation,
        controller_model: outputs::controller_model_result(&calibrated),
        iso9283,
        plan: r.plan_report,
    };
    outputs::write_outputs(&r.output, &calibrated, &report)?;
    observer.stage_finished(Stage::Write);
    Ok(RunOutcome {
        report,
        output: r.output,
        reanalysed: r.finished,
    })
}

/// Stage 4, when the job validates: the validation targets sent uncompensated and
/// compensated, and measured.
fn validation_stage(
    cell: &mut acquire::Cell,
    model: &robcal_sdk::model::RobotModelFile,
    plan: &crate::plan::Plan,
    calibrated: &calibrate::Calibrated,
    compensators: Option<&mut validate::Compensators>,
    observer: &mut dyn Observer,
) -> anyhow::Result<Vec<crate::report::ValidationResult>> {
    let Some(compensators) = compensators else {
        return Ok(Vec::new());
    };
    let targets = plan
        .validation
        .iter()
        .map(|v| v.targets.len())
        .sum::<usize>();
    let sends = if compensators.iterated.is_some() {
        3
    } else {
        2
    };
    observer.stage_started(Stage::Validate, sends * targets);
    let results = validate::validate(cell, model, plan, calibrated, compensators, observer)?;
    observer.stage_finished(Stage::Validate);
    Ok(results)
}
