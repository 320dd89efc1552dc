//! `robcal import`: a robot model from the URDF chain between two links (`urdf`), a measurement
//! file from a laser tracker's three-reflector poses (`three-reflectors`).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use nalgebra::Vector3;

use crate::io::limits::length;
use crate::io::three_reflectors::{self, NestDistances, PoseRow};
use crate::io::{OutputFiles, write_stdout, write_text};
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
    /// A laser tracker's poses of a tool carrying three reflectors (N1 N2 N3 x y z, six zero
    /// fields, J1..J6 per line): a measurement CSV, one row per pose.
    ThreeReflectors(ThreeReflectorsArgs),
}

/// What each pose of `robcal import three-reflectors` becomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Row {
    /// The reflectors' frame (origin N2, x axis towards N1, N3 in the xy plane): x, y, z and
    /// rx, ry, rz.
    Frame,
    /// The position of N1 alone.
    N1,
    /// The position of N2 alone.
    N2,
    /// The position of N3 alone.
    N3,
}

/// Arguments of `robcal import three-reflectors`.
#[derive(Debug, clap::Args)]
pub struct ThreeReflectorsArgs {
    /// The tracker's file: per line 21 numbers separated by spaces.
    pub file: PathBuf,
    /// What each pose becomes: the reflectors' frame (position and orientation) or one
    /// reflector's position.
    #[arg(long, value_enum, default_value_t = Row::Frame)]
    pub row: Row,
    /// The tracker's σ per coordinate (mm): written as every row's `sx,sy,sz`, and for frames
    /// the orientation σ it gives as `srot` (deg). Without it the file states no σ.
    #[arg(long, value_name = "MM", value_parser = crate::io::limits::positive_arg)]
    pub sigma: Option<f64>,
    /// Where to write the measurement CSV; standard output if not given.
    #[arg(long, value_name = "FILE")]
    pub output: Option<PathBuf>,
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
    /// The tool point's nominal position in the tip link's frame (mm, `X,Y,Z`): where the
    /// measured reflector or probe sits. Default: the tip link's origin. The error parameters
    /// are those a point off the last joint's axis identifies, whatever is given here.
    #[arg(long, value_name = "X,Y,Z", value_parser = tool_point_arg, allow_hyphen_values = true)]
    pub tool: Option<Vector3<f64>>,
    /// Where to write the robot model TOML; standard output if not given.
    #[arg(long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// Command-line parser for `--tool X,Y,Z` (mm).
fn tool_point_arg(text: &str) -> Result<Vector3<f64>, String> {
    let v: Vec<&str> = text.split(',').collect();
    let [x, y, z] = v[..] else {
        return Err(format!(
            "`{text}` has {} value(s), expected X,Y,Z (mm)",
            v.len()
        ));
    };
    let one = |t: &str, axis: &str| -> Result<f64, String> {
        let value: f64 = t
            .trim()
            .parse()
            .map_err(|_| format!("{axis} = `{t}` is not a number (mm)"))?;
        length(value, axis).map_err(|e| e.to_string())
    };
    Ok(Vector3::new(one(x, "X")?, one(y, "Y")?, one(z, "Z")?))
}

/// Runs `robcal import`.
pub fn run(args: &ImportArgs) -> anyhow::Result<ExitCode> {
    match &args.format {
        ImportFormat::Urdf(args) => urdf(args),
        ImportFormat::ThreeReflectors(args) => reflectors(args),
    }
}

fn urdf(args: &UrdfImportArgs) -> anyhow::Result<ExitCode> {
    let file = args.file.display().to_string();
    let text =
        std::fs::read_to_string(&args.file).with_context(|| format!("cannot read URDF {file}"))?;
    let urdf = Urdf::parse(&text, &file)?;
    let imported = import(&urdf, &args.base, &args.tip, args.errors, args.tool)?;
    let model = &imported.model;
    eprintln!(
        "{file}: {} joints from `{}` to `{}`, {} error parameters ({} rule)",
        model.chain().joint_count(),
        args.base,
        args.tip,
        model.chain().error_parameter_count(),
        args.errors.as_str()
    );
    let p = imported.probe;
    eprintln!(
        "parameters chosen for a tool point off the last joint's axis, at ({:.1}, {:.1}, {:.1}) mm in `{}`",
        p.x, p.y, p.z, args.tip
    );
    match args.tool {
        Some(t) => eprintln!(
            "tool point T: ({}, {}, {}) mm in `{}` (nominal; identified)",
            t.x, t.y, t.z, args.tip
        ),
        None => eprintln!(
            "tool point T: the origin of `{}` (nominal, no --tool given; identified)",
            args.tip
        ),
    }
    if !imported.dropped.is_empty() {
        eprintln!(
            "not identified (the chain cannot tell them from earlier parameters): {}",
            imported.dropped.join(", ")
        );
    }
    if !imported.blind.is_empty() {
        eprintln!(
            "note: at the nominal tool point, which lies on a joint axis, {} move nothing; `identify` fits them from where the data put the tool point (give --tool X,Y,Z for a nominal off the axis)",
            imported.blind.join(", ")
        );
    }
    match &args.output {
        Some(path) => write_text(path, &imported.toml)?,
        None => write_stdout(&imported.toml)?,
    }
    Ok(ExitCode::SUCCESS)
}

fn reflectors(args: &ThreeReflectorsArgs) -> anyhow::Result<ExitCode> {
    let file = args.file.display().to_string();
    let poses = three_reflectors::read(&args.file)?;
    let row = match args.row {
        Row::Frame => PoseRow::Frame,
        Row::N1 => PoseRow::Reflector(0),
        Row::N2 => PoseRow::Reflector(1),
        Row::N3 => PoseRow::Reflector(2),
    };
    let set = three_reflectors::to_measurements(&poses, row, args.sigma, &file)?;
    let nest = NestDistances::of(&poses);
    eprintln!(
        "{file}: {} poses; {}",
        poses.len(),
        match row {
            PoseRow::Frame =>
                "rows: the reflectors' frame (origin N2, x towards N1, N3 in the xy plane)"
                    .to_string(),
            PoseRow::Reflector(i) =>
                format!("rows: the position of {}", three_reflectors::REFLECTORS[i]),
        }
    );
    for pair in &nest.pairs {
        eprintln!(
            "  {} {:.3} mm (median), σ {:.4} mm, largest deviation {:+.4} mm at line {}",
            pair.name, pair.median_mm, pair.sigma_mm, pair.largest.0, pair.largest.1
        );
        for (line, dev) in &pair.off {
            eprintln!(
                "warning: {file}:{line}: {} is {dev:+.4} mm from its median, more than {} σ: a reflector off its nest?",
                pair.name,
                three_reflectors::OFF_NEST_SIGMAS
            );
        }
    }
    eprintln!(
        "  tracker σ per coordinate from the distances' spread: {:.4} mm{}",
        nest.sigma_mm,
        match args.sigma {
            Some(s) => format!(" (stated: {s} mm, written as sx, sy, sz)"),
            None => " (not written: give --sigma to state one)".to_string(),
        }
    );
    let mut csv = Vec::new();
    set.to_writer(&mut csv)?;
    let text = String::from_utf8(csv)?;
    match &args.output {
        Some(path) => {
            let mut outputs = OutputFiles::new(&[&args.file]);
            outputs.add(path, &text)?;
            outputs.commit()?;
        }
        None => write_stdout(&text)?,
    }
    Ok(ExitCode::SUCCESS)
}
