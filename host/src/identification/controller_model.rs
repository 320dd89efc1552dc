//! The controller's own nominal model (the paper's "Control Unit Model Identification",
//! Table 2): joint values and the TCP the controller reports, base held at its nominal value,
//! only the named link dimensions free.

use anyhow::Context;
use nalgebra::Point3;
use robcal_sdk::model::RobotModelFile;

use super::{Calibration, CalibrationOptions, Observation, calibrate};
use crate::io::MeasurementSet;

/// One identified controller-model parameter and its verdict.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ControllerParameter {
    /// `<link>.<step>`.
    pub name: String,
    /// Identified offset (mm or deg).
    pub value: f64,
    /// Standard error (mm or deg); `None` when the parameter was not fitted because the data
    /// do not determine it.
    pub std_error: Option<f64>,
    /// `true` when |value| exceeds three standard errors: a real mismatch with the
    /// shipped model rather than numerical noise from the TCP rounding.
    pub significant: bool,
}

/// What a controller-model identification produced.
#[derive(Debug, Clone)]
pub struct ControllerModel {
    /// The fit.
    pub calibration: Calibration,
    /// Per parameter, its verdict.
    pub parameters: Vec<ControllerParameter>,
    /// The nominal model with the identified offsets folded in, its identify flags kept.
    pub updated: RobotModelFile,
}

/// The parameters a controller-model identification fits: `params` when given, otherwise the
/// robot model's own `controller_model` list. `what` names the source of `params` in errors.
pub fn controller_parameters(
    model: &RobotModelFile,
    params: Option<&[String]>,
    what: &str,
) -> anyhow::Result<Vec<String>> {
    match params {
        Some(p) if !p.is_empty() => Ok(p.to_vec()),
        _ => match model.controller_model() {
            Some(list) if !list.is_empty() => Ok(list.to_vec()),
            _ => anyhow::bail!(
                "{what}: no parameters to identify: robot model `{}` names no `controller_model` list; give them (e.g. 1.Tz,2.Tx)",
                model.name()
            ),
        },
    }
}

/// Identifies the controller's model: only `params` free, base held at its nominal value.
pub fn identify_controller_model(
    model: &RobotModelFile,
    observations: &[Observation],
    params: &[String],
    solver: &mut dyn robcal_sdk::Solver,
) -> anyhow::Result<ControllerModel> {
    identify_controller_model_with(
        model,
        observations,
        params,
        solver,
        &CalibrationOptions::default(),
    )
}

/// [`identify_controller_model`] with the settings of `options` (its base and tool seeding
/// aside: the base stays nominal).
pub fn identify_controller_model_with(
    model: &RobotModelFile,
    observations: &[Observation],
    params: &[String],
    solver: &mut dyn robcal_sdk::Solver,
    options: &CalibrationOptions,
) -> anyhow::Result<ControllerModel> {
    let restricted = model.with_identified(params).context("--params")?;
    let mut options = CalibrationOptions {
        seed_base: false,
        seed_tool: false,
        ..*options
    };
    // The parameters are named: fit every one the data resolve.
    options.selection.folds = 0;
    let calibration = calibrate(&restricted, observations, solver, &options)?;
    let parameters = calibration
        .parameters
        .iter()
        .map(|p| ControllerParameter {
            name: p.name.clone(),
            value: p.delta,
            std_error: p.std_error,
            significant: p.identifiable && p.std_error.is_some_and(|e| p.delta.abs() > 3.0 * e),
        })
        .collect();
    let updated = model.with_fitted_delta(params, &calibration.delta)?;
    Ok(ControllerModel {
        calibration,
        parameters,
        updated,
    })
}

/// The observation of one point whose "measured" position is the controller-reported TCP
/// (`None` without one). `joints` are the controller's, in file units (deg / mm).
pub fn controller_observation(
    model: &RobotModelFile,
    joints: &[f64],
    tcp: Option<Point3<f64>>,
) -> Option<Observation> {
    tcp.map(|tcp| Observation::from_file(model, joints, tcp, None))
}

/// The controller observations of a measurement file (`source` names it in errors).
pub fn controller_observations(
    model: &RobotModelFile,
    set: &MeasurementSet,
    source: &str,
) -> anyhow::Result<Vec<Observation>> {
    set.points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            controller_observation(model, &p.joints, p.controller_tcp).ok_or_else(|| {
                anyhow::anyhow!(
                    "{source}: row {}: no controller TCP (columns tcp_x, tcp_y, tcp_z are needed)",
                    i + 1
                )
            })
        })
        .collect()
}
