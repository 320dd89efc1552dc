//! Validation of the raw TOML into a [`RobotModelFile`], with positioned errors.

use std::collections::HashSet;
use std::ops::Range;

use nalgebra::DMatrix;
use toml::Spanned;

use super::bounds::{MAX_LENGTH_MM, max_magnitude, prior_sigma};
use super::error::Source;
use super::raw::{RawCalibratedRange, RawControllerFrame, RawJoint, RawLink, RawMapping, RawModel};
use super::{
    CalibratedRange, ControllerFrame, Convention, JointMapping, JointSpec, LinkSpec, ModelError,
    RobotModelFile, StepSpec, joint_to_internal,
};
use crate::kinematics::{JointKind, StepKind};

pub(super) fn parse(text: &str, name: &str) -> Result<RobotModelFile, ModelError> {
    let src = Source { text, name };
    let raw: RawModel = toml::from_str(text).map_err(|e| src.toml(&e))?;

    if raw.name.get_ref().trim().is_empty() {
        return Err(src.error(raw.name.span(), "`name` is empty"));
    }
    if raw.links.get_ref().is_empty() {
        return Err(src.error(
            raw.links.span(),
            "`links` is empty: a model needs at least one link",
        ));
    }
    let mut links = Vec::new();
    let mut seen = HashSet::new();
    for link in raw.links.get_ref() {
        let spec = parse_link(&src, link)?;
        if !seen.insert(spec.name.clone()) {
            return Err(src.error(
                link.get_ref().name.span(),
                format!(
                    "duplicate link name `{}`: parameter names `<link>.<step>` must be unique",
                    spec.name
                ),
            ));
        }
        links.push(spec);
    }
    let joint_kinds: Vec<JointKind> = links
        .iter()
        .filter_map(|l| l.joint.as_ref().map(|j| j.kind))
        .collect();
    if joint_kinds.is_empty() {
        return Err(src.error(
            raw.links.span(),
            "the model has no joint: give each moving link `joint = { kind = \"revolute\", limits = [lo, hi] }`",
        ));
    }
    let mapping = match &raw.mapping {
        Some(m) => parse_mapping(&src, m, &joint_kinds)?,
        None => JointMapping::identity(joint_kinds.len()),
    };
    let all = super::step_names(&links);
    let mut controller_model = Vec::new();
    for name in raw.controller_model.iter().flatten() {
        if !all.contains(name.get_ref()) {
            return Err(src.error(
                name.span(),
                format!(
                    "controller_model: no parameter named `{}` (expected `<link>.<step>`, one of {})",
                    name.get_ref(),
                    all.join(", ")
                ),
            ));
        }
        controller_model.push(name.get_ref().clone());
    }
    let representatives = parse_representatives(&src, raw.representatives.as_deref(), &links)?;
    let controller_frame = match &raw.controller_frame {
        Some(f) => Some(parse_controller_frame(&src, f.get_ref())?),
        None => None,
    };
    let calibrated_range = match &raw.calibrated_range {
        Some(r) => Some(parse_calibrated_range(
            &src,
            r.get_ref(),
            joint_kinds.len(),
        )?),
        None => None,
    };
    let mut priors = super::PriorDefaults::default();
    if let Some(p) = &raw.priors {
        let p = p.get_ref();
        priors.length = p
            .length
            .as_ref()
            .map(|v| prior_sigma(&src, v, "mm"))
            .transpose()?;
        priors.angle = p
            .angle
            .as_ref()
            .map(|v| prior_sigma(&src, v, "deg"))
            .transpose()?;
        priors.compliance = p
            .compliance
            .as_ref()
            .map(|v| prior_sigma(&src, v, "rad/(N·m)"))
            .transpose()?;
    }
    let gravity = match &raw.gravity {
        Some(g) => super::compliance::parse_gravity(&src, g)?,
        None => crate::kinematics::compliance::DEFAULT_GRAVITY,
    };
    let payload = raw
        .payload
        .as_ref()
        .map(|p| super::compliance::parse_mass(&src, p, "payload"))
        .transpose()?;
    let mut model =
        RobotModelFile::from_parts(raw.name.into_inner(), raw.description, links, mapping);
    model.controller_model = controller_model;
    model.representatives = representatives;
    model.controller_frame = controller_frame;
    model.position_only = raw.position_only;
    model.calibrated_range = calibrated_range;
    model.priors = priors;
    model.payload = payload;
    model.gravity = gravity;
    Ok(model.rebuilt())
}

/// `representatives`: parameter names `<link>.<step>` or whole links `<link>.*`, each once.
fn parse_representatives(
    src: &Source<'_>,
    raw: Option<&[Spanned<String>]>,
    links: &[LinkSpec],
) -> Result<Vec<String>, ModelError> {
    let all = super::step_names(links);
    let mut out: Vec<String> = Vec::new();
    for entry in raw.unwrap_or_default() {
        let name = entry.get_ref();
        let known = match name.strip_suffix(".*") {
            Some(link) => links.iter().any(|l| l.name == link),
            None => all.contains(name),
        };
        if !known {
            return Err(src.error(
                entry.span(),
                format!(
                    "representatives: `{name}` is neither a parameter `<link>.<step>` nor a link                      `<link>.*` of this model (parameters: {})",
                    all.join(", ")
                ),
            ));
        }
        if out.contains(name) {
            return Err(src.error(
                entry.span(),
                format!("representatives: `{name}` is listed twice"),
            ));
        }
        out.push(name.clone());
    }
    Ok(out)
}

/// `[controller_frame]`: `position` (mm) and `angles` (deg, fixed-axis XYZ), three finite
/// numbers each.
fn parse_controller_frame(
    src: &Source<'_>,
    raw: &RawControllerFrame,
) -> Result<ControllerFrame, ModelError> {
    let triple = |v: &Spanned<Vec<f64>>, key: &str, unit: &str| -> Result<[f64; 3], ModelError> {
        match v.get_ref().as_slice() {
            &[a, b, c] if [a, b, c].iter().all(|x| x.is_finite()) => Ok([a, b, c]),
            values => Err(src.error(
                v.span(),
                format!(
                    "controller_frame `{key}` must be three finite numbers [x, y, z] in {unit}, \
                     found {values:?}"
                ),
            )),
        }
    };
    Ok(ControllerFrame {
        position: triple(&raw.position, "position", "mm")?,
        angles: triple(&raw.angles, "angles", "deg")?,
    })
}

/// `[calibrated_range]`: `joints`, one `[lowest, highest]` pair per joint (deg, mm), and
/// `tcp_min` / `tcp_max`, three finite numbers each (mm), lowest ≤ highest throughout.
fn parse_calibrated_range(
    src: &Source<'_>,
    raw: &RawCalibratedRange,
    joint_count: usize,
) -> Result<CalibratedRange, ModelError> {
    let pairs = raw.joints.get_ref();
    if pairs.len() != joint_count {
        return Err(src.error(
            raw.joints.span(),
            format!(
                "calibrated_range `joints` has {} ranges, the model {joint_count} joints \
                 (expected one [lowest, highest] per joint, deg or mm)",
                pairs.len()
            ),
        ));
    }
    let mut joints = Vec::with_capacity(joint_count);
    for (k, pair) in pairs.iter().enumerate() {
        match pair.get_ref().as_slice() {
            &[lo, hi] if lo.is_finite() && hi.is_finite() && lo <= hi => joints.push([lo, hi]),
            values => {
                return Err(src.error(
                    pair.span(),
                    format!(
                        "calibrated_range `joints` of joint {}: expected [lowest, highest], two \
                         finite numbers with lowest ≤ highest (deg or mm), found {values:?}",
                        k + 1
                    ),
                ));
            }
        }
    }
    let triple = |v: &Spanned<Vec<f64>>, key: &str| -> Result<[f64; 3], ModelError> {
        match v.get_ref().as_slice() {
            &[a, b, c] if [a, b, c].iter().all(|x| x.is_finite()) => Ok([a, b, c]),
            values => Err(src.error(
                v.span(),
                format!(
                    "calibrated_range `{key}` must be three finite numbers [x, y, z] in mm, \
                     found {values:?}"
                ),
            )),
        }
    };
    let (tcp_min, tcp_max) = (
        triple(&raw.tcp_min, "tcp_min")?,
        triple(&raw.tcp_max, "tcp_max")?,
    );
    if let Some(axis) = (0..3).find(|&i| tcp_min[i] > tcp_max[i]) {
        return Err(src.error(
            raw.tcp_max.span(),
            format!(
                "calibrated_range: `tcp_max` {} = {} is below `tcp_min` {0} = {}",
                ["x", "y", "z"][axis],
                tcp_max[axis],
                tcp_min[axis]
            ),
        ));
    }
    Ok(CalibratedRange {
        joints,
        tcp_min,
        tcp_max,
    })
}

fn parse_convention(src: &Source<'_>, s: &Spanned<String>) -> Result<Convention, ModelError> {
    Convention::ALL
        .into_iter()
        .find(|c| c.as_str() == s.get_ref())
        .ok_or_else(|| {
            src.error(
                s.span(),
                format!(
                    "unknown convention `{}` (expected \"dh\", \"hm\", \"frame\" or \"steps\")",
                    s.get_ref()
                ),
            )
        })
}

/// The fixed-convention keys of a raw link, present or not, in a fixed order.
fn convention_keys(raw: &RawLink) -> [(&'static str, &Option<Spanned<f64>>); 11] {
    [
        ("theta", &raw.theta),
        ("d", &raw.d),
        ("l", &raw.l),
        ("alpha", &raw.alpha),
        ("beta", &raw.beta),
        ("Tx", &raw.tx),
        ("Ty", &raw.ty),
        ("Tz", &raw.tz),
        ("Rx", &raw.rx),
        ("Ry", &raw.ry),
        ("Rz", &raw.rz),
    ]
}

/// A finite value no larger in magnitude than [`max_magnitude`] of `unit`.
fn finite(src: &Source<'_>, v: &Spanned<f64>, what: &str, unit: &str) -> Result<f64, ModelError> {
    let x = *v.get_ref();
    let max = max_magnitude(unit);
    if x.is_finite() && x.abs() <= max {
        Ok(x)
    } else {
        Err(src.error(
            v.span(),
            format!("{what} is {x:?}, expected a finite number in [-{max}, {max}] {unit}"),
        ))
    }
}

/// A `[lo, hi]` pair with lo < hi.
fn range(
    src: &Source<'_>,
    v: &[f64],
    span: Range<usize>,
    what: &str,
    unit: &str,
) -> Result<(f64, f64), ModelError> {
    let max = max_magnitude(unit);
    match v {
        [lo, hi] if [lo, hi].iter().any(|x| x.is_nan() || x.abs() > max) => Err(src.error(
            span,
            format!("{what} [{lo:?}, {hi:?}] must be finite numbers in [-{max}, {max}] {unit}"),
        )),
        [lo, hi] if lo.is_finite() && hi.is_finite() => {
            if lo < hi {
                Ok((*lo, *hi))
            } else {
                Err(src.error(
                    span,
                    format!("{what} reversed or empty: lower {lo} is not below upper {hi} (expected [lower, upper] in {unit})"),
                ))
            }
        }
        _ => Err(src.error(
            span,
            format!(
                "{what} must be two finite numbers [lower, upper] in {unit}, found {} value(s)",
                v.len()
            ),
        )),
    }
}

fn unit_of(kind: StepKind) -> &'static str {
    if kind.is_rotation() { "deg" } else { "mm" }
}

fn parse_link(src: &Source<'_>, link: &Spanned<RawLink>) -> Result<LinkSpec, ModelError> {
    let raw = link.get_ref();
    let name = raw.name.get_ref().clone();
    if name.is_empty() || name.contains(['.', ' ', '\t']) {
        return Err(src.error(
            raw.name.span(),
            format!("link name `{name}` must be non-empty, without dots or spaces"),
        ));
    }
    let convention = parse_convention(src, &raw.convention)?;
    let mut steps = Vec::new();
    match convention {
        Convention::Steps => {
            if let Some((key, Some(v))) =
                convention_keys(raw).into_iter().find(|(_, v)| v.is_some())
            {
                return Err(src.error(
                    v.span(),
                    format!("key `{key}` does not belong to a `steps` link (list the steps in `steps = [...]`)"),
                ));
            }
            let Some(list) = &raw.steps else {
                return Err(src.error(link.span(), format!("link `{name}`: a `steps` link needs `steps = [{{ kind = \"Rz\", value = 0.0 }}, ...]`")));
            };
            if list.get_ref().is_empty() {
                return Err(src.error(list.span(), format!("link `{name}`: `steps` is empty")));
            }
            for step in list.get_ref() {
                let s = step.get_ref();
                let kind: StepKind = s
                    .kind
                    .get_ref()
                    .parse()
                    .map_err(|e| src.error(s.kind.span(), format!("{e}")))?;
                let step_name = match &s.name {
                    Some(n) if n.get_ref().is_empty() || n.get_ref().contains(['.', ' ']) => {
                        return Err(src.error(
                            n.span(),
                            format!(
                                "step name `{}` must be non-empty, without dots or spaces",
                                n.get_ref()
                            ),
                        ));
                    }
                    Some(n) => n.get_ref().clone(),
                    None => kind.as_str().to_owned(),
                };
                if steps.iter().any(|p: &StepSpec| p.name == step_name) {
                    return Err(src.error(
                        step.span(),
                        format!("duplicate parameter name `{name}.{step_name}`: a link holding two steps of one kind must name them (`name = \"...\"`)"),
                    ));
                }
                let bounds = match &s.bounds {
                    Some(b) => Some(range(src, b.get_ref(), b.span(), "bounds", unit_of(kind))?),
                    None => None,
                };
                let prior = match &s.prior {
                    Some(p) => Some(prior_sigma(src, p, unit_of(kind))?),
                    None => None,
                };
                steps.push(StepSpec {
                    key: None,
                    name: step_name,
                    kind,
                    value: finite(src, &s.value, "step value", unit_of(kind))?,
                    identify: s.identify,
                    bounds,
                    prior,
                });
            }
        }
        fixed => {
            if let Some(list) = &raw.steps {
                return Err(src.error(
                    list.span(),
                    format!(
                        "a `{}` link has no `steps` (use convention = \"steps\" for a free list)",
                        fixed.as_str()
                    ),
                ));
            }
            let allowed = fixed.keys();
            let expected: Vec<&str> = allowed.iter().map(|(k, _)| *k).collect();
            for (key, v) in convention_keys(raw) {
                if let Some(v) = v
                    && !expected.contains(&key)
                {
                    return Err(src.error(
                        v.span(),
                        format!(
                            "key `{key}` does not belong to a `{}` link (expected {})",
                            fixed.as_str(),
                            expected.join(", ")
                        ),
                    ));
                }
            }
            let present = convention_keys(raw);
            for &(key, kind) in allowed {
                let value = present
                    .iter()
                    .find(|(k, _)| *k == key)
                    .and_then(|(_, v)| v.as_ref());
                let value = match value {
                    Some(v) => finite(src, v, key, unit_of(kind))?,
                    // A frame defaults to the identity; DH and HM parameters are all required.
                    None if fixed == Convention::Frame => 0.0,
                    None => {
                        return Err(src.error(
                            link.span(),
                            format!(
                                "link `{name}`: a `{}` link needs `{key}` ({})",
                                fixed.as_str(),
                                unit_of(kind)
                            ),
                        ));
                    }
                };
                steps.push(StepSpec {
                    key: Some(key.to_owned()),
                    name: kind.as_str().to_owned(),
                    kind,
                    value,
                    identify: false,
                    bounds: None,
                    prior: None,
                });
            }
        }
    }
    if let Some(list) = &raw.identify {
        for entry in list {
            let i = resolve(src, &name, &steps, entry)?;
            steps[i].identify = true;
        }
    }
    if let Some(bounds) = &raw.bounds {
        for (key, b) in bounds {
            let i = resolve(src, &name, &steps, key)?;
            if steps[i].bounds.is_some() {
                return Err(src.error(
                    key.span(),
                    format!("bounds for `{name}.{}` given twice", steps[i].name),
                ));
            }
            steps[i].bounds = Some(range(
                src,
                b.get_ref(),
                b.span(),
                "bounds",
                unit_of(steps[i].kind),
            )?);
        }
    }
    if let Some(priors) = &raw.priors {
        for (key, p) in priors {
            let i = resolve(src, &name, &steps, key)?;
            if steps[i].prior.is_some() {
                return Err(src.error(
                    key.span(),
                    format!("prior for `{name}.{}` given twice", steps[i].name),
                ));
            }
            steps[i].prior = Some(prior_sigma(src, p, unit_of(steps[i].kind))?);
        }
    }
    let joint = match &raw.joint {
        Some(j) => Some(parse_joint(src, &name, &steps, j)?),
        None => None,
    };
    let mass = raw
        .mass
        .as_ref()
        .map(|m| super::compliance::parse_mass(src, m, &format!("link `{name}` mass")))
        .transpose()?;
    let compliance = raw
        .compliance
        .as_ref()
        .map(|c| super::compliance::parse_compliance(src, c, &name, joint.as_ref().map(|j| j.kind)))
        .transpose()?;
    Ok(LinkSpec {
        name,
        convention,
        steps,
        joint,
        mass,
        compliance,
    })
}

/// Finds the step a label (`"d"`, `"Tz"`, a step name) refers to.
fn resolve(
    src: &Source<'_>,
    link: &str,
    steps: &[StepSpec],
    label: &Spanned<String>,
) -> Result<usize, ModelError> {
    let l = label.get_ref();
    steps
        .iter()
        .position(|s| s.key.as_deref() == Some(l.as_str()) || &s.name == l)
        .ok_or_else(|| {
            let names: Vec<String> = steps
                .iter()
                .map(|s| match &s.key {
                    Some(k) if k != &s.name => format!("{k} ({})", s.name),
                    _ => s.name.clone(),
                })
                .collect();
            src.error(
                label.span(),
                format!(
                    "link `{link}` has no step `{l}` (expected one of {})",
                    names.join(", ")
                ),
            )
        })
}

fn parse_joint(
    src: &Source<'_>,
    link: &str,
    steps: &[StepSpec],
    j: &Spanned<RawJoint>,
) -> Result<JointSpec, ModelError> {
    let raw = j.get_ref();
    let kind = match raw.kind.get_ref().as_str() {
        "revolute" => JointKind::Revolute,
        "prismatic" => JointKind::Prismatic,
        other => {
            return Err(src.error(
                raw.kind.span(),
                format!("unknown joint kind `{other}` (expected \"revolute\" or \"prismatic\")"),
            ));
        }
    };
    let step = match &raw.step {
        Some(label) => resolve(src, link, steps, label)?,
        None => {
            // The link's first Rz for a revolute joint, its first Tz for a prismatic one.
            let wanted = match kind {
                JointKind::Revolute => StepKind::Rz,
                JointKind::Prismatic => StepKind::Tz,
            };
            steps.iter().position(|s| s.kind == wanted).ok_or_else(|| {
                src.error(j.span(), format!("link `{link}` has no {wanted} step for its {} joint (name one with `step = \"...\"`)", super::joint_kind_str(kind)))
            })?
        }
    };
    let on = steps[step].kind;
    if on.is_rotation() != (kind == JointKind::Revolute) {
        return Err(src.error(
            j.span(),
            format!(
                "a {} joint cannot add to the {on} step `{link}.{}` (revolute joints add to rotations, prismatic to translations)",
                super::joint_kind_str(kind),
                steps[step].name
            ),
        ));
    }
    let unit = match kind {
        JointKind::Revolute => "deg",
        JointKind::Prismatic => "mm",
    };
    let limits = range(
        src,
        raw.limits.get_ref(),
        raw.limits.span(),
        "joint limits",
        unit,
    )?;
    Ok(JointSpec { kind, step, limits })
}

fn parse_mapping(
    src: &Source<'_>,
    m: &Spanned<RawMapping>,
    kinds: &[JointKind],
) -> Result<JointMapping, ModelError> {
    let raw = m.get_ref();
    let n = kinds.len();
    let check_len = |v: &Spanned<Vec<f64>>, what: &str| -> Result<Vec<f64>, ModelError> {
        if v.get_ref().len() != n {
            return Err(src.error(
                v.span(),
                format!(
                    "mapping `{what}` has {} values, the model has {n} joints",
                    v.get_ref().len()
                ),
            ));
        }
        if let Some(bad) = v
            .get_ref()
            .iter()
            .find(|x| x.is_nan() || x.abs() > MAX_LENGTH_MM)
        {
            return Err(src.error(
                v.span(),
                format!(
                    "mapping `{what}` has the value {bad:?}, expected finite numbers in [-{MAX_LENGTH_MM}, {MAX_LENGTH_MM}] (deg, mm for a prismatic joint)"
                ),
            ));
        }
        Ok(v.get_ref().clone())
    };
    let sign = match &raw.sign {
        Some(s) => check_len(s, "sign")?,
        None => vec![1.0; n],
    };
    let offset: Vec<f64> = match &raw.offset {
        Some(o) => check_len(o, "offset")?
            .into_iter()
            .zip(kinds)
            .map(|(v, &k)| joint_to_internal(k, v))
            .collect(),
        None => vec![0.0; n],
    };
    let coupling = match &raw.coupling {
        Some(c) => {
            let rows = c.get_ref();
            if rows
                .iter()
                .flatten()
                .any(|x| x.is_nan() || x.abs() > MAX_LENGTH_MM)
            {
                return Err(src.error(
                    c.span(),
                    "mapping `coupling` must hold finite numbers".to_string(),
                ));
            }
            if rows.len() != n || rows.iter().any(|r| r.len() != n) {
                return Err(src.error(
                    c.span(),
                    format!("mapping `coupling` must be {n}×{n} (one row of {n} values per joint)"),
                ));
            }
            DMatrix::from_fn(n, n, |i, j| rows[i][j])
        }
        None => DMatrix::identity(n, n),
    };
    JointMapping::new(sign, offset, coupling)
        .map_err(|e| src.error(m.span(), format!("mapping: {e}")))
}
