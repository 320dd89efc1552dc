//! `robcal export urdf`: a calibrated robot model written back into the URDF it came from.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;

use crate::io::load_robot;
use crate::io::{write_stdout, write_text};
use crate::urdf::{Urdf, export};

/// Arguments of `robcal export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// The format to export to.
    #[command(subcommand)]
    pub format: ExportFormat,
}

/// The formats `robcal export` writes.
#[derive(Debug, clap::Subcommand)]
pub enum ExportFormat {
    /// The URDF the model was imported from, with the calibrated joint origins.
    Urdf(UrdfExportArgs),
}

/// Arguments of `robcal export urdf`.
#[derive(Debug, clap::Args)]
pub struct UrdfExportArgs {
    /// The calibrated robot model (from `robcal import urdf`, then `robcal identify`).
    #[arg(long, value_name = "FILE")]
    pub robot: PathBuf,
    /// The URDF the model was imported from.
    #[arg(long, value_name = "FILE")]
    pub urdf: PathBuf,
    /// Where to write the calibrated URDF; standard output if not given.
    #[arg(long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// Runs `robcal export`.
pub fn run(args: &ExportArgs) -> anyhow::Result<ExitCode> {
    let ExportFormat::Urdf(args) = &args.format;
    let file = args.urdf.display().to_string();
    let text =
        std::fs::read_to_string(&args.urdf).with_context(|| format!("cannot read URDF {file}"))?;
    let urdf = Urdf::parse(&text, &file)?;
    let model = load_robot(&args.robot)?;
    let out = export(&text, &urdf, &model, &args.robot.display().to_string())?;
    let changed = if out.changed.is_empty() {
        "none".to_owned()
    } else {
        out.changed.join(", ")
    };
    eprintln!("joint origins rewritten: {changed}");
    for (what, f) in [("base", &out.base), ("tool point", &out.tool)] {
        let p = f.pose.translation.vector;
        eprintln!(
            "{what}: joint `{}` (`{}` -> `{}`, {}): <origin xyz=\"{}\" rpy=\"{}\"/> (at {:.4}, {:.4}, {:.4} mm)",
            f.joint,
            f.parent,
            f.child,
            if f.added { "added" } else { "rewritten" },
            f.xyz,
            f.rpy,
            p.x,
            p.y,
            p.z
        );
    }
    match &args.output {
        Some(path) => write_text(path, &out.text)?,
        None => write_stdout(&out.text)?,
    }
    Ok(ExitCode::SUCCESS)
}
