//! Compensation of a robot program file: its Cartesian targets, read by a [`ProgramFormat`]
//! component, are placed in the controller's frame with their work object and tool,
//! compensated by a [`Compensator`], and written back into the same text.
//!
//! Convention (docs/programs.md): a program's pose is the TCP of its tool in its work object
//! frame, so the pose in the controller's base frame is `wobj · target`. The model's tool link
//! is the tool `model_tool` (flange ← TCP); a target using tool `T` is a pose of the model's
//! tool link `wobj · target · T⁻¹ · model_tool`. Without a `model_tool`, the model's tool link
//! is each target's own tool: `wobj · target`.

mod configuration;
pub mod file;

use std::collections::HashMap;

use anyhow::Context;
use nalgebra::{Isometry3, Translation3};
use robcal_sdk::kinematics::ik::{IkOptions, InverseKinematics, joint_distance};
use robcal_sdk::kinematics::{Chain, rotation_from_fixed_xyz};
use robcal_sdk::model::{CalibratedRange, RangeExcess, describe_excesses};

use configuration::ConfigurationReader;
use robcal_sdk::{
    CompensationRequest, Compensator, Error, Program, ProgramFormat, ProgramFrame, ProgramTarget,
};

/// A frame on the command line: a name the program declares (`tSMR`), a value
/// `x,y,z,rx,ry,rz` (mm; deg, R = Rz(rz)·Ry(ry)·Rx(rx)), or a named value `NAME=x,y,z,rx,ry,rz`
/// that defines or overrides the program's declaration.
#[derive(Debug, Clone, PartialEq)]
pub enum FrameArg {
    /// A frame by name.
    Name(String),
    /// A frame by value.
    Value(Isometry3<f64>),
    /// A named frame with its value.
    Named(String, Isometry3<f64>),
}

impl std::str::FromStr for FrameArg {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let value = |v: &str| -> Result<Isometry3<f64>, String> {
            let numbers: Vec<f64> = v
                .split(',')
                .map(|f| f.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
                .collect::<Option<_>>()
                .ok_or_else(|| format!("`{v}`: expected x,y,z,rx,ry,rz (mm, deg)"))?;
            let [x, y, z, rx, ry, rz] = numbers[..] else {
                return Err(format!(
                    "`{v}`: expected 6 numbers x,y,z,rx,ry,rz (mm, deg), found {}",
                    numbers.len()
                ));
            };
            Ok(Isometry3::from_parts(
                Translation3::new(x, y, z),
                rotation_from_fixed_xyz(rx.to_radians(), ry.to_radians(), rz.to_radians()),
            ))
        };
        let is_name = |n: &str| {
            !n.is_empty()
                && n.chars().all(|c| c.is_alphanumeric() || "_$[]".contains(c))
                && !n.starts_with(|c: char| c.is_ascii_digit() || c == '-')
        };
        if let Some((name, v)) = s.split_once('=') {
            let name = name.trim();
            if !is_name(name) {
                return Err(format!("`{name}` is not a frame name"));
            }
            Ok(FrameArg::Named(name.to_owned(), value(v)?))
        } else if is_name(s.trim()) {
            Ok(FrameArg::Name(s.trim().to_owned()))
        } else {
            value(s).map(FrameArg::Value)
        }
    }
}

/// How a program's targets are placed in the controller's frame.
#[derive(Debug, Clone, Default)]
pub struct ProgramFrames {
    /// `--tool` arguments: named values, and the tool of targets whose program names none
    /// (the last unnamed or by-name argument; default: the flange).
    pub tools: Vec<FrameArg>,
    /// `--wobj` arguments, likewise (default: the controller's base frame).
    pub work_objects: Vec<FrameArg>,
    /// The tool the model's tool link stands for (`None`: each target's own tool).
    pub model_tool: Option<FrameArg>,
}

/// The frames of one kind (tools or work objects): command line first, then the program.
struct Frames<'a> {
    what: &'static str,
    flag: &'static str,
    given: HashMap<String, Isometry3<f64>>,
    declared: &'a [ProgramFrame],
    default: Option<FrameArg>,
}

impl<'a> Frames<'a> {
    fn new(
        what: &'static str,
        flag: &'static str,
        args: &[FrameArg],
        declared: &'a [ProgramFrame],
    ) -> Frames<'a> {
        let mut given = HashMap::new();
        let mut default = None;
        for arg in args {
            match arg {
                FrameArg::Named(name, pose) => {
                    given.insert(name.to_ascii_lowercase(), *pose);
                }
                other => default = Some(other.clone()),
            }
        }
        Frames {
            what,
            flag,
            given,
            declared,
            default,
        }
    }

    fn by_name(&self, name: &str) -> anyhow::Result<Isometry3<f64>> {
        let key = name.to_ascii_lowercase();
        if let Some(pose) = self.given.get(&key) {
            return Ok(*pose);
        }
        if let Some(frame) = self
            .declared
            .iter()
            .find(|f| f.name.eq_ignore_ascii_case(name))
        {
            return Ok(frame.pose);
        }
        anyhow::bail!(
            "{} `{name}` is neither declared in the program nor given with {} \
             {name}=x,y,z,rx,ry,rz or in a file given with --frames",
            self.what,
            self.flag,
        )
    }

    fn resolve(&self, arg: &FrameArg) -> anyhow::Result<Isometry3<f64>> {
        match arg {
            FrameArg::Name(name) => self.by_name(name),
            FrameArg::Value(pose) | FrameArg::Named(_, pose) => Ok(*pose),
        }
    }

    /// The frame a target names, or the default one.
    fn of(&self, name: Option<&str>) -> anyhow::Result<Isometry3<f64>> {
        match (name, &self.default) {
            (Some(name), _) => self.by_name(name),
            (None, Some(arg)) => self.resolve(arg),
            (None, None) => Ok(Isometry3::identity()),
        }
    }
}

/// What became of one target.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TargetReport {
    /// Its name (or instruction, for an inline target).
    pub name: String,
    /// Its line in the program (1-based).
    pub line: usize,
    /// Size of the position correction written (mm), when compensated.
    pub correction_mm: Option<f64>,
    /// Position error the calibrated model predicts for the written target (mm), when
    /// compensated.
    pub predicted_residual_mm: Option<f64>,
    /// `ok`, or why the target was left as it was.
    pub status: String,
    /// How the target (its joints and its position in the controller's frame) lies outside
    /// the calibrated model's `[calibrated_range]`: empty when inside or when the model
    /// records none. A warning: the target is still compensated.
    pub outside_range: Vec<RangeExcess>,
}

impl TargetReport {
    /// Whether it was compensated.
    pub fn ok(&self) -> bool {
        self.status == "ok"
    }
}

/// The compensated program text and a report per target, in program order.
#[derive(Debug, Clone)]
pub struct CompensatedProgram {
    /// The program with every compensated target rewritten; the others as they were.
    pub text: String,
    /// One report per target.
    pub targets: Vec<TargetReport>,
}

/// Where a target is in the controller's frame: controller ← model tool link is
/// `wobj · target · tool_to_model`.
struct Placement {
    wobj: Isometry3<f64>,
    // tool⁻¹ · model_tool: program TCP → model tool link.
    tool_to_model: Isometry3<f64>,
}

/// The models and settings a program is compensated with.
#[derive(Debug, Clone)]
pub struct ProgramCompensation<'a> {
    /// Nominal model (robot TOML text) and its chain (the controller's, in its base frame).
    pub nominal_text: &'a str,
    /// The nominal chain.
    pub nominal: &'a Chain,
    /// Calibrated model (robot TOML text; the real robot in the measuring frame).
    pub calibrated_text: &'a str,
    /// Measuring ← controller.
    pub controller_frame: Isometry3<f64>,
    /// IK seed (model joints, rad / mm; empty: zero).
    pub seed: Vec<f64>,
    /// Largest joint change (rad) between the nominal IK of the programmed target and the
    /// compensated target's joints before it counts as a configuration change.
    pub max_joint_change: f64,
    /// The calibrated model's `[calibrated_range]`, against which targets are flagged.
    pub calibrated_range: Option<&'a CalibratedRange>,
}

/// Compensates every target of `text` (a program in `format`) with `compensator`.
///
/// A target that cannot be compensated (unreachable, a correction beyond the compensator's
/// limit, a configuration change) is left as it was and reported; an unreadable program, or
/// a frame it uses that is not known, is an error.
pub fn compensate_program(
    format: &dyn ProgramFormat,
    format_name: &str,
    text: &str,
    frames: &ProgramFrames,
    compensation: &ProgramCompensation<'_>,
    compensator: &mut dyn Compensator,
) -> anyhow::Result<CompensatedProgram> {
    let program: Program = format.parse(text).map_err(located)?;
    let tools = Frames::new("tool", "--tool", &frames.tools, &program.tools);
    let work_objects = Frames::new(
        "work object",
        "--wobj",
        &frames.work_objects,
        &program.work_objects,
    );
    let model_tool = frames
        .model_tool
        .as_ref()
        .map(|arg| tools.resolve(arg))
        .transpose()
        .context("--model-tool")?;

    let placements: Vec<Placement> = program
        .targets
        .iter()
        .map(|t| {
            let at = |e: anyhow::Error| e.context(format!("line {}: target `{}`", t.line, t.name));
            let wobj = work_objects.of(t.work_object.as_deref()).map_err(at)?;
            let tool_to_model = match &model_tool {
                None => Isometry3::identity(),
                Some(model) => tools.of(t.tool.as_deref()).map_err(at)?.inverse() * model,
            };
            Ok(Placement {
                wobj,
                tool_to_model,
            })
        })
        .collect::<anyhow::Result<_>>()?;
    let in_controller: Vec<Isometry3<f64>> = program
        .targets
        .iter()
        .zip(&placements)
        .map(|(t, p)| p.wobj * t.pose * p.tool_to_model)
        .collect();

    let reader = ConfigurationReader {
        format,
        format_name,
        nominal: compensation.nominal_text,
    };
    let nominal_joints = nominal_ik(compensation, &reader, &program.targets, &in_controller)?;

    let kinds = compensation.nominal.joint_kinds();
    let mut replacements = Vec::new();
    let mut reports = Vec::with_capacity(program.targets.len());
    let mut previous = compensation.seed.clone();
    for (id, (((target, placement), pose), nominal)) in program
        .targets
        .iter()
        .zip(&placements)
        .zip(&in_controller)
        .zip(&nominal_joints)
        .enumerate()
    {
        // One request per target, its IK started from the programmed target's joints in the
        // program's configuration, so the compensated target stays in it.
        let outcome = nominal.clone().and_then(|joints| {
            let seed = joints.clone().unwrap_or_else(|| previous.clone());
            let request = CompensationRequest {
                nominal: compensation.nominal_text.to_owned(),
                calibrated: compensation.calibrated_text.to_owned(),
                targets: vec![compensation.controller_frame * pose],
                seed,
                controller_frame: Some(compensation.controller_frame),
            };
            let mut results = compensator
                .compensate(&request)
                .map_err(|e| format!("compensation failed: {e}"))?;
            let c = match results.pop() {
                Some(result) if results.is_empty() => result.map_err(|e| e.to_string())?,
                _ => return Err("the compensator returned no single result".into()),
            };
            configuration_kept(target, joints.as_deref(), &c.joints, compensation)?;
            let reading = reader
                .read(target, vec![c.joints.clone()])
                .map_err(|e| format!("{e:#}"))?;
            if let (Some(named), [found]) = (&reading.named, &reading.solutions[..])
                && !found.matches
            {
                return Err(format!(
                    "configuration change: the compensated target's joints have \
                     configuration {}, the program {named}",
                    found.configuration
                ));
            }
            position_only_kept(target, placement, &c.pose)?;
            previous.clone_from(&c.joints);
            Ok(c)
        });
        // Where the calibration holds: the joints the robot will take (else the programmed
        // target's) and the position of the model's tool link.
        let joints = match (&outcome, nominal) {
            (Ok(c), _) => Some(c.joints.clone()),
            (Err(_), Ok(q)) => q.clone(),
            _ => None,
        };
        let outside_range = compensation
            .calibrated_range
            .map_or_else(Vec::new, |range| {
                let position = nalgebra::Point3::from(pose.translation.vector);
                range.excesses(&kinds, joints.as_deref(), Some(&position))
            });
        let report = match outcome {
            Ok(c) => {
                replacements.push((
                    id,
                    placement.wobj.inverse() * c.pose * placement.tool_to_model.inverse(),
                ));
                TargetReport {
                    name: target.name.clone(),
                    line: target.line,
                    correction_mm: Some(c.correction),
                    predicted_residual_mm: Some(c.predicted_residual),
                    status: "ok".into(),
                    outside_range,
                }
            }
            Err(reason) => TargetReport {
                name: target.name.clone(),
                line: target.line,
                correction_mm: None,
                predicted_residual_mm: None,
                status: reason,
                outside_range,
            },
        };
        reports.push(report);
    }
    let text = format.write(text, &replacements).map_err(located)?;
    Ok(CompensatedProgram {
        text,
        targets: reports,
    })
}

/// The nominal IK of each programmed target (controller frame), warm-started from the previous
/// one as the compensator does: `Ok(None)` where it fails (the compensator says why). When the
/// target's configuration data names a configuration, the solution has it as its format reads
/// it: the warm start's when it has, else the nearest of the other branches; `Err` when none
/// has. Configuration data the format cannot interpret is an error of the whole program.
fn nominal_ik(
    compensation: &ProgramCompensation<'_>,
    reader: &ConfigurationReader<'_>,
    program: &[ProgramTarget],
    targets: &[Isometry3<f64>],
) -> anyhow::Result<Vec<Result<Option<Vec<f64>>, String>>> {
    let n = compensation.nominal.joint_count();
    let seed = if compensation.seed.len() == n {
        compensation.seed.clone()
    } else {
        vec![0.0; n]
    };
    let mut ik = InverseKinematics::new(compensation.nominal, &[], &IkOptions::default());
    let mut warm = seed.clone();
    let mut solved = Vec::with_capacity(targets.len());
    for (pose, target) in targets.iter().zip(program) {
        let q = ik
            .solve(pose, &warm)
            .or_else(|_| ik.solve(pose, &seed))
            .ok();
        let chain = compensation.nominal;
        let q = in_configuration(&mut ik, chain, reader, target, pose, q, &warm)?;
        if let Ok(Some(q)) = &q {
            warm.clone_from(q);
        }
        solved.push(q);
    }
    Ok(solved)
}

/// `q` when `target`'s configuration data names no configuration or `q` has it, else the
/// solution that has it nearest `warm`, among the branches of `pose`.
fn in_configuration(
    ik: &mut InverseKinematics,
    chain: &Chain,
    reader: &ConfigurationReader<'_>,
    target: &ProgramTarget,
    pose: &Isometry3<f64>,
    q: Option<Vec<f64>>,
    warm: &[f64],
) -> anyhow::Result<Result<Option<Vec<f64>>, String>> {
    let known: Vec<Vec<f64>> = q.iter().cloned().collect();
    let first = reader.read(target, known.clone())?;
    let Some(named) = first.named else {
        return Ok(Ok(q));
    };
    let found = first.solutions.into_iter().next();
    if let (Some(q), Some(found)) = (&q, &found)
        && found.matches
    {
        return Ok(Ok(Some(q.clone())));
    }
    let candidates = configuration::branches(ik, chain, pose, warm, &known);
    let reading = reader.read(target, candidates.clone())?;
    let best = candidates
        .into_iter()
        .zip(&reading.solutions)
        .filter(|(_, s)| s.matches)
        .map(|(c, _)| c)
        .min_by(|a, b| joint_distance(a, warm).total_cmp(&joint_distance(b, warm)));
    Ok(match (best, found) {
        (Some(s), _) => Ok(Some(s)),
        (None, Some(found)) => Err(format!(
            "no inverse kinematics solution has the program's configuration {named} (the \
             nearest has {})",
            found.configuration
        )),
        (None, None) => Ok(None),
    })
}

/// The largest turn (rad) a compensation may give a target whose format writes only its
/// position (three number spans, e.g. offsets from another target): below what a quaternion
/// written with 9 decimals resolves.
const POSITION_ONLY_TURN: f64 = 1e-9;

/// A target that carries only a position (its format gives three number spans) cannot take an
/// orientation correction: `compensated` (controller frame, model tool link) must keep the
/// programmed orientation.
fn position_only_kept(
    target: &ProgramTarget,
    placement: &Placement,
    compensated: &Isometry3<f64>,
) -> Result<(), String> {
    if target.spans.len() != 3 {
        return Ok(());
    }
    let written = placement.wobj.inverse() * compensated * placement.tool_to_model.inverse();
    let turn = written.rotation.angle_to(&target.pose.rotation);
    if turn > POSITION_ONLY_TURN {
        return Err(format!(
            "not compensable: the compensation turns the target by {:.6}°, and its numbers \
             (offsets from another target) carry a position only",
            turn.to_degrees()
        ));
    }
    Ok(())
}

/// A configuration change: a joint of the compensated target moves more than the limit from
/// the nominal IK of the programmed one (a small correction moves joints little; a jump is
/// another wrist, elbow or shoulder solution).
fn configuration_kept(
    target: &ProgramTarget,
    nominal: Option<&[f64]>,
    compensated: &[f64],
    compensation: &ProgramCompensation<'_>,
) -> Result<(), String> {
    let Some(nominal) = nominal else {
        return Ok(());
    };
    let kinds = compensation.nominal.joint_kinds();
    for (j, ((a, b), kind)) in nominal.iter().zip(compensated).zip(kinds).enumerate() {
        if kind == robcal_sdk::kinematics::JointKind::Revolute
            && (a - b).abs() > compensation.max_joint_change
        {
            return Err(format!(
                "configuration change: joint {} moves {:.1}° from the programmed target's \
                 ({:.1}° → {:.1}°; limit {:.1}°, configuration {})",
                j + 1,
                (b - a).abs().to_degrees(),
                a.to_degrees(),
                b.to_degrees(),
                compensation.max_joint_change.to_degrees(),
                target.configuration
            ));
        }
    }
    Ok(())
}

/// A format's `line:column: …` error as it reads after the file name.
fn located(e: Error) -> anyhow::Error {
    match e {
        Error::Invalid(m) => anyhow::anyhow!("{m}"),
        other => anyhow::anyhow!("{other}"),
    }
}

/// The per-target report as the text of `path`: JSON for a `.json` path, CSV otherwise.
pub fn report_text(path: &std::path::Path, targets: &[TargetReport]) -> anyhow::Result<String> {
    let is_json = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    if is_json {
        return Ok(serde_json::to_string_pretty(targets)? + "\n");
    }
    let mut writer = csv::Writer::from_writer(Vec::new());
    writer.write_record([
        "name",
        "line",
        "correction_mm",
        "predicted_residual_mm",
        "outside_range",
        "status",
    ])?;
    let number = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.6}"));
    for t in targets {
        writer.write_record([
            t.name.clone(),
            t.line.to_string(),
            number(t.correction_mm),
            number(t.predicted_residual_mm),
            describe_excesses(&t.outside_range),
            t.status.clone(),
        ])?;
    }
    Ok(String::from_utf8(writer.into_inner()?)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use robcal_sdk::model::RobotModelFile;
    use robcal_sdk::{
        CompensatedTarget, ConfigurationReading, ConfigurationRequest, Result as SdkResult,
        SolutionConfiguration,
    };

    const IRB2000: &str = include_str!("../../configs/robots/irb2000.toml");
    /// Axis 1 at 17°, 4 at 29°, 5 at 34°, 6 at 11°: configuration `0,0`.
    const JOINTS: [f64; 6] = [0.3, 0.2, 0.1, 0.5, 0.6, 0.2];

    /// The quadrants ⌊q / 90°⌋ of joints 4 and 6, the test formats' configuration notation.
    fn quadrants(q: &[f64]) -> String {
        let quadrant = |v: f64| (v / std::f64::consts::FRAC_PI_2).floor();
        format!("{},{}", quadrant(q[3]), quadrant(q[5]))
    }

    /// One target at the given pose, with the given configuration data: `a,b` names the
    /// quadrants of joints 4 and 6, the empty text none; other text is not read.
    struct OneTarget(Isometry3<f64>, &'static str);

    impl ProgramFormat for OneTarget {
        fn extensions(&self) -> SdkResult<Vec<String>> {
            Ok(vec!["one".into()])
        }

        fn configurations(
            &self,
            request: &ConfigurationRequest,
        ) -> SdkResult<Vec<SdkResult<ConfigurationReading>>> {
            Ok(request
                .targets
                .iter()
                .map(|t| match t.configuration.as_str() {
                    "" => Ok(ConfigurationReading::default()),
                    c if c.contains(',') => Ok(ConfigurationReading {
                        named: Some(c.to_owned()),
                        solutions: t
                            .solutions
                            .iter()
                            .map(|q| SolutionConfiguration {
                                configuration: quadrants(q),
                                matches: quadrants(q) == c,
                            })
                            .collect(),
                    }),
                    c => Err(Error::Invalid(format!("`{c}`: expected two quadrants a,b"))),
                })
                .collect())
        }

        fn parse(&self, _: &str) -> SdkResult<Program> {
            Ok(Program {
                targets: vec![ProgramTarget {
                    name: "p1".into(),
                    line: 7,
                    column: 1,
                    spans: Vec::new(),
                    pose: self.0,
                    configuration: self.1.into(),
                    tool: None,
                    work_object: None,
                }],
                ..Program::default()
            })
        }

        fn write(&self, text: &str, replacements: &[(usize, Isometry3<f64>)]) -> SdkResult<String> {
            Ok(format!("{text}{}", replacements.len()))
        }
    }

    /// Returns each target unchanged, with the joints of the other wrist (the same pose).
    struct FlippedWrist;

    impl Compensator for FlippedWrist {
        fn compensate(
            &mut self,
            request: &CompensationRequest,
        ) -> SdkResult<Vec<SdkResult<CompensatedTarget>>> {
            let [q1, q2, q3, q4, q5, q6] = JOINTS;
            let pi = std::f64::consts::PI;
            Ok(request
                .targets
                .iter()
                .map(|t| {
                    Ok(CompensatedTarget {
                        pose: *t,
                        joints: vec![q1, q2, q3, q4 + pi, -q5, q6 + pi],
                        predicted_residual: 0.0,
                        correction: 0.0,
                        iterations: 1,
                    })
                })
                .collect())
        }
    }

    fn compensation<'a>(model: &'a RobotModelFile) -> ProgramCompensation<'a> {
        ProgramCompensation {
            nominal_text: IRB2000,
            nominal: model.chain(),
            calibrated_text: IRB2000,
            controller_frame: Isometry3::identity(),
            seed: Vec::new(),
            // Only the configuration data decides here.
            max_joint_change: 2.0 * std::f64::consts::TAU,
            calibrated_range: None,
        }
    }

    #[test]
    fn a_compensated_target_in_another_configuration_is_refused_and_left_as_it_was() {
        let model = RobotModelFile::from_toml(IRB2000, "irb2000.toml").unwrap();
        let pose = model.chain().forward(&JOINTS, &[]);
        let format = OneTarget(pose, "0,0");
        let result = compensate_program(
            &format,
            "one",
            "text",
            &ProgramFrames::default(),
            &compensation(&model),
            &mut FlippedWrist,
        )
        .unwrap();
        assert_eq!(result.text, "text0", "nothing is replaced");
        assert_eq!(result.targets[0].line, 7);
        assert_eq!(
            result.targets[0].status,
            "configuration change: the compensated target's joints have configuration 2,2, \
             the program 0,0"
        );
    }

    #[test]
    fn configuration_data_the_format_cannot_read_is_an_error_naming_the_target() {
        let model = RobotModelFile::from_toml(IRB2000, "irb2000.toml").unwrap();
        let pose = model.chain().forward(&JOINTS, &[]);
        let err = compensate_program(
            &OneTarget(pose, "left"),
            "one",
            "text",
            &ProgramFrames::default(),
            &compensation(&model),
            &mut FlippedWrist,
        )
        .unwrap_err();
        assert_eq!(
            format!("{err:#}"),
            "7: target `p1`: `left`: expected two quadrants a,b"
        );
    }

    #[test]
    fn a_reading_for_other_solutions_than_asked_is_an_error_naming_the_format() {
        let model = RobotModelFile::from_toml(IRB2000, "irb2000.toml").unwrap();
        let pose = model.chain().forward(&JOINTS, &[]);
        // `-2,-2` is not the warm start's: the format is asked about the other branches.
        let err = compensate_program(
            &Altered(OneTarget(pose, "-2,-2"), Alteration::OneAnswer),
            "one-answer",
            "text",
            &ProgramFrames::default(),
            &compensation(&model),
            &mut FlippedWrist,
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.starts_with("program format `one-answer` read 1 configurations for the "),
            "{err}"
        );
        assert!(err.ends_with("solutions of target `p1` (line 7)"), "{err}");
    }

    /// What [`Altered`] changes in [`OneTarget`].
    #[derive(Clone, Copy, PartialEq)]
    enum Alteration {
        /// The target's format writes only its position (three number spans, as offsets from
        /// another target).
        PositionOnly,
        /// The format answers for one solution whatever it is asked.
        OneAnswer,
    }

    /// [`OneTarget`] with one [`Alteration`].
    struct Altered(OneTarget, Alteration);

    impl ProgramFormat for Altered {
        fn extensions(&self) -> SdkResult<Vec<String>> {
            self.0.extensions()
        }

        fn configurations(
            &self,
            request: &ConfigurationRequest,
        ) -> SdkResult<Vec<SdkResult<ConfigurationReading>>> {
            let mut readings = self.0.configurations(request)?;
            if self.1 == Alteration::OneAnswer {
                for reading in readings.iter_mut().flatten() {
                    reading.solutions.truncate(1);
                }
            }
            Ok(readings)
        }

        fn parse(&self, text: &str) -> SdkResult<Program> {
            let mut program = self.0.parse(text)?;
            if self.1 == Alteration::PositionOnly {
                program.targets[0].spans = vec![(0, 1), (2, 3), (4, 5)];
            }
            Ok(program)
        }

        fn write(&self, text: &str, replacements: &[(usize, Isometry3<f64>)]) -> SdkResult<String> {
            self.0.write(text, replacements)
        }
    }

    /// Moves each target 0.3 mm along x and turns it by `.0` rad about its z, at [`JOINTS`].
    struct Turning(f64);

    impl Compensator for Turning {
        fn compensate(
            &mut self,
            request: &CompensationRequest,
        ) -> SdkResult<Vec<SdkResult<CompensatedTarget>>> {
            let turn = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, self.0);
            Ok(request
                .targets
                .iter()
                .map(|t| {
                    let mut pose = Isometry3::translation(0.3, 0.0, 0.0) * t;
                    pose.rotation *= turn;
                    Ok(CompensatedTarget {
                        pose,
                        joints: JOINTS.to_vec(),
                        predicted_residual: 0.0,
                        correction: 0.3,
                        iterations: 1,
                    })
                })
                .collect())
        }
    }

    #[test]
    fn a_target_that_carries_a_position_only_takes_no_orientation_correction() {
        let model = RobotModelFile::from_toml(IRB2000, "irb2000.toml").unwrap();
        let pose = model.chain().forward(&JOINTS, &[]);
        let format = Altered(OneTarget(pose, "0,0"), Alteration::PositionOnly);
        let run = |turn: f64| {
            compensate_program(
                &format,
                "one",
                "text",
                &ProgramFrames::default(),
                &compensation(&model),
                &mut Turning(turn),
            )
            .unwrap()
        };
        let result = run(1e-3);
        assert_eq!(result.text, "text0", "nothing is replaced");
        assert_eq!(
            result.targets[0].status,
            "not compensable: the compensation turns the target by 0.057296°, and its numbers \
             (offsets from another target) carry a position only"
        );
        // A position correction is written.
        let result = run(0.0);
        assert_eq!(result.text, "text1");
        assert!(result.targets[0].ok(), "{}", result.targets[0].status);
    }

    #[test]
    fn the_programs_configuration_picks_the_inverse_kinematics_solution() {
        let model = RobotModelFile::from_toml(IRB2000, "irb2000.toml").unwrap();
        let compensation = compensation(&model);
        let pose = model.chain().forward(&JOINTS, &[]);
        let pi = std::f64::consts::PI;
        let solve = |text: &'static str| {
            let format = OneTarget(pose, text);
            let reader = ConfigurationReader {
                format: &format,
                format_name: "one",
                nominal: IRB2000,
            };
            let program = format.parse("").unwrap();
            nominal_ik(&compensation, &reader, &program.targets, &[pose]).unwrap()[0].clone()
        };
        for (text, q4, q5, q6) in [
            ("0,0", JOINTS[3], JOINTS[4], JOINTS[5]),
            ("-2,-2", JOINTS[3] - pi, -JOINTS[4], JOINTS[5] - pi),
            ("", JOINTS[3], JOINTS[4], JOINTS[5]),
        ] {
            let q = solve(text).unwrap().unwrap();
            let expected = [JOINTS[0], JOINTS[1], JOINTS[2], q4, q5, q6];
            assert!(joint_distance(&q, &expected) < 1e-6, "{text}: {q:?}");
        }
        assert_eq!(
            solve("0,4").unwrap_err(),
            "no inverse kinematics solution has the program's configuration 0,4 (the nearest \
             has 0,0)"
        );
    }

    #[test]
    fn frame_arguments_are_names_values_or_both() {
        assert_eq!(
            "tSMR".parse::<FrameArg>(),
            Ok(FrameArg::Name("tSMR".into()))
        );
        let FrameArg::Value(v) = "1,2,3,0,90,0".parse::<FrameArg>().unwrap() else {
            panic!("a value")
        };
        assert_eq!(v.translation.vector.z, 3.0);
        let FrameArg::Named(name, pose) = "t1=0,0,100,0,0,0".parse::<FrameArg>().unwrap() else {
            panic!("a named value")
        };
        assert_eq!((name.as_str(), pose.translation.vector.z), ("t1", 100.0));
        let err = "1,2,3".parse::<FrameArg>().unwrap_err();
        assert!(err.contains("expected 6 numbers"), "{err}");
        assert!("t=1,x,3,0,0,0".parse::<FrameArg>().is_err());
    }

    #[test]
    fn frames_come_from_the_command_line_then_the_program() {
        let declared = [ProgramFrame {
            name: "wTable".into(),
            pose: Isometry3::translation(100.0, 0.0, 0.0),
            line: 3,
        }];
        let frames = Frames::new(
            "work object",
            "--wobj",
            &["wTable=0,50,0,0,0,0".parse().unwrap()],
            &declared,
        );
        assert_eq!(
            frames.of(Some("WTABLE")).unwrap().translation.vector.y,
            50.0
        );
        assert_eq!(frames.of(None).unwrap(), Isometry3::identity());
        let err = frames.of(Some("wOther")).unwrap_err().to_string();
        assert_eq!(
            err,
            "work object `wOther` is neither declared in the program nor given with --wobj \
             wOther=x,y,z,rx,ry,rz or in a file given with --frames"
        );
        let frames = Frames::new("tool", "--tool", &["wTable".parse().unwrap()], &declared);
        assert_eq!(frames.of(None).unwrap().translation.vector.x, 100.0);
    }
}
