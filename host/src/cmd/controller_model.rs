//! `robcal controller-model`: identify the nominal model the controller itself uses (the
//! paper's "Control Unit Model Identification", Table 2) from joint values and the TCP
//! positions the controller reports, with the base held at identity.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::components::ComponentSource;
use crate::identification::controller_model::{controller_observations, controller_parameters};
use crate::identification::identify_controller_model;
use anyhow::Context;

use crate::io::{MeasurementSet, OutputFiles, load_robot};

/// Arguments of `robcal controller-model`.
#[derive(Debug, clap::Args)]
pub struct ControllerModelArgs {
    /// The nominal robot model TOML.
    #[arg(long)]
    pub robot: PathBuf,
    /// Measurement CSV with q1..qN and the controller's TCP (tcp_x, tcp_y, tcp_z).
    #[arg(long)]
    pub data: PathBuf,
    /// Parameters to identify, comma separated (default: the robot model's `controller_model`
    /// list; Table 2's 1.Tz,2.Tx,3.Tx,4.Tz,6.Tz for the IRB2000).
    #[arg(long, value_delimiter = ',')]
    pub params: Option<Vec<String>>,
    /// Where to write the updated nominal model (robot TOML).
    #[arg(long)]
    pub output: Option<PathBuf>,
    /// The controller's TCP resolution (mm, > 0), for the verdict.
    #[arg(long, default_value_t = 0.125, value_parser = crate::io::limits::positive_arg)]
    pub resolution: f64,
    /// Solver component.
    #[arg(long, default_value = "lm")]
    pub solver: String,
}

/// Runs `robcal controller-model`.
pub fn run(
    args: &ControllerModelArgs,
    components: &dyn ComponentSource,
) -> anyhow::Result<ExitCode> {
    let model = load_robot(&args.robot)?;
    let set = MeasurementSet::read(&args.data, model.chain().joint_count())?;
    let obs = controller_observations(&model, &set, &args.data.display().to_string())?;
    let params = controller_parameters(&model, args.params.as_deref(), "--params")?;
    let mut solver = components.create::<dyn robcal_sdk::Solver>(&args.solver, "", "--solver")?;
    let result =
        identify_controller_model(&model, &obs, &params, solver.as_mut()).with_context(|| {
            format!(
                "identifying from {} ({} poses)",
                args.data.display(),
                obs.len()
            )
        })?;
    println!(
        "controller model of `{}` from {} poses (base held at its nominal value)",
        model.name(),
        obs.len()
    );
    println!(
        "{:<10} {:>10} {:>10}  verdict",
        "parameter", "value", "std error"
    );
    for v in &result.parameters {
        let (std_error, verdict) = match v.std_error {
            None => (
                "-".to_string(),
                "not fitted: the data do not determine it".to_string(),
            ),
            Some(e) if v.significant => (
                format!("{e:.4}"),
                "significant: the controller's model differs".to_string(),
            ),
            Some(e) => (
                format!("{e:.4}"),
                format!("numerical noise (TCP resolution {} mm)", args.resolution),
            ),
        };
        println!(
            "{:<10} {:>10.4} {:>10}  {verdict}",
            v.name, v.value, std_error
        );
    }
    println!(
        "residual σ̂ = {:.4} mm (rounding alone gives {:.4} mm)",
        result.calibration.sigma,
        args.resolution / 12f64.sqrt()
    );
    if let Some(out) = &args.output {
        let mut outputs = OutputFiles::new(&[&args.robot, &args.data]);
        outputs.add(out, &result.updated.to_toml())?;
        outputs.commit()?;
        println!("updated nominal model written to {}", out.display());
    }
    Ok(ExitCode::SUCCESS)
}
