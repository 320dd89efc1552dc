//! A program file compensated (`robcal compensate --program`): the format that reads it, the
//! frames files it names, its targets compensated and the program written back with its
//! per-target report.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use robcal_sdk::{Compensator, ProgramFormat, ProgramFrame};

use super::{CompensatedProgram, FrameArg, ProgramCompensation, ProgramFrames};
use crate::compensation::{calibrated_controller_frame, seed_joints};
use crate::io::{OutputFiles, read_robot};

/// What to compensate and where to write it.
#[derive(Debug, Clone)]
pub struct ProgramFileCompensation {
    /// The controller's nominal robot model (TOML).
    pub nominal: PathBuf,
    /// The calibrated robot model, with its `[controller_frame]`.
    pub calibrated: PathBuf,
    /// The program.
    pub program: PathBuf,
    /// Files in the program's format declaring tools and work objects by name.
    pub frames: Vec<PathBuf>,
    /// Tools given on the command line (override the frames files' by name).
    pub tools: Vec<FrameArg>,
    /// Work objects given on the command line.
    pub work_objects: Vec<FrameArg>,
    /// The tool the model's tool link stands for.
    pub model_tool: Option<FrameArg>,
    /// Controller joints (deg or mm) to start the first inverse kinematics from.
    pub seed: Option<Vec<f64>>,
    /// Largest joint change (deg) before a target counts as changing configuration.
    pub max_joint_change_deg: f64,
    /// The compensated program.
    pub output: PathBuf,
    /// The per-target report: JSON for `.json`, CSV otherwise.
    pub report: Option<PathBuf>,
}

/// Compensates the program `job.program` (in `format`, the component `format_name`) through
/// `compensator` and writes it, and its report when asked, to `job.output`. A target that
/// cannot be compensated is left as it was and reported; unreadable input writes nothing.
pub fn compensate_program_file(
    job: &ProgramFileCompensation,
    compensator: &mut dyn Compensator,
    format: &dyn ProgramFormat,
    format_name: &str,
) -> anyhow::Result<CompensatedProgram> {
    let path = &job.program;
    if !(job.max_joint_change_deg.is_finite() && job.max_joint_change_deg > 0.0) {
        bail!(
            "--max-joint-change: expected a positive angle (deg), got {}",
            job.max_joint_change_deg
        );
    }
    let (nominal_text, nominal) = read_robot(&job.nominal)?;
    let (calibrated_text, calibrated) = read_robot(&job.calibrated)?;
    let controller_frame = calibrated_controller_frame(&job.calibrated, &calibrated)?;
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read program {}", path.display()))?;
    let frames = program_frames(job, format, format_name)?;
    let compensation = ProgramCompensation {
        nominal_text: &nominal_text,
        nominal: nominal.chain(),
        calibrated_text: &calibrated_text,
        controller_frame,
        seed: seed_joints(&nominal, job.seed.as_deref())?,
        max_joint_change: job.max_joint_change_deg.to_radians(),
        calibrated_range: calibrated.calibrated_range(),
    };
    let result = super::compensate_program(
        format,
        format_name,
        &text,
        &frames,
        &compensation,
        compensator,
    )
    .map_err(|e| anyhow::anyhow!("{}:{e:#}", path.display()))?;
    let mut inputs: Vec<&Path> = vec![&job.nominal, &job.calibrated, path];
    inputs.extend(job.frames.iter().map(PathBuf::as_path));
    let mut outputs = OutputFiles::new(&inputs);
    outputs.add(&job.output, &result.text)?;
    if let Some(report) = &job.report {
        outputs.add(report, &super::report_text(report, &result.targets)?)?;
    }
    outputs.commit()?;
    Ok(result)
}

/// The frames files' frames first, so that tools and work objects given by name override them.
fn program_frames(
    job: &ProgramFileCompensation,
    format: &dyn ProgramFormat,
    format_name: &str,
) -> anyhow::Result<ProgramFrames> {
    let (mut tools, mut work_objects) = (Vec::new(), Vec::new());
    for file in &job.frames {
        let text = std::fs::read_to_string(file)
            .with_context(|| format!("cannot read {}", file.display()))?;
        let declared = format
            .parse(&text)
            .map_err(|e| anyhow::anyhow!("{}:{e:#}", file.display()))?;
        let declares = |frames: &[ProgramFrame]| frames.iter().any(|f| f.line > 0);
        if !declares(&declared.tools) && !declares(&declared.work_objects) {
            bail!(
                "{}: declares no tool or work object that the program format `{format_name}` reads",
                file.display()
            );
        }
        let named = |f: ProgramFrame| FrameArg::Named(f.name, f.pose);
        tools.extend(declared.tools.into_iter().map(named));
        work_objects.extend(declared.work_objects.into_iter().map(named));
    }
    tools.extend(job.tools.iter().cloned());
    work_objects.extend(job.work_objects.iter().cloned());
    Ok(ProgramFrames {
        tools,
        work_objects,
        model_tool: job.model_tool.clone(),
    })
}

/// The program format `format` names (`--format`), or the one of `formats` (name and file name
/// extensions) whose extensions include the program's; none or several is an error that lists
/// the formats and asks for `--format`.
pub fn program_format(
    format: Option<&str>,
    path: &Path,
    formats: &[(String, Vec<String>)],
) -> anyhow::Result<String> {
    if let Some(format) = format {
        return Ok(format.to_owned());
    }
    let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    let reading: Vec<&str> = formats
        .iter()
        .filter(|(_, extensions)| {
            extensions
                .iter()
                .any(|e| e.trim_start_matches('.').eq_ignore_ascii_case(extension))
        })
        .map(|(name, _)| name.as_str())
        .collect();
    match reading[..] {
        [one] => Ok(one.to_owned()),
        [] => {
            let known: Vec<String> = formats
                .iter()
                .map(|(name, extensions)| {
                    let dotted: Vec<String> = extensions
                        .iter()
                        .map(|e| format!(".{}", e.trim_start_matches('.')))
                        .collect();
                    format!("{name}: {}", dotted.join(", "))
                })
                .collect();
            bail!(
                "{}: cannot tell the program format from the extension `{extension}`: no \
                 program format reads it ({}); give --format",
                path.display(),
                if known.is_empty() {
                    "no program-format plugin is loaded".to_owned()
                } else {
                    known.join("; ")
                }
            )
        }
        _ => bail!(
            "{}: cannot tell the program format from the extension `{extension}`: the program \
             formats {} all read it; give --format",
            path.display(),
            reading.join(", ")
        ),
    }
}

/// Every program format the registry offers, with the file name extensions it reads.
pub fn program_formats(
    registry: &crate::plugins::PluginRegistry,
) -> anyhow::Result<Vec<(String, Vec<String>)>> {
    let mut formats = Vec::new();
    for (info, path) in registry.components() {
        if info.kind != robcal_sdk::ComponentKind::ProgramFormat {
            continue;
        }
        let format = registry
            .create::<dyn robcal_sdk::ProgramFormat>(&info.name, "", "command line")
            .with_context(|| "cannot ask the program formats which extensions they read")?;
        let extensions = format.extensions().with_context(|| {
            format!(
                "program format `{}` ({}) does not say which extensions it reads; give --format",
                info.name,
                path.display()
            )
        })?;
        formats.push((info.name.clone(), extensions));
    }
    formats.sort();
    formats.dedup();
    Ok(formats)
}
