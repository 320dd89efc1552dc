//! `robcal import urdf`: a robot model from the URDF chain between two links.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;

use crate::io::{write_stdout, write_text};
use crate::urdf::{ErrorRule, Urdf, import};

/// Arguments of `robcal import`.
#[derive(Debug, clap::Args)]
pub struct ImportArgs {
    /// The format to import from.
    #[command(subcommand)]
    pub format: ImportFormat,
}

/// The formats `robcal import` reads.
#[derive(Debug, clap::Subcommand)]
pub enum ImportFormat {
    /// A URDF file: the chain of joints from `--base` to `--tip`.
    Urdf(UrdfImportArgs),
}

/// Arguments of `robcal import urdf`.
#[derive(Debug, clap::Args)]
pub struct UrdfImportArgs {
    /// The URDF file.
    pub file: PathBuf,
    /// The link the chain starts from (the robot's base link).
    #[arg(long, value_name = "LINK")]
    pub base: String,
    /// The link the chain ends at (flange or tool link).
    #[arg(long, value_name = "LINK")]
    pub tip: String,
    /// Which steps carry error parameters: `full` (axis placement and offset of every joint
    /// after the first) or `offsets` (joint offsets only); base and tool point always.
    #[arg(long, value_enum, default_value_t = ErrorRule::Full)]
    pub errors: ErrorRule,
    /// Where to write the robot model TOML; standard output if not given.
    #[arg(long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// Runs `robcal import`.
pub fn run(args: &ImportArgs) -> anyhow::Result<ExitCode> {
    let ImportFormat::Urdf(args) = &args.format;
    let file = args.file.display().to_string();
    let text =
        std::fs::read_to_string(&args.file).with_context(|| format!("cannot read URDF {file}"))?;
    let urdf = Urdf::parse(&text, &file)?;
    let imported = import(&urdf, &args.base, &args.tip, args.errors)?;
    let model = &imported.model;
    eprintln!(
        "{file}: {} joints from `{}` to `{}`, {} error parameters ({} rule)",
        model.chain().joint_count(),
        args.base,
        args.tip,
        model.chain().error_parameter_count(),
        args.errors.as_str()
    );
    if !imported.dropped.is_empty() {
        eprintln!(
            "not identified (the chain cannot tell them from earlier parameters): {}",
            imported.dropped.join(", ")
        );
    }
    match &args.output {
        Some(path) => write_text(path, &imported.toml)?,
        None => write_stdout(&imported.toml)?,
    }
    Ok(ExitCode::SUCCESS)
}
