//! Stage 5, write: the measurement files, the calibrated models, the report (JSON, text table,
//! HTML page) and the controller-model file.

use std::path::Path;

use nalgebra::{Point3, Vector3};

use super::acquire::Acquisition;
use super::calibrate::Calibrated;
use crate::io::journal::JournalEntry;
use crate::io::{MeasuredPoint, MeasurementSet, write_text};
use crate::plan::Plan;
use crate::report::{ControllerModelResult, Report};
use crate::role::Role;

/// The file the controller-model step's updated nominal model is written to, beside the report.
pub const CONTROLLER_MODEL_FILE: &str = "controller-model.toml";

/// The controller-model step's part of the report.
pub fn controller_model_result(calibrated: &Calibrated) -> Option<ControllerModelResult> {
    calibrated
        .controller_model
        .as_ref()
        .map(|c| ControllerModelResult {
            parameters: c.parameters.clone(),
            sigma: c.calibration.sigma,
            model_file: CONTROLLER_MODEL_FILE.to_string(),
        })
}

/// Writes the acquired calibration and held-out points as measurement files (right after
/// acquisition, so they are there even when a later stage fails).
pub fn write_measurement_files(
    output: &Path,
    plan: &Plan,
    acquisition: &Acquisition,
) -> anyhow::Result<()> {
    let entries = |role| acquisition.select(plan, role, None);
    write_measurements(&output.join("measurements.csv"), entries(Role::Calibration))?;
    write_measurements(&output.join("held-out.csv"), entries(Role::HeldOut))
}

/// Writes the models and the report of a run into `output`.
pub fn write_outputs(
    output: &Path,
    calibrated: &Calibrated,
    report: &Report,
) -> anyhow::Result<()> {
    if let Some(c) = &calibrated.controller_model {
        write_text(&output.join(CONTROLLER_MODEL_FILE), &c.updated.to_toml())?;
    }
    write_text(
        &output.join("calibrated.toml"),
        &calibrated.calibrated.to_toml(),
    )?;
    for (region, m) in calibrated.regions.iter().zip(&calibrated.region_models) {
        write_text(
            &output.join(format!("calibrated-{}.toml", region.name)),
            &m.to_toml(),
        )?;
    }
    write_text(
        &output.join("report.json"),
        &serde_json::to_string_pretty(report)?,
    )?;
    write_text(&output.join("regions.txt"), &report.region_table())?;
    write_text(
        &output.join("report.html"),
        &crate::html::Page::from_report(report).render(),
    )
}

fn write_measurements<'a>(
    path: &Path,
    entries: impl Iterator<Item = &'a JournalEntry>,
) -> anyhow::Result<()> {
    let set = MeasurementSet {
        points: entries
            .map(|e| MeasuredPoint {
                joints: e.joints.clone(),
                position: Point3::from(e.measured),
                region: Some(e.region.clone()),
                session: None,
                controller_tcp: e.controller_tcp.map(Point3::from),
                orientation: e.orientation.map(Vector3::from),
                sigma: e
                    .uncertainty_mm
                    .map(crate::identification::observation::axis_sigma),
                rotation_sigma: e
                    .orientation
                    .and(e.orientation_sigma_rad)
                    .map(f64::to_degrees),
                line: 0,
            })
            .collect(),
    };
    set.write(path)
}
