//! `robcal controller-model`: identify the nominal model the controller itself uses (the
//! paper's "Control Unit Model Identification", Table 2) from joint values and the TCP
//! positions the controller reports, with the base held at identity.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;
use nalgebra::Point3;
use robcal_sdk::model::RobotModelFile;

use crate::components::ComponentSource;
use crate::identify::{Calibration, CalibrationOptions, Observation, calibrate};
use crate::measurements::MeasurementSet;
use crate::robot_file::load_robot;
use crate::units::joints_from_file;

/// Table 2's parameter set for the IRB2000: the link dimensions.
pub const TABLE2_PARAMETERS: [&str; 5] = ["1.Tz", "2.Tx", "3.Tx", "4.Tz", "6.Tz"];

/// Arguments of `robcal controller-model`.
#[derive(Debug, clap::Args)]
pub struct ControllerModelArgs {
    /// The nominal robot model TOML.
    #[arg(long)]
    pub robot: PathBuf,
    /// Measurement CSV with q1..qN and the controller's TCP (tcp_x, tcp_y, tcp_z).
    #[arg(long)]
    pub data: PathBuf,
    /// Parameters to identify, comma separated (default: Table 2's 1.Tz,2.Tx,3.Tx,4.Tz,6.Tz).
    #[arg(long, value_delimiter = ',')]
    pub params: Option<Vec<String>>,
    /// Where to write the updated nominal model (robot TOML).
    #[arg(long)]
    pub output: Option<PathBuf>,
    /// The controller's TCP resolution (mm), for the verdict.
    #[arg(long, default_value_t = 0.125)]
    pub resolution: f64,
    /// Solver component.
    #[arg(long, default_value = "lm")]
    pub solver: String,
}

/// One identified controller-model parameter and its verdict.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ControllerParameter {
    /// `<link>.<step>`.
    pub name: String,
    /// Identified offset (mm or deg).
    pub value: f64,
    /// Standard error (mm or deg).
    pub std_error: f64,
    /// `true` when |value| exceeds three standard errors: a real mismatch with the
    /// shipped model rather than numerical noise from the TCP rounding.
    pub significant: bool,
}

/// Identifies the controller's model: only `params` free, base held at its nominal value.
pub fn identify_controller_model(
    model: &RobotModelFile,
    observations: &[Observation],
    params: &[String],
    solver: &mut dyn robcal_sdk::Solver,
) -> anyhow::Result<(Calibration, Vec<ControllerParameter>)> {
    let restricted = model
        .with_identified(params)
        .map_err(|e| anyhow::anyhow!("--params: {e}"))?;
    let options = CalibrationOptions {
        seed_base: false,
        ..CalibrationOptions::default()
    };
    let result = calibrate(&restricted, observations, solver, &options)?;
    let verdicts = result
        .parameters
        .iter()
        .map(|p| ControllerParameter {
            name: p.name.clone(),
            value: p.delta,
            std_error: p.std_error.unwrap_or(f64::NAN),
            significant: p.identifiable && p.std_error.is_some_and(|e| p.delta.abs() > 3.0 * e),
        })
        .collect();
    Ok((result, verdicts))
}

/// Observations whose "measured" position is the controller-reported TCP.
pub fn controller_observations(
    model: &RobotModelFile,
    set: &MeasurementSet,
) -> anyhow::Result<Vec<Observation>> {
    let kinds = model.chain().joint_kinds();
    set.points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let Some(tcp) = p.controller_tcp else {
                bail!(
                    "row {}: no controller TCP (columns tcp_x, tcp_y, tcp_z are needed)",
                    i + 1
                );
            };
            Ok(Observation {
                joints: model
                    .mapping()
                    .to_model(&joints_from_file(&p.joints, &kinds)),
                position: Point3::from(tcp.coords),
                orientation: None,
            })
        })
        .collect()
}

/// Runs `robcal controller-model`.
pub fn run(
    args: &ControllerModelArgs,
    components: &dyn ComponentSource,
) -> anyhow::Result<ExitCode> {
    let model = load_robot(&args.robot)?;
    let set = MeasurementSet::read(&args.data, model.chain().joint_count())?;
    let obs = controller_observations(&model, &set)
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.data.display()))?;
    let params: Vec<String> = match &args.params {
        Some(p) => p.clone(),
        None => TABLE2_PARAMETERS.iter().map(|s| s.to_string()).collect(),
    };
    let mut solver = components.create::<dyn robcal_sdk::Solver>(&args.solver, "", "--solver")?;
    let (result, verdicts) = identify_controller_model(&model, &obs, &params, solver.as_mut())?;
    println!(
        "controller model of `{}` from {} poses (base held at its nominal value)",
        model.name(),
        obs.len()
    );
    println!(
        "{:<10} {:>10} {:>10}  verdict",
        "parameter", "value", "std error"
    );
    for v in &verdicts {
        let verdict = if v.significant {
            "significant: the controller's model differs".to_string()
        } else {
            format!("numerical noise (TCP resolution {} mm)", args.resolution)
        };
        println!(
            "{:<10} {:>10.4} {:>10.4}  {verdict}",
            v.name, v.value, v.std_error
        );
    }
    println!(
        "residual σ̂ = {:.4} mm (rounding alone gives {:.4} mm)",
        result.sigma,
        args.resolution / 12f64.sqrt()
    );
    if let Some(out) = &args.output {
        // Fold the offsets into the nominal model, keeping its original identify flags.
        let restricted = model
            .with_identified(&params)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let updated = restricted.with_delta(&result.delta);
        let original: Vec<String> = model.parameter_names();
        let updated = updated
            .with_identified(&original)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        crate::run::write_text(out, &updated.to_toml())?;
        println!("updated nominal model written to {}", out.display());
    }
    Ok(ExitCode::SUCCESS)
}
