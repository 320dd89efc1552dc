//! `robcal evaluate`: Eq. 8 for a model on a measurement file, overall and per region.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::cmd::identify::observations;
use crate::identify::{ErrorStats, Observation, position_errors, seed_base};
use crate::measurements::MeasurementSet;
use crate::robot_file::load_robot;

/// Arguments of `robcal evaluate`.
#[derive(Debug, clap::Args)]
pub struct EvaluateArgs {
    /// Robot model TOML.
    #[arg(long)]
    pub robot: PathBuf,
    /// Measurement CSV.
    #[arg(long)]
    pub data: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Where to write the evaluation as a self-contained HTML page.
    #[arg(long, value_name = "FILE")]
    pub html: Option<PathBuf>,
}

/// Eq. 8 of one group of points, for the model as given and with its base re-registered.
#[derive(Debug, serde::Serialize)]
pub struct Evaluation {
    /// `all` or the region name.
    pub region: String,
    /// The model as given (a calibrated model is already in the measuring frame).
    pub as_given: ErrorStats,
    /// The model with only its base fitted to these points (rigid registration).
    pub base_registered: ErrorStats,
}

fn evaluate(
    model: &robcal_sdk::model::RobotModelFile,
    region: &str,
    obs: &[Observation],
) -> Evaluation {
    let chain = model.chain();
    let zeros = vec![0.0; chain.error_parameters().len()];
    let registered = seed_base(chain, obs, &zeros).unwrap_or_else(|| zeros.clone());
    Evaluation {
        region: region.to_string(),
        as_given: ErrorStats::of(&position_errors(chain, &zeros, obs)),
        base_registered: ErrorStats::of(&position_errors(chain, &registered, obs)),
    }
}

/// Runs `robcal evaluate`.
pub fn run(args: &EvaluateArgs) -> anyhow::Result<ExitCode> {
    let model = load_robot(&args.robot)?;
    let set = MeasurementSet::read(&args.data, model.chain().joint_count())?;
    let obs = observations(&model, &set);
    let mut rows = vec![evaluate(&model, "all", &obs)];
    let mut groups = vec![("all".to_string(), obs.clone())];
    for region in set.regions() {
        let sub: Vec<Observation> = set
            .points
            .iter()
            .zip(&obs)
            .filter(|(p, _)| p.region.as_deref() == Some(region.as_str()))
            .map(|(_, o)| o.clone())
            .collect();
        rows.push(evaluate(&model, &region, &sub));
        groups.push((region, sub));
    }
    if let Some(path) = &args.html {
        crate::run::write_text(path, &evaluate_page(args, &model, &groups)?.render())?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        println!(
            "{:<16} {:>6} {:>24} {:>24}",
            "region", "points", "as given Ē ± σ (mm)", "base registered Ē ± σ"
        );
        for r in &rows {
            println!(
                "{:<16} {:>6} {:>24} {:>24}",
                r.region,
                r.as_given.n,
                format!("{:.4} ± {:.4}", r.as_given.mean, r.as_given.std_dev),
                format!(
                    "{:.4} ± {:.4}",
                    r.base_registered.mean, r.base_registered.std_dev
                )
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The HTML page of `robcal evaluate`: per region, the model as given and with its base
/// re-registered to the region's points.
fn evaluate_page(
    args: &EvaluateArgs,
    model: &robcal_sdk::model::RobotModelFile,
    groups: &[(String, Vec<Observation>)],
) -> anyhow::Result<crate::html::Page> {
    use crate::html::{InputFile, Page, RegionErrors};
    let chain = model.chain();
    let zeros = vec![0.0; chain.error_parameters().len()];
    let regions = groups
        .iter()
        .map(|(name, obs)| {
            let registered = seed_base(chain, obs, &zeros).unwrap_or_else(|| zeros.clone());
            let detail = format!("{} points of the measurement file", obs.len());
            RegionErrors::from_observations(name, &detail, chain, &zeros, &registered, obs)
        })
        .collect();
    Ok(Page {
        title: format!("{} on {}", model.name(), args.data.display()),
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
            InputFile::read("robot model", &args.robot)?,
            InputFile::read("measurements", &args.data)?,
        ],
        series: ["as given".to_string(), "base registered".to_string()],
        points_note: "Eq. 8 of the model as given (a calibrated model is already in the \
                      measuring frame) and with only its base fitted to each group of points."
            .to_string(),
        regions,
        calibration: None,
        validation: Vec::new(),
    })
}
