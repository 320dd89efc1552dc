//! Writing a model back as robot TOML, in the layout a person would write.

use std::fmt::Write;

use super::{Convention, RobotModelFile, StepSpec, joint_kind_str};
use crate::kinematics::JointKind;

/// A TOML string literal.
fn quote(s: &str) -> String {
    toml::Value::String(s.to_owned()).to_string()
}

/// A TOML float: the shortest text that reads back as the same f64.
fn num(v: f64) -> String {
    // `{:?}` is the shortest round-tripping form (`750.0`, `1e-5`), all valid TOML floats.
    format!("{v:?}")
}

fn pair((lo, hi): (f64, f64)) -> String {
    format!("[{}, {}]", num(lo), num(hi))
}

/// The label a link-level list uses for a step: its key in a fixed convention, else its name.
fn label(s: &StepSpec) -> &str {
    s.key.as_deref().unwrap_or(&s.name)
}

pub(super) fn to_toml(model: &RobotModelFile) -> String {
    let mut out = String::new();
    let w = &mut out;
    let _ = writeln!(
        w,
        "# Robot model (robcal robot TOML). Lengths in mm, angles in degrees."
    );
    let _ = writeln!(w, "name = {}", quote(&model.name));
    if let Some(d) = &model.description {
        let _ = writeln!(w, "description = {}", quote(d));
    }
    if !model.controller_model.is_empty() {
        let names: Vec<String> = model.controller_model.iter().map(|n| quote(n)).collect();
        let _ = writeln!(w, "controller_model = [{}]", names.join(", "));
    }
    if !model.representatives.is_empty() {
        let names: Vec<String> = model.representatives.iter().map(|n| quote(n)).collect();
        let _ = writeln!(w, "representatives = [{}]", names.join(", "));
    }
    if model.position_only {
        let _ = writeln!(
            w,
            "# Calibrated from TCP positions alone: orientations are not calibrated."
        );
        let _ = writeln!(w, "position_only = true");
    }
    let triple = |v: [f64; 3]| format!("[{}, {}, {}]", num(v[0]), num(v[1]), num(v[2]));
    if model.gravity != crate::kinematics::compliance::DEFAULT_GRAVITY {
        let _ = writeln!(w, "gravity = {}", triple(model.gravity));
    }
    let p = &model.priors;
    if p.length.is_some() || p.angle.is_some() || p.compliance.is_some() {
        let _ = writeln!(w, "\n[priors]");
        if let Some(v) = p.length {
            let _ = writeln!(w, "length = {}", num(v));
        }
        if let Some(v) = p.angle {
            let _ = writeln!(w, "angle = {}", num(v));
        }
        if let Some(v) = p.compliance {
            let _ = writeln!(w, "compliance = {}", num(v));
        }
    }
    if let Some(m) = &model.payload {
        let _ = writeln!(w, "\n[payload]");
        let _ = writeln!(w, "kg = {}", num(m.kg));
        let _ = writeln!(w, "com = {}", triple(m.com));
    }
    for link in &model.links {
        let _ = writeln!(w, "\n[[links]]");
        let _ = writeln!(w, "name = {}", quote(&link.name));
        let _ = writeln!(w, "convention = {}", quote(link.convention.as_str()));
        if link.convention == Convention::Steps {
            let _ = writeln!(w, "steps = [");
            for s in &link.steps {
                let mut entry = format!("    {{ kind = {}", quote(s.kind.as_str()));
                if s.name != s.kind.as_str() {
                    let _ = write!(entry, ", name = {}", quote(&s.name));
                }
                let _ = write!(entry, ", value = {}", num(s.value));
                if s.identify {
                    entry.push_str(", identify = true");
                }
                if let Some(b) = s.bounds {
                    let _ = write!(entry, ", bounds = {}", pair(b));
                }
                if let Some(v) = s.prior {
                    let _ = write!(entry, ", prior = {}", num(v));
                }
                let _ = writeln!(w, "{entry} }},");
            }
            let _ = writeln!(w, "]");
        } else {
            for s in &link.steps {
                let _ = writeln!(w, "{} = {}", label(s), num(s.value));
            }
            let ids: Vec<String> = link
                .steps
                .iter()
                .filter(|s| s.identify)
                .map(|s| quote(label(s)))
                .collect();
            if !ids.is_empty() {
                let _ = writeln!(w, "identify = [{}]", ids.join(", "));
            }
            let bounds: Vec<String> = link
                .steps
                .iter()
                .filter_map(|s| s.bounds.map(|b| format!("{} = {}", label(s), pair(b))))
                .collect();
            if !bounds.is_empty() {
                let _ = writeln!(w, "bounds = {{ {} }}", bounds.join(", "));
            }
            let priors: Vec<String> = link
                .steps
                .iter()
                .filter_map(|s| s.prior.map(|v| format!("{} = {}", label(s), num(v))))
                .collect();
            if !priors.is_empty() {
                let _ = writeln!(w, "priors = {{ {} }}", priors.join(", "));
            }
        }
        if let Some(j) = &link.joint {
            let _ = writeln!(
                w,
                "joint = {{ kind = {}, step = {}, limits = {} }}",
                quote(joint_kind_str(j.kind)),
                quote(label(&link.steps[j.step])),
                pair(j.limits)
            );
        }
        if let Some(m) = &link.mass {
            let _ = writeln!(
                w,
                "mass = {{ kg = {}, com = {} }}",
                num(m.kg),
                triple(m.com)
            );
        }
        if let Some(c) = &link.compliance {
            let mut entry = format!("compliance = {{ value = {}", num(c.value));
            if c.identify {
                entry.push_str(", identify = true");
            }
            if let Some(v) = c.prior {
                let _ = write!(entry, ", prior = {}", num(v));
            }
            let _ = writeln!(w, "{entry} }}");
        }
    }
    if let Some(f) = &model.controller_frame {
        let _ = writeln!(
            w,
            "\n# The controller's base frame in the measuring frame, registered by the calibration."
        );
        let _ = writeln!(w, "[controller_frame]");
        let _ = writeln!(w, "position = {}", triple(f.position));
        let _ = writeln!(w, "angles = {}", triple(f.angles));
    }
    if let Some(r) = &model.calibrated_range {
        let _ = writeln!(
            w,
            "\n# Where the calibration's points lie: per model joint its lowest and highest value \
             (deg; mm\n# for a prismatic joint) and the box of their TCP positions in the \
             controller's base frame\n# (mm). Outside them the model extrapolates."
        );
        let _ = writeln!(w, "[calibrated_range]");
        let pairs: Vec<String> = r.joints.iter().map(|&[lo, hi]| pair((lo, hi))).collect();
        let _ = writeln!(w, "joints = [{}]", pairs.join(", "));
        let _ = writeln!(w, "tcp_min = {}", triple(r.tcp_min));
        let _ = writeln!(w, "tcp_max = {}", triple(r.tcp_max));
    }
    let m = &model.mapping;
    if !m.is_identity() {
        let kinds = model.chain.joint_kinds();
        let file_offset: Vec<String> = m
            .offset()
            .iter()
            .zip(&kinds)
            .map(|(&o, k)| match k {
                JointKind::Revolute => num(o.to_degrees()),
                JointKind::Prismatic => num(o),
            })
            .collect();
        let signs: Vec<String> = m.sign().iter().map(|&s| num(s)).collect();
        let _ = writeln!(w, "\n[mapping]");
        let _ = writeln!(w, "sign = [{}]", signs.join(", "));
        let _ = writeln!(w, "offset = [{}]", file_offset.join(", "));
        let rows: Vec<String> = m
            .coupling()
            .row_iter()
            .map(|r| {
                let v: Vec<String> = r.iter().map(|&x| num(x)).collect();
                format!("    [{}],", v.join(", "))
            })
            .collect();
        let _ = writeln!(w, "coupling = [\n{}\n]", rows.join("\n"));
    }
    out
}
