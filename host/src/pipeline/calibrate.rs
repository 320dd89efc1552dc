//! Stage 3, calibrate: the controller's own model when the job asks for it, then each region
//! on its own calibration points (evaluated on its held-out points), then all regions together.

use anyhow::Context;
use nalgebra::Isometry3;
use robcal_sdk::Solver;
use robcal_sdk::model::{ControllerFrame, RobotModelFile};

use super::acquire::Acquisition;
use super::observer::Observer;
use super::settings::{IdentificationSettings, Region, Settings};
use crate::identification::controller_model::{controller_observation, controller_parameters};
use crate::identification::{
    Calibration, ControllerModel, ErrorStats, Observation, SelectMode, calibrate_by_held_out,
    calibrate_gated, fitted_range, identify_controller_model_with, position_errors,
    registered_controller_frame, seed_base,
};
use crate::plan::{HeldOutSet, Plan};
use crate::report::{HeldOutResult, PointError, RegionResult};
use crate::role::Role;

/// What the calibration stage produced.
#[derive(Debug, Clone)]
pub struct Calibrated {
    /// δ of the "before" reference: the nominal model with only its base placement fitted,
    /// once for the whole cell.
    pub reference: Vec<f64>,
    /// Per region, in job order.
    pub regions: Vec<RegionResult>,
    /// Per region, its calibrated model.
    pub region_models: Vec<RobotModelFile>,
    /// The calibration over every region's calibration points.
    pub overall: Calibration,
    /// The model calibrated on every region.
    pub calibrated: RobotModelFile,
    /// The controller-model step, when the job has one.
    pub controller_model: Option<ControllerModel>,
    /// measuring ← controller: the nominal base registered to every calibration point, the
    /// frame the validation targets are placed in and the calibrated models carry.
    pub controller_frame: Isometry3<f64>,
}

/// Calibrates every region and the whole cell.
pub fn calibrate_regions(
    settings: &Settings,
    plan: &Plan,
    acquisition: &Acquisition,
    solver: &mut dyn Solver,
    observer: &mut dyn Observer,
) -> anyhow::Result<Calibrated> {
    let identification = &settings.identification;
    // Orientation residuals: the job's weight, else the devices' stated σ (position over
    // orientation), else the default.
    let options = identification.options(acquisition.orientation_weight(plan));
    // The job's payload and the compliances it tries (the held-out gate keeps or drops them).
    let model = &identification.model;
    let controller_model = match &identification.controller_model {
        Some(params) => Some(controller_model_step(
            model,
            params.as_deref(),
            plan,
            acquisition,
            solver,
            &options,
        )?),
        None => None,
    };
    let chain = model.chain();
    let all = acquisition.observations(model, plan, Role::Calibration, None);
    // "Before calibration": the nominal model with only its base placement fitted, once for
    // the whole cell (rigid registration on every calibration point) — the base cannot be
    // measured, and an offline program would place the robot once, not once per region.
    let zeros = vec![0.0; chain.error_parameters().len()];
    let reference = seed_base(chain, &all, &zeros).unwrap_or_else(|| zeros.clone());
    let controller_frame = registered_controller_frame(model, &all);
    let position_only = all.iter().all(|o| o.orientation.is_none());
    let mut regions = Vec::new();
    let mut region_models = Vec::new();
    for volume in &settings.regions {
        let name = Some(volume.name.as_str());
        let cal = acquisition.observations(model, plan, Role::Calibration, name);
        let held = held_out(acquisition, model, plan, &volume.name, HeldOutSet::Spread);
        let (result, fitted) = calibrate_one(identification, model, &cal, solver, &options)
            .with_context(|| format!("identification of region `{}`", volume.name))?;
        let region = region_result(
            volume,
            &cal,
            &held,
            &result,
            &reference,
            acquisition,
            model,
            plan,
        );
        observer.region_calibrated(&region);
        regions.push(region);
        region_models.push(calibrated_model(
            model,
            &fitted,
            &result.delta,
            &cal,
            &controller_frame,
            position_only,
        )?);
    }
    let (overall, fitted) = calibrate_one(identification, model, &all, solver, &options)
        .context("identification over all regions")?;
    Ok(Calibrated {
        reference,
        regions,
        region_models,
        calibrated: calibrated_model(
            model,
            &fitted,
            &overall.delta,
            &all,
            &controller_frame,
            position_only,
        )?,
        overall,
        controller_model,
        controller_frame,
    })
}

/// A region's result: Eq. 8 before (the reference) and after (the region's own fit) on its
/// held-out points (`held`, else its calibration points `cal`), and on each held-out set.
#[allow(clippy::too_many_arguments)]
fn region_result(
    volume: &Region,
    cal: &[Observation],
    held: &[Observation],
    result: &Calibration,
    reference: &[f64],
    acquisition: &Acquisition,
    model: &RobotModelFile,
    plan: &Plan,
) -> RegionResult {
    let chain = model.chain();
    let eval_on = if held.is_empty() { &cal } else { &held };
    let before_errors_mm = position_errors(chain, reference, eval_on);
    let after_errors_mm = position_errors(chain, &result.delta, eval_on);
    let set = |set: HeldOutSet| {
        let obs = held_out(acquisition, model, plan, &volume.name, set);
        (!obs.is_empty()).then(|| HeldOutResult {
            points: obs.len(),
            before: ErrorStats::of(&position_errors(chain, reference, &obs)),
            after: ErrorStats::of(&position_errors(chain, &result.delta, &obs)),
        })
    };
    RegionResult {
        at_orientation: set(HeldOutSet::Nominal),
        across_orientations: set(HeldOutSet::Spread),
        outside: set(HeldOutSet::Outside),
        name: volume.name.clone(),
        side_mm: volume.side_mm,
        calibration_points: cal.len(),
        evaluation_points: eval_on.len(),
        before: ErrorStats::of(&before_errors_mm),
        after: ErrorStats::of(&after_errors_mm),
        iterations: result.solution.iterations,
        stop: result.solution.stop.as_str().to_string(),
        rank: result.identifiability.rank,
        points: PointError::of(chain, reference, &result.delta, eval_on),
        before_errors_mm,
        after_errors_mm,
        gate: result.gate.clone(),
    }
}

/// The model calibrated to `delta` (laid out in the parameters `fitted`) on the observations
/// `on`, in the measuring frame with the registered controller frame and the range the
/// observations cover.
fn calibrated_model(
    model: &RobotModelFile,
    fitted: &[String],
    delta: &[f64],
    on: &[Observation],
    controller_frame: &Isometry3<f64>,
    position_only: bool,
) -> anyhow::Result<RobotModelFile> {
    Ok(model
        .with_fitted_delta(fitted, delta)?
        .with_controller_frame(Some(ControllerFrame::from_isometry(controller_frame)))
        .with_position_only(position_only)
        .with_calibrated_range(fitted_range(model, on, controller_frame)))
}

/// One calibration of the job, by the selection rule or by candidate sets as
/// `[identification] select` says, with the parameter names its δ is laid out in.
fn calibrate_one(
    identification: &IdentificationSettings,
    model: &RobotModelFile,
    observations: &[Observation],
    solver: &mut dyn Solver,
    options: &crate::identification::CalibrationOptions,
) -> anyhow::Result<(Calibration, Vec<String>)> {
    let folds = identification.gate_folds;
    match identification.select {
        SelectMode::Rule => Ok((
            calibrate_gated(model, observations, solver, options, folds)?,
            model.parameter_names(),
        )),
        SelectMode::Cv => calibrate_by_held_out(model, observations, None, solver, options, folds),
    }
}

/// The observations of one held-out set of a region.
fn held_out(
    acquisition: &Acquisition,
    model: &RobotModelFile,
    plan: &Plan,
    region: &str,
    set: HeldOutSet,
) -> Vec<crate::identification::Observation> {
    plan.points
        .iter()
        .zip(&acquisition.entries)
        .filter(|(p, _)| p.role == Role::HeldOut && p.region == region && p.held_out == Some(set))
        .map(|(_, e)| crate::identification::Observation::from_journal(model, e))
        .collect()
}

/// The controller's own model from the joints and TCP it reported at the calibration points
/// (Table 2).
fn controller_model_step(
    model: &RobotModelFile,
    params: Option<&[String]>,
    plan: &Plan,
    acquisition: &Acquisition,
    solver: &mut dyn Solver,
    options: &crate::identification::CalibrationOptions,
) -> anyhow::Result<ControllerModel> {
    let params = controller_parameters(model, params, "[controller_model] params")?;
    let observations = acquisition
        .select(plan, Role::Calibration, None)
        .map(|e| {
            controller_observation(model, &e.joints, e.controller_tcp.map(Into::into)).ok_or_else(
                || {
                    anyhow::anyhow!(
                        "[controller_model]: the controller reported no TCP at point {}",
                        e.index
                    )
                },
            )
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    identify_controller_model_with(model, &observations, &params, solver, options)
        .context("[controller_model]")
}
