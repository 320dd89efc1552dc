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
    for region in set.regions() {
        let sub: Vec<Observation> = set
            .points
            .iter()
            .zip(&obs)
            .filter(|(p, _)| p.region.as_deref() == Some(region.as_str()))
            .map(|(_, o)| o.clone())
            .collect();
        rows.push(evaluate(&model, &region, &sub));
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
