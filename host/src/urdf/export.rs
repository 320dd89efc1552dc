//! Calibrated robot model → URDF: the original file with the chain's joint origins rewritten,
//! and the calibration's base and tool point as two fixed joints.
//!
//! Each link of an imported model is `origin · align · errors · joint(q + offset) · align⁻¹`,
//! which equals `L(0) · motion_a(q)` with `L(0)` the link at q = 0 and `motion_a` the URDF
//! joint's motion about its (unchanged) axis. So the calibrated origin is `L(0)`: the error
//! steps and the joint offset are folded into the origin's xyz/rpy, which every URDF consumer
//! applies (URDF's `<calibration>` element is a homing reference that forward kinematics
//! ignores). The base link `B` (where the base link stands in the measuring frame, including
//! what the first joint's errors add to it) becomes joint `measuring_frame_joint` from a new
//! root link `measuring_frame`; the tool point `T` becomes joint `tool_point_joint` from the tip
//! link to a new link `tool_point`. The URDF from `measuring_frame` to `tool_point` is then the
//! calibrated model.

use std::ops::Range;

use anyhow::bail;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robcal_sdk::kinematics::{Chain, JointKind};
use robcal_sdk::model::{Convention, LinkSpec, RobotModelFile};

use super::import::{BASE, LinkDraft, TOOL, link_name, links};
use super::origin::{joint_origin, rpy_near, three};
use super::parse::{OriginText, Urdf, UrdfJoint, UrdfJointType};

/// The root link the calibrated base hangs from: the measuring device's frame.
pub const MEASURING_FRAME: &str = "measuring_frame";
/// The fixed joint from [`MEASURING_FRAME`] to the URDF's root link.
pub const MEASURING_FRAME_JOINT: &str = "measuring_frame_joint";
/// The link at the calibrated tool point.
pub const TOOL_POINT: &str = "tool_point";
/// The fixed joint from the tip link to [`TOOL_POINT`].
pub const TOOL_POINT_JOINT: &str = "tool_point_joint";

/// One of the two fixed joints that carry the calibration's base and tool point.
#[derive(Debug, Clone)]
pub struct FrameJoint {
    /// The joint's name.
    pub joint: String,
    /// Its parent link.
    pub parent: String,
    /// Its child link.
    pub child: String,
    /// Its origin: the child's pose in the parent (mm, rad).
    pub pose: Isometry3<f64>,
    /// The `<origin>` attributes as written (m, rad).
    pub xyz: String,
    /// See `xyz`.
    pub rpy: String,
    /// Whether the joint was added (else an earlier export's joint was rewritten).
    pub added: bool,
}

/// The written URDF.
#[derive(Debug, Clone)]
pub struct Exported {
    /// The URDF text.
    pub text: String,
    /// URDF joints of the chain whose origin was rewritten, in chain order.
    pub changed: Vec<String>,
    /// The base: [`MEASURING_FRAME`] → the URDF's root link (the model's `B`, less the fixed
    /// joints from that root down to the chain's base link).
    pub base: FrameJoint,
    /// The tool point: the tip link → [`TOOL_POINT`] (the model's `T`).
    pub tool: FrameJoint,
    /// The chain's base link.
    pub base_link: String,
    /// The chain's tip link.
    pub tip_link: String,
}

/// Relative tolerance for "the same nominal value" (file units).
const SAME: f64 = 1e-9;

fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= SAME * a.abs().max(b.abs()).max(1.0)
}

fn link_transform(chain: &Chain, index: usize, q: f64) -> Isometry3<f64> {
    let link = chain.links[index].clone();
    let one = Chain::new(vec![link]);
    let q: Vec<f64> = (0..one.joint_count()).map(|_| q).collect();
    one.forward(&q, &[])
}

/// The `xyz` and `rpy` text of `pose` (mm) as the origin of joint `j`: rpy near the joint's
/// own, numbers that did not change kept as the file writes them.
fn origin_text(urdf_text: &str, j: Option<&UrdfJoint>, pose: &Isometry3<f64>) -> [String; 2] {
    let written = |which: fn(&OriginText) -> Option<&Range<usize>>| {
        j.and_then(|j| which(&j.origin_text))
            .map(|r| &urdf_text[r.clone()])
    };
    let xyz = three(
        (pose.translation.vector / 1000.0).into(),
        written(|o| match o {
            OriginText::Present { xyz, .. } => xyz.as_ref(),
            OriginText::Missing { .. } => None,
        }),
    );
    let reference = j.map_or([0.0; 3], |j| j.rpy);
    let rpy = three(
        rpy_near(&pose.rotation.to_rotation_matrix(), reference),
        written(|o| match o {
            OriginText::Present { rpy, .. } => rpy.as_ref(),
            OriginText::Missing { .. } => None,
        }),
    );
    [xyz, rpy]
}

/// The edits that give joint `j` the origin `xyz`/`rpy`.
fn rewrite_origin(j: &UrdfJoint, [xyz, rpy]: [String; 2], edits: &mut Vec<(Range<usize>, String)>) {
    match &j.origin_text {
        OriginText::Present {
            xyz: xyz_range,
            rpy: rpy_range,
            insert_at,
        } => {
            let mut insert = String::new();
            match xyz_range {
                Some(r) => edits.push((r.clone(), xyz)),
                None => insert.push_str(&format!(" xyz=\"{xyz}\"")),
            }
            match rpy_range {
                Some(r) => edits.push((r.clone(), rpy)),
                None => insert.push_str(&format!(" rpy=\"{rpy}\"")),
            }
            if !insert.is_empty() {
                edits.push((*insert_at..*insert_at, insert));
            }
        }
        OriginText::Missing { insert_at, indent } => edits.push((
            *insert_at..*insert_at,
            format!("<origin xyz=\"{xyz}\" rpy=\"{rpy}\"/>\n{indent}"),
        )),
    }
}

/// The fixed joint `name` from `parent` to `child` with origin `pose`: an earlier export's
/// joint of that name rewritten, or new elements (the joint and its new link `new_link`)
/// appended to `added`. Anything else of that name in the file is refused.
fn frame_joint(
    urdf_text: &str,
    urdf: &Urdf,
    [name, parent, child, new_link]: [&str; 4],
    pose: Isometry3<f64>,
    comment: &str,
    edits: &mut Vec<(Range<usize>, String)>,
    added: &mut String,
) -> anyhow::Result<FrameJoint> {
    let existing = urdf.joints.iter().find(|j| j.name == name);
    if let Some(j) = existing
        && (j.kind != UrdfJointType::Fixed || j.parent != parent || j.child != child)
    {
        bail!(
            "{}: joint `{name}` is a {} joint from `{}` to `{}`; `robcal export urdf` writes a fixed joint of that name from `{parent}` to `{child}` (rename the file's joint)",
            j.at,
            j.kind.as_str(),
            j.parent,
            j.child
        );
    }
    if existing.is_none() && urdf.links.iter().any(|l| l == new_link) {
        bail!(
            "{}: the file has a link `{new_link}` but no joint `{name}` from `{parent}` to `{child}`: `robcal export urdf` adds that link (rename the file's link)",
            urdf.file
        );
    }
    let [xyz, rpy] = origin_text(urdf_text, existing, &pose);
    match existing {
        Some(j) => rewrite_origin(j, [xyz.clone(), rpy.clone()], edits),
        None => {
            let i = &urdf.indent;
            added.push_str(&format!(
                "{i}<!-- {comment} -->\n{i}<link name=\"{new_link}\"/>\n{i}<joint name=\"{name}\" type=\"fixed\">\n{i}{i}<origin xyz=\"{xyz}\" rpy=\"{rpy}\"/>\n{i}{i}<parent link=\"{parent}\"/>\n{i}{i}<child link=\"{child}\"/>\n{i}</joint>\n"
            ));
        }
    }
    Ok(FrameJoint {
        joint: name.to_owned(),
        parent: parent.to_owned(),
        child: child.to_owned(),
        pose,
        xyz,
        rpy,
        added: existing.is_none(),
    })
}

/// The URDF's root above `base` (below an earlier export's measuring frame) and the pose (mm)
/// of `base` in it, through fixed joints only.
fn root_of<'u>(urdf: &'u Urdf, base: &'u str) -> anyhow::Result<(&'u str, Isometry3<f64>)> {
    let mut link = base;
    let mut pose = Isometry3::identity();
    while let Some(j) = urdf
        .joints
        .iter()
        .find(|j| j.child == link && j.name != MEASURING_FRAME_JOINT)
    {
        if j.kind != UrdfJointType::Fixed {
            bail!(
                "{}: joint `{}` above the base link `{base}` is {}: the calibrated base can only be written above fixed joints (import from the link below it, or from the root)",
                j.at,
                j.name,
                j.kind.as_str()
            );
        }
        pose = joint_origin(j) * pose;
        link = &j.parent;
    }
    Ok((link, pose))
}

/// The checks that `model` is `robcal import urdf`'s model of this URDF (possibly with
/// identified values folded in): the chain's drafts paired with the model's links.
fn pair<'m, 'u>(
    urdf: &'u Urdf,
    model: &'m RobotModelFile,
    model_file: &str,
) -> anyhow::Result<Vec<(LinkDraft<'u>, &'m LinkSpec, usize)>> {
    let not_imported = "it is not a model made by `robcal import urdf`";
    let all = model.links();
    let (Some(first), Some(last)) = (all.first(), all.last()) else {
        bail!("{model_file}: the model has no links");
    };
    if all.len() < 3 || first.name != BASE || first.convention != Convention::Frame {
        bail!(
            "{model_file}: the first link is `{}`, expected the frame link `{BASE}`: {not_imported}",
            first.name
        );
    }
    if last.name != TOOL || last.convention != Convention::Frame {
        bail!(
            "{model_file}: the last link is `{}`, expected the frame link `{TOOL}`: {not_imported}",
            last.name
        );
    }
    let middle = &all[1..all.len() - 1];
    let mut chain_joints = Vec::new();
    for l in middle {
        match urdf.joints.iter().find(|j| link_name(&j.name) == l.name) {
            Some(j) => chain_joints.push(j),
            None => bail!(
                "{model_file}: link `{}` is not a joint of {} (joints: {}): the model was not imported from this URDF",
                l.name,
                urdf.file,
                urdf.joints
                    .iter()
                    .map(|j| j.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }
    }
    let base = &chain_joints[0].parent;
    let tip = &chain_joints[chain_joints.len() - 1].child;
    let chain = urdf.chain(base, tip)?;
    let drafts = links(urdf, &chain)?;
    let names = |v: &mut dyn Iterator<Item = String>| v.collect::<Vec<_>>().join(", ");
    let urdf_names = names(&mut drafts.iter().map(|d| d.name.clone()));
    let model_names = names(&mut middle.iter().map(|l| l.name.clone()));
    if urdf_names != model_names {
        bail!(
            "{model_file}: the model's joint links are [{model_names}], but {} has [{urdf_names}] from `{base}` to `{tip}`: the model was not imported from this URDF",
            urdf.file
        );
    }
    let mut out = Vec::new();
    for (i, (draft, spec)) in drafts.into_iter().zip(middle).enumerate() {
        let mismatch = |what: String| -> anyhow::Error {
            anyhow::anyhow!(
                "{model_file}: link `{}`: {what}, but joint `{}` of {} gives another: the model was not imported from this URDF (or the URDF changed since)",
                spec.name,
                draft.joint.name,
                urdf.file
            )
        };
        let structure = |s: &[(&str, String)]| {
            s.iter()
                .map(|(n, k)| format!("{n}:{k}"))
                .collect::<Vec<_>>()
        };
        let d: Vec<(&str, String)> = draft
            .steps
            .iter()
            .map(|s| (s.name, s.kind.to_string()))
            .collect();
        let m: Vec<(&str, String)> = spec
            .steps
            .iter()
            .map(|s| (s.name.as_str(), s.kind.to_string()))
            .collect();
        if d != m {
            return Err(mismatch(format!("steps [{}]", structure(&m).join(" "))));
        }
        let motion = spec.joint.as_ref().map(|j| (j.kind, j.step));
        if motion != draft.motion.map(|(k, s, _)| (k, s)) {
            return Err(mismatch("the joint differs".into()));
        }
        for (ds, ms) in draft.steps.iter().zip(&spec.steps) {
            if !ms.identify && !same(ds.value, ms.value) {
                return Err(mismatch(format!(
                    "step `{}` = {} (not identified)",
                    ms.name, ms.value
                )));
            }
        }
        out.push((draft, spec, i + 1));
    }
    Ok(out)
}

/// Writes `urdf_text` (parsed as `urdf`) with the origins of the joints that `model` changed
/// rewritten and the base and tool point as fixed joints; refuses a model that was not
/// imported from this URDF.
pub fn export(
    urdf_text: &str,
    urdf: &Urdf,
    model: &RobotModelFile,
    model_file: &str,
) -> anyhow::Result<Exported> {
    let pairs = pair(urdf, model, model_file)?;
    let chain = model.chain();
    let mut edits: Vec<(Range<usize>, String)> = Vec::new();
    let mut changed = Vec::new();
    for (draft, spec, index) in &pairs {
        if draft
            .steps
            .iter()
            .zip(&spec.steps)
            .all(|(d, m)| d.value == m.value)
        {
            continue;
        }
        let j = draft.joint;
        let origin = link_transform(chain, *index, 0.0);
        if let Some(joint) = &spec.joint {
            // L(q) must be L(0)·motion(q) about the URDF axis, or an origin cannot express it.
            let a = Vector3::from(j.axis);
            let q = 0.7;
            let motion = match joint.kind {
                JointKind::Revolute => Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_scaled_axis(a * q),
                ),
                JointKind::Prismatic => {
                    Isometry3::from_parts(Translation3::from(a * q), UnitQuaternion::identity())
                }
            };
            let expected = origin * motion;
            let got = link_transform(chain, *index, q);
            let dp = (expected.translation.vector - got.translation.vector).norm();
            let dr = (expected.rotation.to_rotation_matrix().matrix()
                - got.rotation.to_rotation_matrix().matrix())
            .amax();
            if dp > 1e-9 || dr > 1e-9 {
                bail!(
                    "{model_file}: link `{}` no longer moves about the axis of URDF joint `{}` (the alignment steps were changed): its motion cannot be written as a URDF origin",
                    spec.name,
                    j.name
                );
            }
        }
        rewrite_origin(j, origin_text(urdf_text, Some(j), &origin), &mut edits);
        changed.push(j.name.clone());
    }
    let base_link = pairs[0].0.joint.parent.clone();
    let tip_link = pairs[pairs.len() - 1].0.joint.child.clone();
    let (root, base_in_root) = root_of(urdf, &base_link)?;
    let mut added = String::new();
    let base = frame_joint(
        urdf_text,
        urdf,
        [
            MEASURING_FRAME_JOINT,
            MEASURING_FRAME,
            root,
            MEASURING_FRAME,
        ],
        link_transform(chain, 0, 0.0) * base_in_root.inverse(),
        "Calibrated by robcal: the frame the robot was measured in, and where the calibration found the base in it. The calibrated joint origins hold only with this joint.",
        &mut edits,
        &mut added,
    )?;
    let tool = frame_joint(
        urdf_text,
        urdf,
        [TOOL_POINT_JOINT, &tip_link, TOOL_POINT, TOOL_POINT],
        link_transform(chain, chain.links.len() - 1, 0.0),
        "Calibrated by robcal: the measured tool point.",
        &mut edits,
        &mut added,
    )?;
    if !added.is_empty() {
        edits.push((urdf.close_at..urdf.close_at, added));
    }
    edits.sort_by_key(|(r, _)| r.start);
    let mut text = String::with_capacity(urdf_text.len() + 64 * edits.len());
    let mut at = 0;
    for (r, new) in edits {
        text.push_str(&urdf_text[at..r.start]);
        text.push_str(&new);
        at = r.end;
    }
    text.push_str(&urdf_text[at..]);
    Ok(Exported {
        text,
        changed,
        base,
        tool,
        base_link,
        tip_link,
    })
}
