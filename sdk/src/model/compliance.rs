//! Masses, payload, gravity and joint compliances in a robot TOML: what the file says, its
//! validation, and the [`Compliance`] of the chain built from it.
//!
//! ```toml
//! gravity = [0.0, 0.0, -9.81]                        # m/s², robot base frame (the default)
//!
//! [payload]                                          # kg; centre of mass in the tool frame (mm)
//! kg = 10.0
//! com = [0.0, 0.0, 50.0]
//!
//! [[links]]
//! name = "2"
//! …
//! mass = { kg = 40.0, com = [0.0, 0.0, 0.0] }        # kg; centre of mass in the link's frame (mm)
//! compliance = { value = 0.0, identify = true, prior = 1e-6 }   # rad/(N·m)
//! ```

use nalgebra::Vector3;
use serde::Serialize;
use toml::Spanned;

use super::bounds::prior_sigma;
use super::error::Source;
use super::raw::{RawCompliance, RawMass};
use super::{LinkSpec, ModelError};
use crate::kinematics::JointKind;
use crate::kinematics::compliance::{Compliance, JointCompliance, Mass};

/// Largest mass accepted (kg).
pub const MAX_MASS_KG: f64 = 1e5;
/// Largest compliance magnitude accepted (rad/(N·m)).
pub const MAX_COMPLIANCE: f64 = 1.0;

/// A point mass as written: kg, centre of mass in mm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MassSpec {
    /// Mass (kg).
    pub kg: f64,
    /// Centre of mass (mm) in the link's frame (the tool frame for the payload).
    pub com: [f64; 3],
}

impl MassSpec {
    fn mass(&self) -> Mass {
        Mass {
            kg: self.kg,
            com: Vector3::from(self.com),
        }
    }
}

/// A joint's compliance as written (rad/(N·m)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ComplianceSpec {
    /// Nominal compliance c (rad/(N·m)).
    pub value: f64,
    /// Whether its error parameter `<link>.c` is identified.
    pub identify: bool,
    /// Prior σ of δ (rad/(N·m)); `None` = the `[priors] compliance` default.
    pub prior: Option<f64>,
}

/// The parameter name of a link's compliance.
pub(crate) fn compliance_name(link: &str) -> String {
    format!("{link}.c")
}

/// `mass = { kg, com }` of link `what` (or the payload).
pub(super) fn parse_mass(
    src: &Source<'_>,
    raw: &Spanned<RawMass>,
    what: &str,
) -> Result<MassSpec, ModelError> {
    let m = raw.get_ref();
    let kg = *m.kg.get_ref();
    if !(kg.is_finite() && (0.0..=MAX_MASS_KG).contains(&kg)) {
        return Err(src.error(
            m.kg.span(),
            format!("{what} `kg` is {kg:?}, expected a finite mass in [0, {MAX_MASS_KG}] kg"),
        ));
    }
    let com = match &m.com {
        None => [0.0; 3],
        Some(c) => match c.get_ref().as_slice() {
            &[x, y, z]
                if [x, y, z]
                    .iter()
                    .all(|v| v.is_finite() && v.abs() <= super::MAX_LENGTH_MM) =>
            {
                [x, y, z]
            }
            values => {
                return Err(src.error(
                    c.span(),
                    format!(
                        "{what} `com` must be three finite numbers [x, y, z] in mm, found {values:?}"
                    ),
                ));
            }
        },
    };
    Ok(MassSpec { kg, com })
}

/// `compliance = { value, identify, prior }` of `link`, which must carry a revolute joint.
pub(super) fn parse_compliance(
    src: &Source<'_>,
    raw: &Spanned<RawCompliance>,
    link: &str,
    joint: Option<JointKind>,
) -> Result<ComplianceSpec, ModelError> {
    if joint != Some(JointKind::Revolute) {
        return Err(src.error(
            raw.span(),
            format!(
                "link `{link}` compliance: only a link with a revolute joint can be compliant \
                 (expected `joint = {{ kind = \"revolute\", … }}` on the link)"
            ),
        ));
    }
    let c = raw.get_ref();
    let value = match &c.value {
        None => 0.0,
        Some(v) => {
            let x = *v.get_ref();
            if !(x.is_finite() && x.abs() <= MAX_COMPLIANCE) {
                return Err(src.error(
                    v.span(),
                    format!(
                        "link `{link}` compliance `value` is {x:?}, expected a finite number in \
                         [-{MAX_COMPLIANCE}, {MAX_COMPLIANCE}] rad/(N·m)"
                    ),
                ));
            }
            x
        }
    };
    let prior = c
        .prior
        .as_ref()
        .map(|p| prior_sigma(src, p, "rad/(N·m)"))
        .transpose()?;
    Ok(ComplianceSpec {
        value,
        identify: c.identify,
        prior,
    })
}

/// `gravity = [x, y, z]` (m/s²).
pub(super) fn parse_gravity(
    src: &Source<'_>,
    v: &Spanned<Vec<f64>>,
) -> Result<[f64; 3], ModelError> {
    match v.get_ref().as_slice() {
        &[x, y, z] if [x, y, z].iter().all(|g| g.is_finite() && g.abs() <= 1e3) => Ok([x, y, z]),
        values => Err(src.error(
            v.span(),
            format!(
                "`gravity` must be three finite numbers [x, y, z] in m/s² (robot base frame), \
                 found {values:?}"
            ),
        )),
    }
}

/// The chain's [`Compliance`] from the links as written, the payload and gravity.
pub(super) fn build(
    links: &[LinkSpec],
    payload: Option<MassSpec>,
    gravity: [f64; 3],
) -> Compliance {
    let mut joint = 0;
    let mut joints = Vec::new();
    for l in links {
        if l.joint.is_some() {
            if let Some(c) = &l.compliance {
                joints.push(JointCompliance {
                    joint,
                    value: c.value,
                    identify: c.identify,
                    name: compliance_name(&l.name),
                });
            }
            joint += 1;
        }
    }
    Compliance {
        masses: links
            .iter()
            .enumerate()
            .filter_map(|(i, l)| l.mass.map(|m| (i, m.mass())))
            .collect(),
        payload: payload.map(|m| m.mass()),
        gravity: Vector3::from(gravity),
        joints,
    }
}
