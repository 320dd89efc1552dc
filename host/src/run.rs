//! `robcal run`: plan → acquire → identify → evaluate → compensate → report.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use nalgebra::{Isometry3, Point3};
use robcal_sdk::kinematics::{Chain, fixed_xyz_from_rotation, rotation_from_fixed_xyz};
use robcal_sdk::model::RobotModelFile;
use robcal_sdk::{CompensationRequest, MeasurementDevice, RobotController};
use sha2::{Digest, Sha256};

use crate::components::ComponentSource;
use crate::identify::{
    CalibrationOptions, ErrorStats, Observation, calibrate, position_errors, seed_base,
};
use crate::job::Job;
use crate::journal::{Journal, JournalEntry, JournalHeader, now};
use crate::measurements::{MeasuredPoint, MeasurementSet};
use crate::plan::{Plan, Role, make_plan};
use crate::report::{
    CalibrationSummary, JobInfo, PointError, RegionResult, Report, ValidationResult,
};
use crate::serial_trace::{trace_files, with_trace};
use crate::simulator::Simulators;
use crate::units::{joints_from_file, joints_to_file};

/// How to run a job.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Continue an interrupted run from its journal.
    pub resume: bool,
    /// Show a progress bar on the terminal.
    pub progress: bool,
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
}

/// Largest joint difference accepted between a target and what the controller then reports
/// (rad / mm): beyond it the robot did not get there and the point must not be recorded.
const ARRIVAL_TOLERANCE: f64 = 0.02;

/// The robot cell during acquisition: controller, device, model and journal.
struct Cell<'a> {
    controller: Box<dyn RobotController>,
    device: Box<dyn MeasurementDevice>,
    model: &'a RobotModelFile,
    journal: Journal,
}

impl Cell<'_> {
    /// Moves to model joints `target`, reads the controller and the device, and journals the
    /// point before returning (so it is on disk before the robot moves again).
    fn acquire(
        &mut self,
        index: usize,
        region: &str,
        role: &str,
        target: &[f64],
    ) -> anyhow::Result<JournalEntry> {
        if let Some(entry) = self.journal.find(role, index) {
            return Ok(entry.clone());
        }
        let chain = self.model.chain();
        check_limits(chain, target)?;
        let mapping = self.model.mapping();
        let command = mapping.to_controller(target);
        self.controller.move_joints(&command).map_err(|e| {
            anyhow::anyhow!("controller: move to {role} point {index} ({region}) failed: {e}")
        })?;
        let reported = self
            .controller
            .joints()
            .map_err(|e| anyhow::anyhow!("controller: reading joints failed: {e}"))?;
        if reported.len() != command.len() || reported.iter().any(|v| !v.is_finite()) {
            bail!(
                "controller reported {} joint values {reported:?}; expected {} finite values",
                reported.len(),
                command.len()
            );
        }
        let worst = reported
            .iter()
            .zip(&command)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if worst > ARRIVAL_TOLERANCE {
            bail!(
                "controller reports joints {reported:?} after the move to {command:?}: the robot did not reach {role} point {index} ({region})"
            );
        }
        let tcp = self
            .controller
            .tcp()
            .ok()
            .map(|t| t.translation.vector.into());
        let m = self.device.measure().map_err(|e| {
            anyhow::anyhow!("device: measuring {role} point {index} ({region}) failed: {e}")
        })?;
        if !m.position.coords.iter().all(|v| v.is_finite()) {
            bail!(
                "device returned a non-finite position {:?} at {role} point {index}",
                m.position
            );
        }
        let kinds = chain.joint_kinds();
        let entry = JournalEntry {
            index,
            region: region.to_string(),
            role: role.to_string(),
            joints: joints_to_file(&reported, &kinds),
            controller_tcp: tcp,
            measured: m.position.coords.into(),
            orientation: m
                .orientation
                .map(|q| fixed_xyz_from_rotation(&q).map(f64::to_degrees)),
            time: now(),
        };
        self.journal.append(entry.clone())?;
        Ok(entry)
    }
}

/// Refuses a joint target outside the model's limits: nothing is commanded beyond them.
pub fn check_limits(chain: &Chain, target: &[f64]) -> anyhow::Result<()> {
    let limits = chain.joint_limits();
    if target.len() != limits.len() {
        bail!(
            "joint target has {} values; the robot has {} joints",
            target.len(),
            limits.len()
        );
    }
    for (i, (v, (lo, hi))) in target.iter().zip(&limits).enumerate() {
        if !(v.is_finite() && *v >= *lo && *v <= *hi) {
            bail!(
                "joint target q{} = {v} is outside its limits [{lo}, {hi}] (rad / mm): refusing to move",
                i + 1
            );
        }
    }
    Ok(())
}

/// SHA-256 over the plan's roles, regions and joint targets, for the journal header.
fn plan_hash(plan: &Plan) -> String {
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
    format!("{:x}", h.finalize())
}

/// Builds the model from the job's robot-model component.
pub fn load_model(job: &Job, components: &dyn ComponentSource) -> anyhow::Result<RobotModelFile> {
    let ctx = job.path.display().to_string();
    let component = components.create::<dyn robcal_sdk::RobotModel>(
        &job.robot.plugin,
        &job.robot.settings_text(),
        &ctx,
    )?;
    let text = component
        .description()
        .map_err(|e| anyhow::anyhow!("robot model `{}`: {e}", job.robot.plugin))?;
    RobotModelFile::from_toml(&text, &format!("robot model `{}`", job.robot.plugin))
        .map_err(|e| anyhow::anyhow!("{e}"))
}

fn observation(model: &RobotModelFile, e: &JournalEntry) -> Observation {
    let kinds = model.chain().joint_kinds();
    let joints = model
        .mapping()
        .to_model(&joints_from_file(&e.joints, &kinds));
    Observation {
        joints,
        position: Point3::from(e.measured),
        orientation: e.orientation.map(|[a, b, c]| {
            rotation_from_fixed_xyz(a.to_radians(), b.to_radians(), c.to_radians())
        }),
    }
}

/// Runs a job end to end and writes its outputs.
pub fn run_job(
    job: &Job,
    components: &dyn ComponentSource,
    options: &RunOptions,
) -> anyhow::Result<RunOutcome> {
    let ctx = job.path.display().to_string();
    let model = load_model(job, components)?;
    let plan = make_plan(job, &model)?;
    let output = options
        .output
        .clone()
        .unwrap_or_else(|| job.job.output.clone());
    std::fs::create_dir_all(&output)
        .with_context(|| format!("cannot create output folder {}", output.display()))?;
    let header = JournalHeader {
        robcal_journal: 1,
        job: job.job.name.clone(),
        plan: plan_hash(&plan),
    };
    let journal_path = output.join("journal.jsonl");
    let journal = if options.resume {
        Journal::resume(&journal_path, &header)?
    } else {
        Journal::create(&journal_path, &header)?
    };
    // Serial simulators first: their pseudo-terminal paths go into the link settings.
    let simulators = Simulators::start(job.simulator.as_ref(), components, &ctx)?;
    let controller_settings = simulators.substitute(&job.controller.settings, "[controller]")?;
    let device_settings = simulators.substitute(&job.device.settings, "[device]")?;
    let (controller_trace, device_trace) = match &options.trace_serial {
        Some(file) => trace_files(file, &controller_settings, &device_settings)?,
        None => (None, None),
    };
    let controller_settings = with_trace(controller_settings, controller_trace.as_deref());
    let device_settings = with_trace(device_settings, device_trace.as_deref());
    let controller = components.create::<dyn robcal_sdk::RobotController>(
        &job.controller.plugin,
        &toml::to_string(&controller_settings)?,
        &ctx,
    )?;
    let device = components.create::<dyn robcal_sdk::MeasurementDevice>(
        &job.device.plugin,
        &toml::to_string(&device_settings)?,
        &ctx,
    )?;
    let mut cell = Cell {
        controller,
        device,
        model: &model,
        journal,
    };

    // Acquisition.
    let bar = progress_bar(options.progress, plan.points.len() as u64, "acquiring");
    for p in &plan.points {
        cell.acquire(p.index, &p.region, p.role.as_str(), &p.joints)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    let entries: Vec<JournalEntry> = plan
        .points
        .iter()
        .map(|p| {
            cell.journal
                .find(p.role.as_str(), p.index)
                .cloned()
                .expect("acquired above")
        })
        .collect();
    let by_role = |role: Role| -> Vec<JournalEntry> {
        plan.points
            .iter()
            .zip(&entries)
            .filter(|(p, _)| p.role == role)
            .map(|(_, e)| e.clone())
            .collect()
    };
    write_measurements(
        &output.join("measurements.csv"),
        &by_role(Role::Calibration),
    )?;
    write_measurements(&output.join("held-out.csv"), &by_role(Role::HeldOut))?;

    // Identification and evaluation per region, then over all calibration points.
    let mut solver = components.create::<dyn robcal_sdk::Solver>(
        &job.solver.plugin,
        &job.solver.settings_text(),
        &ctx,
    )?;
    let controller_model = match &job.controller_model {
        Some(section) => Some(controller_model_step(
            &model,
            section,
            &by_role(Role::Calibration),
            solver.as_mut(),
            &output,
        )?),
        None => None,
    };
    let calib_options = CalibrationOptions {
        orientation_weight: job.plan.orientation_weight,
        seed_base: true,
    };
    let chain = model.chain();
    let all: Vec<Observation> = plan
        .points
        .iter()
        .zip(&entries)
        .filter(|(p, _)| p.role == Role::Calibration)
        .map(|(_, e)| observation(&model, e))
        .collect();
    // "Before calibration": the nominal model with only its base placement fitted, once for
    // the whole cell (rigid registration on every calibration point) — the base cannot be
    // measured, and an offline program would place the robot once, not once per region.
    let zeros = vec![0.0; chain.error_parameters().len()];
    let reference = seed_base(chain, &all, &zeros).unwrap_or_else(|| zeros.clone());
    let mut regions = Vec::new();
    let mut region_models = Vec::new();
    for volume in &job.volumes {
        let select = |role: Role| -> Vec<Observation> {
            plan.points
                .iter()
                .zip(&entries)
                .filter(|(p, _)| p.region == volume.name && p.role == role)
                .map(|(_, e)| observation(&model, e))
                .collect()
        };
        let (cal, held) = (select(Role::Calibration), select(Role::HeldOut));
        let result = calibrate(&model, &cal, solver.as_mut(), &calib_options)
            .with_context(|| format!("identification of region `{}`", volume.name))?;
        let eval_on = if held.is_empty() { &cal } else { &held };
        let before_errors_mm = position_errors(chain, &reference, eval_on);
        let after_errors_mm = position_errors(chain, &result.delta, eval_on);
        regions.push(RegionResult {
            name: volume.name.clone(),
            side_mm: volume.side,
            calibration_points: cal.len(),
            evaluation_points: eval_on.len(),
            before: ErrorStats::of(&before_errors_mm),
            after: ErrorStats::of(&after_errors_mm),
            iterations: result.solution.iterations,
            stop: result.solution.stop.as_str().to_string(),
            rank: result.identifiability.rank,
            points: PointError::of(chain, &reference, &result.delta, eval_on),
            before_errors_mm,
            after_errors_mm,
        });
        region_models.push(model.with_delta(&result.delta));
    }
    let overall = calibrate(&model, &all, solver.as_mut(), &calib_options)
        .context("identification over all regions")?;
    let calibrated = model.with_delta(&overall.delta);
    write_text(&output.join("calibrated.toml"), &calibrated.to_toml())?;
    for (volume, m) in job.volumes.iter().zip(&region_models) {
        write_text(
            &output.join(format!("calibrated-{}.toml", volume.name)),
            &m.to_toml(),
        )?;
    }

    // Validation: targets sent uncompensated and compensated, and measured.
    let mut validation = Vec::new();
    if let (Some(section), Some(comp)) = (&job.validation, &job.compensator) {
        let mut linear = components.create::<dyn robcal_sdk::Compensator>(
            &comp.plugin,
            &with_key(&comp.settings, "iterate", false),
            &ctx,
        )?;
        let mut iterated = if section.iterate {
            Some(components.create::<dyn robcal_sdk::Compensator>(
                &comp.plugin,
                &with_key(&comp.settings, "iterate", true),
                &ctx,
            )?)
        } else {
            None
        };
        let mut index = 0;
        for (targets, region_model) in plan.validation.iter().zip(&region_models) {
            // The offline program's targets, placed in the measuring frame with the reference
            // base: sent as they are (nominal IK), the robot misses them by the "before" error.
            let to_measuring = base_of(&model, &reference) * base_of(&model, &[]).inverse();
            let desired: Vec<Isometry3<f64>> =
                targets.targets.iter().map(|t| to_measuring * t).collect();
            let seed = plan
                .points
                .iter()
                .find(|p| p.region == targets.region)
                .map(|p| p.joints.clone())
                .unwrap_or_default();
            let request = CompensationRequest {
                nominal: model.to_toml(),
                calibrated: region_model.to_toml(),
                targets: desired.clone(),
                seed: seed.clone(),
                controller_frame: Some(to_measuring),
            };
            let measure = |cell: &mut Cell<'_>,
                           role: &str,
                           joints: &[Vec<f64>]|
             -> anyhow::Result<Vec<f64>> {
                let mut errors = Vec::new();
                for (k, q) in joints.iter().enumerate() {
                    let e = cell.acquire(index + k, &targets.region, role, q)?;
                    errors.push(
                        (Point3::from(e.measured) - Point3::from(desired[k].translation.vector))
                            .norm(),
                    );
                }
                Ok(errors)
            };
            let nominal_joints = nominal_ik(&model, &targets.targets, &seed)?;
            let nominal = measure(&mut cell, "validation-nominal", &nominal_joints)?;
            let (comp_joints, comp_predicted) =
                compensated_joints(linear.as_mut(), &request, &targets.region)?;
            let compensated = measure(&mut cell, "validation-compensated", &comp_joints)?;
            let (iter_stats, iter_predicted) = match iterated.as_mut() {
                Some(c) => {
                    let (j, predicted) = compensated_joints(c.as_mut(), &request, &targets.region)?;
                    let measured = measure(&mut cell, "validation-iterated", &j)?;
                    (
                        Some(ErrorStats::of(&measured)),
                        Some(ErrorStats::of(&predicted)),
                    )
                }
                None => (None, None),
            };
            index += targets.targets.len();
            validation.push(ValidationResult {
                region: targets.region.clone(),
                targets: targets.targets.len(),
                uncompensated: ErrorStats::of(&nominal),
                compensated: ErrorStats::of(&compensated),
                iterated: iter_stats,
                compensated_predicted: ErrorStats::of(&comp_predicted),
                iterated_predicted: iter_predicted,
            });
        }
    }

    let report = Report {
        job: JobInfo::new(job, &model, components)?,
        regions,
        calibration: CalibrationSummary::from(&overall),
        validation,
        controller_model,
    };
    write_text(
        &output.join("report.json"),
        &serde_json::to_string_pretty(&report)?,
    )?;
    write_text(&output.join("regions.txt"), &report.region_table())?;
    // The same numbers as report.json, as a page to look at (html.rs).
    write_text(
        &output.join("report.html"),
        &crate::html::Page::from_report(&report).render(),
    )?;
    Ok(RunOutcome { report, output })
}

/// The controller's own model from the joints and TCP it reported at the calibration points
/// (Table 2); the updated nominal model goes to `controller-model.toml`.
fn controller_model_step(
    model: &RobotModelFile,
    section: &crate::job::ControllerModelSection,
    entries: &[JournalEntry],
    solver: &mut dyn robcal_sdk::Solver,
    output: &Path,
) -> anyhow::Result<crate::report::ControllerModelResult> {
    use crate::cmd::controller_model::{TABLE2_PARAMETERS, identify_controller_model};
    let kinds = model.chain().joint_kinds();
    let observations = entries
        .iter()
        .map(|e| {
            let tcp = e.controller_tcp.ok_or_else(|| {
                anyhow::anyhow!(
                    "[controller_model]: the controller reported no TCP at point {}",
                    e.index
                )
            })?;
            Ok(Observation {
                joints: model
                    .mapping()
                    .to_model(&joints_from_file(&e.joints, &kinds)),
                position: Point3::from(tcp),
                orientation: None,
            })
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let params: Vec<String> = match &section.params {
        Some(p) => p.clone(),
        None => TABLE2_PARAMETERS.iter().map(|s| s.to_string()).collect(),
    };
    let (result, parameters) = identify_controller_model(model, &observations, &params, solver)
        .context("[controller_model]")?;
    let updated = model
        .with_identified(&params)
        .map_err(|e| anyhow::anyhow!("{e}"))?
        .with_delta(&result.delta)
        .with_identified(&model.parameter_names())
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let file = output.join("controller-model.toml");
    write_text(&file, &updated.to_toml())?;
    Ok(crate::report::ControllerModelResult {
        parameters,
        sigma: result.sigma,
        model_file: "controller-model.toml".to_string(),
    })
}

/// The base link's transform of a model at δ (the first link, which holds no joint).
fn base_of(model: &RobotModelFile, delta: &[f64]) -> Isometry3<f64> {
    let chain = model.chain();
    let base = Chain {
        links: chain.links.iter().take(1).cloned().collect(),
    };
    let d: Vec<f64> = if delta.is_empty() {
        vec![]
    } else {
        delta[..base.error_parameters().len()].to_vec()
    };
    base.forward(&[], &d)
}

fn nominal_ik(
    model: &RobotModelFile,
    targets: &[Isometry3<f64>],
    seed: &[f64],
) -> anyhow::Result<Vec<Vec<f64>>> {
    let options = robcal_sdk::kinematics::ik::IkOptions::default();
    let mut seed = seed.to_vec();
    targets
        .iter()
        .map(|t| {
            let q = robcal_sdk::kinematics::ik::inverse_kinematics(
                model.chain(),
                t,
                &seed,
                &[],
                &options,
            )
            .map_err(|e| anyhow::anyhow!("validation target not reachable: {e}"))?;
            seed = q.clone();
            Ok(q)
        })
        .collect()
}

fn compensated_joints(
    compensator: &mut dyn robcal_sdk::Compensator,
    request: &CompensationRequest,
    region: &str,
) -> anyhow::Result<(Vec<Vec<f64>>, Vec<f64>)> {
    let results = compensator
        .compensate(request)
        .map_err(|e| anyhow::anyhow!("compensator: {e}"))?;
    if results.len() != request.targets.len() {
        bail!(
            "compensator returned {} results for {} targets",
            results.len(),
            request.targets.len()
        );
    }
    let mut joints = Vec::with_capacity(results.len());
    let mut predicted = Vec::with_capacity(results.len());
    for (k, r) in results.into_iter().enumerate() {
        let c =
            r.map_err(|e| anyhow::anyhow!("region `{region}`, validation target {}: {e}", k + 1))?;
        joints.push(c.joints);
        predicted.push(c.predicted_residual);
    }
    Ok((joints, predicted))
}

/// The settings table with one boolean key set, as TOML text.
fn with_key(settings: &toml::Table, key: &str, value: bool) -> String {
    let mut t = settings.clone();
    t.insert(key.to_string(), toml::Value::Boolean(value));
    toml::to_string(&t).unwrap_or_default()
}

fn write_measurements(path: &Path, entries: &[JournalEntry]) -> anyhow::Result<()> {
    let set = MeasurementSet {
        points: entries
            .iter()
            .map(|e| MeasuredPoint {
                joints: e.joints.clone(),
                position: Point3::from(e.measured),
                region: Some(e.region.clone()),
                controller_tcp: e.controller_tcp.map(Point3::from),
                orientation: e.orientation.map(nalgebra::Vector3::from),
            })
            .collect(),
    };
    set.write(path)
}

/// Writes a whole file and syncs it.
pub fn write_text(path: &Path, text: &str) -> anyhow::Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

fn progress_bar(show: bool, len: u64, what: &str) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} points")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what.to_string());
    bar
}
