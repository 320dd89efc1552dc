//! Stage 4, validate: each region's validation targets sent to the robot as they are,
//! compensated by pose redefinition (Eq. 7), and iterated-compensated, and measured.

use anyhow::{Context, bail};
use nalgebra::{Isometry3, Point3};
use robcal_sdk::model::RobotModelFile;
use robcal_sdk::{CompensationRequest, Compensator};

use super::acquire::Cell;
use super::calibrate::Calibrated;
use super::observer::Observer;
use crate::identification::ErrorStats;
use crate::plan::Plan;
use crate::report::ValidationResult;
use crate::role::Role;

/// The compensators validation sends targets through.
pub struct Compensators {
    /// The linearised pose redefinition.
    pub linear: Box<dyn Compensator>,
    /// The iterated one, when the job asks for it.
    pub iterated: Option<Box<dyn Compensator>>,
}

/// Validates every region with its own calibrated model.
pub fn validate(
    cell: &mut Cell,
    model: &RobotModelFile,
    plan: &Plan,
    calibrated: &Calibrated,
    compensators: &mut Compensators,
    observer: &mut dyn Observer,
) -> anyhow::Result<Vec<ValidationResult>> {
    // The offline program's targets, placed in the measuring frame with the reference base:
    // sent as they are (nominal IK), the robot misses them by the "before" error.
    let to_measuring = calibrated.controller_frame;
    let mut results = Vec::new();
    let mut index = 0;
    for (targets, region_model) in plan.validation.iter().zip(&calibrated.region_models) {
        let region = targets.region.as_str();
        let desired: Vec<Isometry3<f64>> =
            targets.targets.iter().map(|t| to_measuring * t).collect();
        let requests =
            compensation_requests(model, region_model, &desired, &targets.joints, to_measuring);
        let mut measure = |role: Role, joints: &[Vec<f64>]| -> anyhow::Result<Vec<f64>> {
            joints
                .iter()
                .enumerate()
                .map(|(k, q)| {
                    let e = cell.acquire(index + k, region, role, q, observer)?;
                    Ok(
                        (Point3::from(e.measured) - Point3::from(desired[k].translation.vector))
                            .norm(),
                    )
                })
                .collect()
        };
        // The plan's joints: feasible by construction, so what the plan shows is what runs.
        let nominal = measure(Role::ValidationNominal, &targets.joints)?;
        let what = format!("region `{region}`, validation target");
        let (joints, compensated_predicted) =
            compensated_joints(compensators.linear.as_mut(), &requests, &what)?;
        let compensated = measure(Role::ValidationCompensated, &joints)?;
        let (iterated_stats, iterated_predicted) = match compensators.iterated.as_mut() {
            Some(c) => {
                let (joints, predicted) = compensated_joints(c.as_mut(), &requests, &what)?;
                let measured = measure(Role::ValidationIterated, &joints)?;
                (
                    Some(ErrorStats::of(&measured)),
                    Some(ErrorStats::of(&predicted)),
                )
            }
            None => (None, None),
        };
        index += targets.targets.len();
        results.push(ValidationResult {
            region: region.to_string(),
            targets: targets.targets.len(),
            uncompensated: ErrorStats::of(&nominal),
            compensated: ErrorStats::of(&compensated),
            iterated: iterated_stats,
            compensated_predicted: ErrorStats::of(&compensated_predicted),
            iterated_predicted,
        });
    }
    Ok(results)
}

/// One compensation request per target `desired` (measuring frame, mm), seeded with the
/// nominal joints `seeds` reaching it: the compensator's nominal IK then starts on the
/// target's own branch of the arm.
pub(super) fn compensation_requests(
    model: &RobotModelFile,
    calibrated: &RobotModelFile,
    desired: &[Isometry3<f64>],
    seeds: &[Vec<f64>],
    to_measuring: Isometry3<f64>,
) -> Vec<CompensationRequest> {
    let (nominal_toml, calibrated_toml) = (model.to_toml(), calibrated.to_toml());
    desired
        .iter()
        .zip(seeds)
        .map(|(d, q)| CompensationRequest {
            nominal: nominal_toml.clone(),
            calibrated: calibrated_toml.clone(),
            targets: vec![*d],
            seed: q.clone(),
            controller_frame: Some(to_measuring),
        })
        .collect()
}

/// The compensator's joints and predicted residuals (mm) for every request's targets, in
/// order; a target it could not compensate is an error naming it (`what` and its number).
pub(super) fn compensated_joints(
    compensator: &mut dyn Compensator,
    requests: &[CompensationRequest],
    what: &str,
) -> anyhow::Result<(Vec<Vec<f64>>, Vec<f64>)> {
    let mut joints = Vec::new();
    let mut predicted = Vec::new();
    for request in requests {
        let results = compensator
            .compensate(request)
            .with_context(|| format!("compensator, {what} {}", joints.len() + 1))?;
        if results.len() != request.targets.len() {
            bail!(
                "compensator returned {} results for {} targets",
                results.len(),
                request.targets.len()
            );
        }
        for r in results {
            let c = r.with_context(|| format!("{what} {}", joints.len() + 1))?;
            joints.push(c.joints);
            predicted.push(c.predicted_residual);
        }
    }
    Ok((joints, predicted))
}
