//! Link conventions: Denavit–Hartenberg (Eq. 1), Hayati–Mirmirani (Eq. 2) and the
//! six-parameter frame used for base and tool links.

use super::link::{Joint, JointKind, Link};
use super::step::{Step, StepKind};

impl Link {
    /// A link of free steps `(kind, nominal)` (mm / rad), each named `"<link>.<kind>"`.
    pub fn from_steps(name: &str, steps: &[(StepKind, f64)]) -> Link {
        Link {
            name: name.to_owned(),
            steps: steps.iter().map(|&(k, v)| Step::new(name, k, v)).collect(),
            joint: None,
        }
    }

    /// Denavit–Hartenberg link Rz(θ)·Tz(d)·Tx(l)·Rx(α) (Eq. 1); θ, α in rad, d, l in mm.
    pub fn dh(name: &str, theta: f64, d: f64, l: f64, alpha: f64) -> Link {
        use StepKind::*;
        Link::from_steps(name, &[(Rz, theta), (Tz, d), (Tx, l), (Rx, alpha)])
    }

    /// Hayati–Mirmirani link Rz(θ)·Tx(l)·Rx(α)·Ry(β) (Eq. 2), for parallel axes; angles in rad,
    /// l in mm.
    pub fn hm(name: &str, theta: f64, l: f64, alpha: f64, beta: f64) -> Link {
        use StepKind::*;
        Link::from_steps(name, &[(Rz, theta), (Tx, l), (Rx, alpha), (Ry, beta)])
    }

    /// Six-parameter frame Tx·Ty·Tz·Rx·Ry·Rz (mm, rad), for base and tool links.
    pub fn frame(name: &str, values: [f64; 6]) -> Link {
        use StepKind::*;
        let kinds = [Tx, Ty, Tz, Rx, Ry, Rz];
        let steps: Vec<(StepKind, f64)> = kinds.into_iter().zip(values).collect();
        Link::from_steps(name, &steps)
    }

    /// Adds a joint to the link's first Rz (revolute) or first Tz (prismatic).
    ///
    /// # Panics
    /// When the link has no such step.
    pub fn with_joint(mut self, kind: JointKind, limits: (f64, f64)) -> Link {
        let wanted = match kind {
            JointKind::Revolute => StepKind::Rz,
            JointKind::Prismatic => StepKind::Tz,
        };
        let step = self
            .steps
            .iter()
            .position(|s| s.kind == wanted)
            .unwrap_or_else(|| panic!("link {} has no {wanted} step for its joint", self.name));
        self.joint = Some(Joint { kind, step, limits });
        self
    }

    /// Marks the steps of the given kinds as identified (every step of each kind).
    pub fn identifying(mut self, kinds: &[StepKind]) -> Link {
        for s in &mut self.steps {
            if kinds.contains(&s.kind) {
                s.identify = true;
            }
        }
        self
    }
}
