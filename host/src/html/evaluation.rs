//! The page of an evaluation (`robcal evaluate --html`): a model's Eq. 8 errors on a
//! measurement file, per region.

use std::path::Path;

use robcal_sdk::model::RobotModelFile;

use super::{InputFile, Page, RegionErrors};
use crate::identification::Observation;
use crate::identification::evaluation::base_registered;

/// The HTML page of `robcal evaluate`: per region (`groups`, the points of the measurement
/// file `data`), the model read from `robot` as given and with its base re-registered to the
/// region's points.
pub fn evaluation_page(
    model: &RobotModelFile,
    robot: &Path,
    data: &Path,
    groups: &[(String, Vec<Observation>)],
) -> anyhow::Result<Page> {
    let chain = model.chain();
    let zeros = vec![0.0; chain.error_parameters().len()];
    let regions = groups
        .iter()
        .map(|(name, obs)| {
            let registered = base_registered(model, obs);
            let detail = format!("{} points of the measurement file", obs.len());
            RegionErrors::from_observations(name, &detail, chain, &zeros, &registered, obs)
        })
        .collect();
    Ok(Page {
        title: format!("{} on {}", model.name(), data.display()),
        facts: vec![
            ("command".to_string(), "robcal evaluate".to_string()),
            ("robot".to_string(), model.name().to_string()),
            (
                "date".to_string(),
                humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string(),
            ),
            ("robcal".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ],
        inputs: vec![
            InputFile::read("robot model", robot)?,
            InputFile::read("measurements", data)?,
        ],
        series: ["as given".to_string(), "base registered".to_string()],
        points_note: "Eq. 8 of the model as given (a calibrated model is already in the \
                      measuring frame) and with only its base fitted to each group of points."
            .to_string(),
        regions,
        calibration: None,
        validation: Vec::new(),
        iso9283: None,
        held_out: Vec::new(),
        plan: None,
    })
}
