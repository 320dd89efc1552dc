//! URDF chain → robcal robot model: one `steps` link per URDF joint between a base and a tip
//! link, a six-parameter base link `B` and a three-parameter tool point `T`.
//!
//! A URDF joint's frame is `origin · motion(q)`, with origin = Trans(xyz)·Rz(yaw)·Ry(pitch)·
//! Rx(roll) and the motion a rotation about (or translation along) the unit axis `a`. Its
//! robcal link is, in order:
//!
//! - `Tx Ty Tz yaw pitch roll`: the origin (mm, deg), never identified;
//! - `axis_Rz axis_Ry`: fixed rotations bringing z onto `a` (only those that are non-zero);
//! - `dTx dTy dRx dRy`: error steps (value 0) in the joint's axis frame, translations and
//!   rotations perpendicular to the axis (`dRx dRy` only for a prismatic joint);
//! - `theta` (Rz) or `d` (Tz): the joint step, whose value is the joint offset;
//! - `axis_Ry_back axis_Rz_back`: the inverse alignment, so that the next origin is written in
//!   the URDF child frame as before.
//!
//! A fixed joint is its origin steps only. The tool link `T` is the measured point in the tip
//! link's frame (mm): its nominal value is given to the import or zero, and the error
//! parameters are chosen for a point off the last moving joint's axis, as every real tool point
//! is, so that the axis tilts of that joint are kept.

use std::collections::HashMap;

use anyhow::{Context, bail};
use nalgebra::{DMatrix, Isometry3, Point3, Vector3};
use rand::{Rng, SeedableRng};
use robcal_sdk::kinematics::{JointKind, StepKind, identifiability};
use robcal_sdk::model::RobotModelFile;

use super::origin::joint_origin;
use super::parse::{Urdf, UrdfJoint, UrdfJointType};

/// Which steps of an imported model carry an error parameter δ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ErrorRule {
    /// Base (6), for every moving joint after the first the perpendicular translations and
    /// rotations of its axis frame and its offset, tool point (3); then the parameters the
    /// chain cannot tell from earlier ones are dropped.
    Full,
    /// Base (6), the offsets of the moving joints after the first, tool point (3); then the
    /// parameters the chain cannot tell from earlier ones are dropped.
    Offsets,
}

impl ErrorRule {
    /// The name used on the command line and in the model's description.
    pub fn as_str(self) -> &'static str {
        match self {
            ErrorRule::Full => "full",
            ErrorRule::Offsets => "offsets",
        }
    }
}

/// One step of an imported link, in file units (mm, deg).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct StepDraft {
    pub name: &'static str,
    pub kind: StepKind,
    pub value: f64,
    /// Whether the step is an error-parameter candidate under the `full` rule.
    pub full: bool,
    /// Whether it is one under the `offsets` rule.
    pub offsets: bool,
}

/// One imported link: a URDF joint of the chain.
#[derive(Debug, Clone)]
pub(crate) struct LinkDraft<'u> {
    /// The model's link name (the joint name, made a valid link name).
    pub name: String,
    /// The URDF joint.
    pub joint: &'u UrdfJoint,
    pub steps: Vec<StepDraft>,
    /// Joint kind, index of the joint step, limits (deg or mm).
    pub motion: Option<(JointKind, usize, (f64, f64))>,
}

/// The imported model, its TOML text and the candidates dropped as redundant.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The model as robot TOML.
    pub toml: String,
    /// The same, parsed.
    pub model: RobotModelFile,
    /// Error-parameter candidates of the rule that the chain cannot tell from earlier ones.
    pub dropped: Vec<String>,
    /// The point off the last moving joint's axis the parameters were chosen for, in the tip
    /// link's frame (mm).
    pub probe: Vector3<f64>,
    /// Kept parameters that the nominal tool point cannot determine (it lies on an axis):
    /// data measured at that point leave them to `identify`'s selection.
    pub blind: Vec<String>,
}

/// A URDF joint name as a robcal link name (no dots or white space).
pub(crate) fn link_name(joint: &str) -> String {
    joint
        .chars()
        .map(|c| {
            if c == '.' || c.is_whitespace() {
                '_'
            } else {
                c
            }
        })
        .collect()
}

/// Base and tool link names of an imported model.
pub(crate) const BASE: &str = "B";
pub(crate) const TOOL: &str = "T";

fn step(name: &'static str, kind: StepKind, value: f64) -> StepDraft {
    StepDraft {
        name,
        kind,
        value,
        full: false,
        offsets: false,
    }
}

/// The links of the chain's joints, nominal values from the URDF, candidates marked. The first
/// moving joint gets no candidates: everything about its placement is covered by the base.
pub(crate) fn links<'u>(
    urdf: &Urdf,
    chain: &[&'u UrdfJoint],
) -> anyhow::Result<Vec<LinkDraft<'u>>> {
    use StepKind::*;
    let mut out: Vec<LinkDraft<'u>> = Vec::new();
    let mut names: HashMap<String, &str> = HashMap::new();
    let mut first_moving = true;
    for &j in chain {
        let what = format!("{}: joint `{}`", j.at, j.name);
        if let Some(m) = &j.mimic {
            bail!(
                "{what} mimics joint `{m}`: robcal's joints are independent, so a mimic joint cannot be part of the chain"
            );
        }
        let name = link_name(&j.name);
        if name.is_empty() || name == BASE || name == TOOL {
            bail!(
                "{what}: its link name `{name}` is taken by the model's base `{BASE}` or tool `{TOOL}` link; rename the joint"
            );
        }
        if let Some(other) = names.insert(name.clone(), &j.name) {
            bail!(
                "{what}: joints `{other}` and `{}` both become link `{name}` (dots and spaces are replaced by `_`); rename one",
                j.name
            );
        }
        let [x, y, z] = j.xyz.map(|v| v * 1000.0);
        let [roll, pitch, yaw] = j.rpy.map(f64::to_degrees);
        let mut steps = vec![
            step("Tx", Tx, x),
            step("Ty", Ty, y),
            step("Tz", Tz, z),
            step("yaw", Rz, yaw),
            step("pitch", Ry, pitch),
            step("roll", Rx, roll),
        ];
        let kind = match j.kind {
            UrdfJointType::Fixed => None,
            UrdfJointType::Revolute | UrdfJointType::Continuous => Some(JointKind::Revolute),
            UrdfJointType::Prismatic => Some(JointKind::Prismatic),
            other => bail!(
                "{what} is {}: only revolute, continuous, prismatic and fixed joints make a serial chain",
                other.as_str()
            ),
        };
        let mut motion = None;
        if let Some(kind) = kind {
            let limits = match (j.kind, j.limits) {
                (UrdfJointType::Continuous, _) => (-180.0, 180.0),
                (_, None) => bail!(
                    "{what}: a {} joint needs <limit lower=\"…\" upper=\"…\"/>",
                    j.kind.as_str()
                ),
                (_, Some((lo, hi))) => {
                    let unit = if kind == JointKind::Revolute {
                        "rad"
                    } else {
                        "m"
                    };
                    if lo >= hi {
                        bail!(
                            "{what}: <limit lower=\"{lo}\" upper=\"{hi}\">: lower must be below upper ({unit})"
                        );
                    }
                    match kind {
                        JointKind::Revolute => (lo.to_degrees(), hi.to_degrees()),
                        JointKind::Prismatic => (lo * 1000.0, hi * 1000.0),
                    }
                }
            };
            let [ax, ay, az] = j.axis;
            let elevation = ax.hypot(ay).atan2(az).to_degrees();
            let azimuth = if ax.hypot(ay) > 0.0 {
                ay.atan2(ax).to_degrees()
            } else {
                0.0
            };
            if azimuth != 0.0 {
                steps.push(step("axis_Rz", Rz, azimuth));
            }
            if elevation != 0.0 {
                steps.push(step("axis_Ry", Ry, elevation));
            }
            let candidate = !first_moving;
            let error = |name, kind| StepDraft {
                full: candidate,
                ..step(name, kind, 0.0)
            };
            if kind == JointKind::Revolute {
                steps.push(error("dTx", Tx));
                steps.push(error("dTy", Ty));
            }
            steps.push(error("dRx", Rx));
            steps.push(error("dRy", Ry));
            let (joint_name, joint_kind) = match kind {
                JointKind::Revolute => ("theta", Rz),
                JointKind::Prismatic => ("d", Tz),
            };
            let index = steps.len();
            steps.push(StepDraft {
                full: candidate,
                offsets: candidate,
                ..step(joint_name, joint_kind, 0.0)
            });
            if elevation != 0.0 {
                steps.push(step("axis_Ry_back", Ry, -elevation));
            }
            if azimuth != 0.0 {
                steps.push(step("axis_Rz_back", Rz, -azimuth));
            }
            motion = Some((kind, index, limits));
            first_moving = false;
        }
        out.push(LinkDraft {
            name,
            joint: j,
            steps,
            motion,
        });
    }
    if first_moving {
        bail!(
            "{}: the chain has no moving joint (only fixed ones): nothing to calibrate",
            urdf.file
        );
    }
    Ok(out)
}

/// A TOML string literal.
fn quote(s: &str) -> String {
    toml::Value::String(s.to_owned()).to_string()
}

/// A TOML float that reads back as the same f64.
fn num(v: f64) -> String {
    format!("{v:?}")
}

const BASE_STEPS: [&str; 6] = ["Tx", "Ty", "Tz", "Rx", "Ry", "Rz"];
const TOOL_STEPS: [&str; 3] = ["Tx", "Ty", "Tz"];

/// The model's TOML with exactly the parameters `identified` (by `<link>.<step>`) carrying a δ.
fn write_toml(
    header: &[String],
    robot: &str,
    description: &str,
    links: &[LinkDraft<'_>],
    tool: Vector3<f64>,
    identified: &dyn Fn(&str, &str) -> bool,
) -> String {
    let mut out = String::new();
    for line in header {
        out.push_str(&format!("# {line}\n"));
    }
    out.push_str(&format!(
        "name = {}\ndescription = {}\n",
        quote(robot),
        quote(description)
    ));
    let frame = |out: &mut String, name: &str, steps: &[&str], values: &str, comment: &str| {
        let ids: Vec<String> = steps
            .iter()
            .filter(|s| identified(name, s))
            .map(|s| quote(s))
            .collect();
        out.push_str(&format!(
            "\n# {comment}\n[[links]]\nname = {}\nconvention = \"frame\"\n{values}identify = [{}]\n",
            quote(name),
            ids.join(", ")
        ));
    };
    frame(
        &mut out,
        BASE,
        &BASE_STEPS,
        "",
        "Where the base link sits in the measuring frame (identified; `robcal export urdf` writes it as a fixed joint).",
    );
    for l in links {
        let j = l.joint;
        out.push_str(&format!(
            "\n# URDF joint `{}` ({}): parent `{}`, child `{}`.\n[[links]]\nname = {}\nconvention = \"steps\"\nsteps = [\n",
            j.name,
            j.kind.as_str(),
            j.parent,
            j.child,
            quote(&l.name)
        ));
        for s in &l.steps {
            let id = if identified(&l.name, s.name) {
                ", identify = true"
            } else {
                ""
            };
            let named = if s.name == s.kind.as_str() {
                String::new()
            } else {
                format!(", name = {}", quote(s.name))
            };
            out.push_str(&format!(
                "    {{ kind = \"{}\"{named}, value = {}{id} }},\n",
                s.kind.as_str(),
                num(s.value)
            ));
        }
        out.push_str("]\n");
        if let Some((kind, index, (lo, hi))) = l.motion {
            let kind = match kind {
                JointKind::Revolute => "revolute",
                JointKind::Prismatic => "prismatic",
            };
            out.push_str(&format!(
                "joint = {{ kind = \"{kind}\", step = {}, limits = [{}, {}] }}\n",
                quote(l.steps[index].name),
                num(lo),
                num(hi)
            ));
        }
    }
    let tip = links.last().map_or("", |l| l.joint.child.as_str());
    frame(
        &mut out,
        TOOL,
        &TOOL_STEPS,
        &format!(
            "Tx = {}\nTy = {}\nTz = {}\n",
            num(tool.x),
            num(tool.y),
            num(tool.z)
        ),
        &format!(
            "The tool point: the measured point in the frame of link `{tip}` (identified; `robcal export urdf` writes it as a fixed joint)."
        ),
    );
    out
}

/// Poses over which redundancy is judged: joints drawn uniformly within their limits.
const POSES: usize = 60;

/// A candidate is dropped when, columns scaled to unit norm, it would leave the smallest
/// singular value of the kept set below this share of the largest: such a direction is
/// either redundant or so weak that the data could not determine it.
const WEAKEST: f64 = 1e-4;

/// RMS motion of the point (mm per mm or per rad) below which a parameter does not move it.
const STILL: f64 = 1e-6;

/// Order in which candidates are offered to the minimal set: base, tool point, then per link
/// the joint offset, the axis tilts and the axis shifts. Of parameters the chain cannot tell
/// apart, the one offered first is kept.
fn preference(name: &str) -> (u8, u8) {
    let (link, step) = name.split_once('.').unwrap_or((name, ""));
    let group = match link {
        BASE => 0,
        TOOL => 1,
        _ => 2,
    };
    let within = match step {
        "theta" | "d" => 0,
        "dRx" | "dRy" => 1,
        _ => 2,
    };
    (group, within)
}

/// Distances (mm) of the probe point from where the last moving joint's axis passes its frame:
/// along the axis and across it in two directions, unequal so that the point is in general
/// position (on no axis or symmetry plane of the wrist).
const PROBE_ALONG: f64 = 100.0;
const PROBE_ACROSS: [f64; 2] = [100.0, 50.0];

/// A point in the tip link's frame (mm) off the axis of the chain's last moving joint: the
/// tool point the parameters are chosen for, whatever the nominal one. A point on that axis (the
/// flange centre, where a stock URDF's tip usually is) hides the joint's axis tilts, which any
/// real tool point off the axis sees.
fn probe(links: &[LinkDraft<'_>]) -> Vector3<f64> {
    let last = links
        .iter()
        .rposition(|l| l.motion.is_some())
        .expect("links() refuses a chain without a moving joint");
    // The tip in the last moving joint's child frame, where its axis passes through the origin.
    let tip = links[last + 1..]
        .iter()
        .fold(Isometry3::identity(), |t, l| t * joint_origin(l.joint));
    let to_tip = tip.inverse();
    let axis = to_tip.rotation * Vector3::from(links[last].joint.axis).normalize();
    let least = axis.iamin();
    let u = axis.cross(&Vector3::ith(least, 1.0)).normalize();
    let v = axis.cross(&u);
    let on_axis = to_tip * Point3::origin();
    on_axis.coords + axis * PROBE_ALONG + u * PROBE_ACROSS[0] + v * PROBE_ACROSS[1]
}

/// Names of the error parameters that raise the rank of the position Jacobian stacked over
/// random poses, in [`preference`] order.
fn minimal(model: &RobotModelFile) -> Vec<String> {
    let chain = model.chain();
    let limits = chain.joint_limits();
    let names = model.parameter_names();
    let mut order: Vec<usize> = (0..names.len()).collect();
    // Stable: chain order within one preference class.
    order.sort_by_key(|&i| preference(&names[i]));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut jacobian = DMatrix::zeros(3 * POSES, names.len());
    for p in 0..POSES {
        let q: Vec<f64> = limits
            .iter()
            .map(|&(lo, hi)| rng.random_range(lo..hi))
            .collect();
        let (_, j) = chain.parameter_jacobian(&q, &[]);
        for (col, &i) in order.iter().enumerate() {
            jacobian
                .view_mut((3 * p, col), (3, 1))
                .copy_from(&j.view((0, i), (3, 1)));
        }
    }
    // A parameter that does not move the point at all (a rotation about an axis through it)
    // has a column of rounding noise, which unit-norm scaling would make look independent.
    let moving: Vec<usize> = (0..names.len())
        .filter(|&c| jacobian.column(c).norm() / (POSES as f64).sqrt() > STILL)
        .collect();
    let jacobian = jacobian.select_columns(&moving);
    let ordered: Vec<String> = moving.iter().map(|&c| names[order[c]].clone()).collect();
    let (kept, _) = identifiability::minimal_set_with_tolerance(&jacobian, &ordered, WEAKEST);
    kept.into_iter().map(|i| ordered[i].clone()).collect()
}

/// Builds the robot model of the URDF chain from link `base` to link `tip`, with the tool
/// point's nominal position `tool` in the tip link's frame (mm; the link's origin when `None`).
/// The error parameters are those a point off the last moving joint's axis can identify,
/// whatever `tool` is.
pub fn import(
    urdf: &Urdf,
    base: &str,
    tip: &str,
    rule: ErrorRule,
    tool: Option<Vector3<f64>>,
) -> anyhow::Result<Imported> {
    let chain = urdf.chain(base, tip)?;
    let links = links(urdf, &chain)?;
    let probe = probe(&links);
    let tool = tool.unwrap_or_else(Vector3::zeros);
    if !tool.iter().all(|v| v.is_finite()) {
        bail!("the tool point ({tool:?}) must be finite numbers (mm)");
    }
    let robot = if urdf.robot.trim().is_empty() {
        "URDF robot".to_owned()
    } else {
        urdf.robot.clone()
    };
    let description = format!(
        "Imported from URDF `{}`: chain `{base}` -> `{tip}`, tool point T in the frame of `{tip}`, `{}` error parameters",
        urdf.file,
        rule.as_str()
    );
    let header = vec![
        format!("Robot model imported from the URDF `{}` by `robcal import urdf`.", urdf.file),
        "Lengths in mm, angles in degrees. One link per URDF joint, named after it: the origin".into(),
        "(Tx Ty Tz yaw pitch roll), steps turning z onto the joint axis, error steps dTx dTy dRx dRy".into(),
        "in the axis frame, the joint step (its value is the joint offset) and the turn back.".into(),
        format!(
            "Error parameters chosen for a tool point off the last axis, at ({}, {}, {}) mm in `{tip}`.",
            num(probe.x),
            num(probe.y),
            num(probe.z)
        ),
        "`robcal export urdf` writes a calibrated copy of this model back into the URDF.".into(),
    ];
    let candidate = |link: &str, step: &str| -> bool {
        match link {
            BASE => true,
            TOOL => true,
            _ => links
                .iter()
                .find(|l| l.name == link)
                .and_then(|l| l.steps.iter().find(|s| s.name == step))
                .is_some_and(|s| match rule {
                    ErrorRule::Full => s.full,
                    ErrorRule::Offsets => s.offsets,
                }),
        }
    };
    let source = format!("model imported from {}", urdf.file);
    let parse = |text: &str| {
        RobotModelFile::from_toml(text, &source)
            .with_context(|| format!("the model imported from {} is invalid", urdf.file))
    };
    let draft = parse(&write_toml(
        &header,
        &robot,
        &description,
        &links,
        probe,
        &candidate,
    ))?;
    let kept = minimal(&draft);
    let dropped: Vec<String> = draft
        .parameter_names()
        .into_iter()
        .filter(|n| !kept.contains(n))
        .collect();
    let keep = |link: &str, step: &str| kept.iter().any(|n| *n == format!("{link}.{step}"));
    let toml = write_toml(&header, &robot, &description, &links, tool, &keep);
    let model = parse(&toml)?;
    let seen = minimal(&model);
    let blind = kept.into_iter().filter(|n| !seen.contains(n)).collect();
    Ok(Imported {
        toml,
        model,
        dropped,
        probe,
        blind,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const ARM: &str = r#"<robot name="r">
  <link name="a"/><link name="b"/><link name="c"/>
  <joint name="j.1" type="continuous">
    <parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
  </joint>
  <joint name="j 2" type="prismatic">
    <origin xyz="0.1 0 0" rpy="0 0.5 0"/>
    <parent link="b"/><child link="c"/><axis xyz="0 1 1"/>
    <limit lower="-0.1" upper="0.2"/>
  </joint>
</robot>"#;

    #[test]
    fn a_tilted_axis_is_turned_onto_z_and_back_and_names_become_link_names() {
        let urdf = Urdf::parse(ARM, "r.urdf").unwrap();
        let chain = urdf.chain("a", "c").unwrap();
        let drafts = links(&urdf, &chain).unwrap();
        assert_eq!(drafts[0].name, "j_1");
        assert_eq!(drafts[1].name, "j_2");
        // Continuous: ±180°; the first moving joint has no candidates (the base covers it).
        assert_eq!(drafts[0].motion.map(|m| m.2), Some((-180.0, 180.0)));
        assert!(drafts[0].steps.iter().all(|s| !s.full && !s.offsets));
        let names: Vec<&str> = drafts[1].steps.iter().map(|s| s.name).collect();
        assert_eq!(
            names,
            [
                "Tx",
                "Ty",
                "Tz",
                "yaw",
                "pitch",
                "roll",
                "axis_Rz",
                "axis_Ry",
                "dRx",
                "dRy",
                "d",
                "axis_Ry_back",
                "axis_Rz_back"
            ]
        );
        let value = |n: &str| drafts[1].steps.iter().find(|s| s.name == n).unwrap().value;
        assert!((value("axis_Rz") - 90.0).abs() < 1e-12);
        assert!((value("axis_Ry") - 45.0).abs() < 1e-12);
        assert_eq!(value("Tx"), 100.0);
        assert_eq!(drafts[1].motion.map(|m| m.2), Some((-100.0, 200.0)));
        let imported = import(&urdf, "a", "c", ErrorRule::Full, None).unwrap();
        assert!(imported.toml.contains("URDF joint `j 2` (prismatic)"));
    }
}
