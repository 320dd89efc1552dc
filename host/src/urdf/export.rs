//! Calibrated robot model → URDF: the original file with the chain's joint origins rewritten.
//!
//! Each link of an imported model is `origin · align · errors · joint(q + offset) · align⁻¹`,
//! which equals `L(0) · motion_a(q)` with `L(0)` the link at q = 0 and `motion_a` the URDF
//! joint's motion about its (unchanged) axis. So the calibrated origin is `L(0)`: the error
//! steps and the joint offset are folded into the origin's xyz/rpy, which every URDF consumer
//! applies (URDF's `<calibration>` element is a homing reference that forward kinematics
//! ignores). The base link `B` (where the robot stands in the measuring frame) and the tool
//! point `T` (the measured point on the tip link) are not part of the URDF and are returned
//! separately.

use std::ops::Range;

use anyhow::bail;
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};
use robcal_sdk::kinematics::{Chain, JointKind};
use robcal_sdk::model::{Convention, LinkSpec, RobotModelFile};

use super::import::{BASE, LinkDraft, TOOL, link_name, links};
use super::parse::{OriginText, Urdf};

/// The written URDF and what it leaves out.
#[derive(Debug, Clone)]
pub struct Exported {
    /// The URDF text.
    pub text: String,
    /// URDF joints whose origin was rewritten, in chain order.
    pub changed: Vec<String>,
    /// The model's base link: the URDF base link's pose in the measuring frame (mm, rad).
    pub base: Isometry3<f64>,
    /// The model's tool point in the tip link's frame (mm).
    pub tool: Vector3<f64>,
    /// The URDF base and tip links.
    pub base_link: String,
    /// The URDF tip link.
    pub tip_link: String,
}

/// Relative tolerance for "the same nominal value" (file units).
const SAME: f64 = 1e-9;

fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= SAME * a.abs().max(b.abs()).max(1.0)
}

/// URDF rpy (R = Rz(y)·Ry(p)·Rx(r), rad) of a rotation; atan2 throughout so that the angles are
/// as accurate as the matrix, also near pitch = ±90°.
pub(crate) fn rpy(r: &Rotation3<f64>) -> [f64; 3] {
    let m = r.matrix();
    let cp = m[(0, 0)].hypot(m[(1, 0)]);
    let pitch = (-m[(2, 0)]).atan2(cp);
    if cp > 1e-12 {
        [
            m[(2, 1)].atan2(m[(2, 2)]),
            pitch,
            m[(1, 0)].atan2(m[(0, 0)]),
        ]
    } else {
        // Gimbal lock: only yaw ∓ roll is defined; put it all in yaw.
        [0.0, pitch, (-m[(0, 1)]).atan2(m[(1, 1)])]
    }
}

fn link_transform(chain: &Chain, index: usize, q: f64) -> Isometry3<f64> {
    let link = chain.links[index].clone();
    let one = Chain::new(vec![link]);
    let q: Vec<f64> = (0..one.joint_count()).map(|_| q).collect();
    one.forward(&q, &[])
}

/// Three numbers (m or rad) as a URDF attribute value. Rounding noise below 1e-15 (1e-12 mm,
/// far below any measurement) is written as 0 rather than as a long run of zeros or `-0`.
fn three(v: [f64; 3]) -> String {
    let [a, b, c] = v.map(|x| if x.abs() < 1e-15 { 0.0 } else { x });
    format!("{a} {b} {c}")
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
/// rewritten; refuses a model that was not imported from this URDF.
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
        let xyz = three((origin.translation.vector / 1000.0).into());
        let rpy = three(rpy(&origin.rotation.to_rotation_matrix()));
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
        changed.push(j.name.clone());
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
    let last = chain.links.len() - 1;
    let tool = link_transform(chain, last, 0.0).translation.vector;
    let (first, _, _) = &pairs[0];
    let (end, _, _) = &pairs[pairs.len() - 1];
    Ok(Exported {
        text,
        changed,
        base: link_transform(chain, 0, 0.0),
        tool,
        base_link: first.joint.parent.clone(),
        tip_link: end.joint.child.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_recovers_the_rotation_also_at_gimbal_lock() {
        for [r, p, y] in [
            [0.3, -0.4, 2.9],
            [-3.0, 1.2, -0.1],
            [0.0, std::f64::consts::FRAC_PI_2, 0.7],
            [0.2, -std::f64::consts::FRAC_PI_2, 0.7],
            [1.0, std::f64::consts::FRAC_PI_2 - 1e-9, -0.5],
        ] {
            let rot = Rotation3::from_euler_angles(r, p, y);
            let [r2, p2, y2] = rpy(&rot);
            let back = Rotation3::from_euler_angles(r2, p2, y2);
            // Matrix elements, not `angle_to` (an acos, itself only good to about 1e-8 here).
            let diff = (rot.matrix() - back.matrix()).amax();
            assert!(diff < 1e-14, "{r} {p} {y} → {r2} {p2} {y2}: {diff}");
        }
    }
}
