//! Stage 1, resolve: the job's robot model, its plan, the output folder and journal, the
//! simulators it asks for, and the components that will move and measure.

use std::path::PathBuf;

use anyhow::Context;
use robcal_sdk::model::RobotModelFile;
use robcal_sdk::{Compensator, MeasurementDevice, RobotController, RobotModel, Solver};
use sha2::{Digest, Sha256};

use super::RunOptions;
use super::acquire::Cell;
use super::settings::Settings;
use super::validate::Compensators;
use crate::components::ComponentSource;
use crate::io::journal::{Journal, JournalHeader};
use crate::io::plan_file::{PlanFileRow, write_plan};
use crate::job::Job;
use crate::plan::{Plan, make_plan};
use crate::report::JobInfo;
use crate::report::plan::PlanReport;
use crate::role::Role;
use crate::serial_trace::{trace_files, with_trace};
use crate::simulator::Simulators;

/// Everything a run needs, resolved from the job.
pub struct Resolved {
    /// The job's settings for the stages that follow.
    pub settings: Settings,
    /// The job and its inputs, for the report.
    pub job_info: JobInfo,
    /// The plan's orientation design and points, for the report.
    pub plan_report: PlanReport,
    /// The nominal robot model.
    pub model: RobotModelFile,
    /// The acquisition plan.
    pub plan: Plan,
    /// The output folder (created).
    pub output: PathBuf,
    /// The running simulators; they stop when this is dropped.
    pub simulators: Simulators,
    /// Controller, device and journal.
    pub cell: Cell,
    /// The solver.
    pub solver: Box<dyn Solver>,
    /// The compensators, when the job validates or runs `[iso9283]`.
    pub compensators: Option<Compensators>,
    /// The ISO 9283 test poses, when the job has `[iso9283]`.
    pub iso9283: Option<super::iso9283::Iso9283Plan>,
    /// The output folder held a finished run of this plan, re-analysed from its journal.
    pub finished: bool,
}

/// Builds the model from the job's robot-model component.
pub fn load_model(job: &Job, components: &dyn ComponentSource) -> anyhow::Result<RobotModelFile> {
    let ctx = job.path.display().to_string();
    let what = format!("robot model `{}`", job.robot.plugin);
    let component =
        components.create::<dyn RobotModel>(&job.robot.plugin, &job.robot.settings_text(), &ctx)?;
    let text = component.description().context(what.clone())?;
    Ok(RobotModelFile::from_toml(&text, &what)?)
}

/// How many rows a plan file got: planned points (calibration and held-out) and validation
/// targets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlanFileCounts {
    /// Calibration and held-out points.
    pub points: usize,
    /// Validation targets.
    pub validation: usize,
}

/// The rows of `plan`'s file: the planned points in plan order, then each region's
/// validation targets.
pub fn plan_file_rows(plan: &Plan) -> impl Iterator<Item = PlanFileRow<'_>> {
    let points = plan.points.iter().map(|p| PlanFileRow {
        region: &p.region,
        role: p.role,
        joints: &p.joints,
        target: &p.target,
    });
    let validation = plan.validation.iter().flat_map(|v| {
        v.joints.iter().zip(&v.targets).map(|(q, t)| PlanFileRow {
            region: &v.region,
            role: Role::ValidationNominal,
            joints: q,
            target: t,
        })
    });
    points.chain(validation)
}

/// Writes the plan `robcal run` executes as a plan file (`robcal plan`), without moving.
pub fn write_plan_file(
    job: &Job,
    components: &dyn ComponentSource,
    path: &std::path::Path,
) -> anyhow::Result<PlanFileCounts> {
    let model = load_model(job, components)?;
    let plan = make_plan(job, &model)?;
    write_plan(path, &model, plan_file_rows(&plan))?;
    Ok(PlanFileCounts {
        points: plan.points.len(),
        validation: plan.validation.iter().map(|v| v.targets.len()).sum(),
    })
}

/// Model, plan and journal first (nothing moves if the plan fails), then simulators, then the
/// components, whose settings may name a simulator's port.
pub fn resolve(
    job: &Job,
    components: &dyn ComponentSource,
    options: &RunOptions,
) -> anyhow::Result<Resolved> {
    let ctx = job.path.display().to_string();
    let model = load_model(job, components)?;
    let settings = Settings::resolve(job, &model)?;
    let plan = make_plan(job, &model)?;
    let iso9283 = super::iso9283::plan(job, &model)?;
    let output = options
        .output
        .clone()
        .unwrap_or_else(|| job.job.output.clone());
    std::fs::create_dir_all(&output)
        .with_context(|| format!("cannot create output folder {}", output.display()))?;
    let header = JournalHeader {
        robcal_journal: 1,
        job: job.job.name.clone(),
        plan: plan_hash(&plan, iso9283.as_ref()),
    };
    let journal_path = output.join("journal.jsonl");
    let (journal, finished) = open_journal(&journal_path, &header, &plan, options)?;
    super::acquire::check_journal(&journal, &plan, &model)?;
    let simulators = Simulators::start(job.simulator.as_ref(), components, &ctx)?;
    let controller_settings = simulators.substitute(&job.controller.settings, "[controller]")?;
    let device_settings = simulators.substitute(&job.device.settings, "[device]")?;
    let (controller_trace, device_trace) = match &options.trace_serial {
        Some(file) => trace_files(file, &controller_settings, &device_settings)?,
        None => (None, None),
    };
    let controller_settings = with_trace(controller_settings, controller_trace.as_deref());
    let device_settings = with_trace(device_settings, device_trace.as_deref());
    let controller = components.create::<dyn RobotController>(
        &job.controller.plugin,
        &toml::to_string(&controller_settings)?,
        &ctx,
    )?;
    let device = components.create::<dyn MeasurementDevice>(
        &job.device.plugin,
        &toml::to_string(&device_settings)?,
        &ctx,
    )?;
    let solver =
        components.create::<dyn Solver>(&job.solver.plugin, &job.solver.settings_text(), &ctx)?;
    let compensators = compensators(job, components)?;
    Ok(Resolved {
        job_info: JobInfo::new(job, &model, components)?,
        plan_report: PlanReport::new(job, &plan),
        settings,
        cell: Cell {
            controller,
            device,
            model: model.clone(),
            journal,
            expected: Default::default(),
        },
        model,
        plan,
        output,
        simulators,
        solver,
        compensators,
        iso9283,
        finished,
    })
}

/// The compensators, when the job validates (linearised, and iterated when it compares) or
/// runs `[iso9283]`.
fn compensators(
    job: &Job,
    components: &dyn ComponentSource,
) -> anyhow::Result<Option<Compensators>> {
    Ok(match (&job.validation, &job.compensator) {
        (section, Some(comp)) if section.is_some() || job.iso9283.is_some() => {
            let create = |iterate: bool| {
                components.create::<dyn Compensator>(
                    &comp.plugin,
                    &with_key(&comp.settings, "iterate", iterate),
                    &job.path.display().to_string(),
                )
            };
            let iterated = if section.as_ref().is_some_and(|s| s.iterate) {
                Some(create(true)?)
            } else {
                None
            };
            Some(Compensators {
                linear: create(false)?,
                iterated,
            })
        }
        _ => None,
    })
}

/// The run's journal: a new one, the one `--resume` continues, or, without either option, a
/// finished run's journal of the same plan (re-analysed; `finished` is then true). `--force`
/// starts over.
fn open_journal(
    path: &std::path::Path,
    header: &JournalHeader,
    plan: &Plan,
    options: &RunOptions,
) -> anyhow::Result<(Journal, bool)> {
    if options.resume {
        return Ok((Journal::resume(path, header)?, false));
    }
    let exists = path.exists() || path.is_symlink();
    if exists && options.force {
        if path.is_dir() {
            anyhow::bail!(
                "{}: is a folder, where the run's journal file should be; remove or rename it",
                path.display()
            );
        }
        std::fs::remove_file(path)
            .with_context(|| format!("--force: cannot remove {}", path.display()))?;
    } else if exists {
        let contents = Journal::read(path, header).with_context(|| {
            format!(
                "{} holds another run (continue it with --resume, or start over with --force)",
                path.display()
            )
        })?;
        let done = plan.points.iter().all(|p| {
            contents
                .entries
                .iter()
                .any(|e| e.index == p.index && e.role == p.role)
        });
        if !done {
            anyhow::bail!(
                "{}: an unfinished run of this plan ({} of {} points): continue it with --resume, or start over with --force",
                path.display(),
                contents.entries.len(),
                plan.points.len()
            );
        }
        return Ok((Journal::resume(path, header)?, true));
    }
    Ok((Journal::create(path, header)?, false))
}

/// SHA-256 over the plan's roles, regions and joint targets (and the ISO 9283 poses'), for
/// the journal header.
fn plan_hash(plan: &Plan, iso9283: Option<&super::iso9283::Iso9283Plan>) -> String {
    let mut h = Sha256::new();
    for p in &plan.points {
        h.update(format!(
            "{}|{}|{}|{:?}\n",
            p.index,
            p.region,
            p.role.as_str(),
            p.joints
        ));
    }
    for v in &plan.validation {
        for t in &v.targets {
            h.update(format!(
                "{}|{:?}\n",
                v.region,
                t.to_homogeneous().as_slice()
            ));
        }
    }
    // Only a job with the section adds lines, so other jobs' journals stay valid.
    if let Some(iso) = iso9283 {
        h.update(format!("iso9283|{}|{:?}\n", iso.cycles, iso.joints));
    }
    format!("{:x}", h.finalize())
}

/// The settings table with one boolean key set, as TOML text.
fn with_key(settings: &toml::Table, key: &str, value: bool) -> String {
    let mut t = settings.clone();
    t.insert(key.to_string(), toml::Value::Boolean(value));
    toml::to_string(&t).unwrap_or_default()
}
