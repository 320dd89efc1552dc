//! Whether a joint configuration is a good place to measure: inside the joint limits with a
//! margin, and away from the wrist, elbow and shoulder singularities of a 6R arm.

use nalgebra::Vector3;
use robcal_sdk::kinematics::{Chain, JointKind};

use crate::job::PlanSection;

/// The margins a planned pose keeps.
#[derive(Debug, Clone, PartialEq)]
pub struct Feasibility {
    /// Joint limits shrunk by the margin (rad / mm).
    limits: Vec<(f64, f64)>,
    /// Whether the chain is a 6R arm (singularity checks apply).
    six_r: bool,
    /// Smallest |sin| of the angle between joint axes 4 and 6.
    wrist: f64,
    /// Smallest |sin| of the elbow angle (0 = stretched or folded).
    elbow: f64,
    /// Smallest distance of the wrist centre from joint 1's axis (mm).
    shoulder: f64,
}

/// Why a configuration is not feasible.
#[derive(Debug, Clone, PartialEq)]
pub enum Infeasible {
    /// A joint inside its limits but within the margin (joint index from 0).
    NearLimit(usize),
    /// Near the wrist singularity (|sin| of the 4–6 axis angle).
    Wrist(f64),
    /// Near the elbow singularity (|sin| of the elbow angle).
    Elbow(f64),
    /// Wrist centre near joint 1's axis (mm).
    Shoulder(f64),
}

impl std::fmt::Display for Infeasible {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Infeasible::NearLimit(j) => write!(f, "joint {} within the limit margin", j + 1),
            Infeasible::Wrist(s) => write!(
                f,
                "near the wrist singularity (axes 4 and 6 {:.1}° apart)",
                s.asin().to_degrees()
            ),
            Infeasible::Elbow(s) => write!(
                f,
                "near the elbow singularity ({:.1}° from stretched)",
                s.asin().to_degrees()
            ),
            Infeasible::Shoulder(d) => write!(
                f,
                "near the shoulder singularity (wrist centre {d:.0} mm from axis 1)"
            ),
        }
    }
}

impl Feasibility {
    /// The margins of `[plan]` for `chain`; `singularities` false checks the limits only.
    pub fn new(chain: &Chain, plan: &PlanSection, singularities: bool) -> Feasibility {
        let kinds = chain.joint_kinds();
        let limits = chain
            .joint_limits()
            .into_iter()
            .zip(&kinds)
            .map(|((lo, hi), kind)| {
                let m = match kind {
                    JointKind::Revolute => plan.limit_margin.to_radians(),
                    JointKind::Prismatic => plan.limit_margin,
                };
                // A range narrower than two margins keeps its middle.
                let m = m.min(0.5 * (hi - lo));
                (lo + m, hi - m)
            })
            .collect();
        let six_r = singularities
            && kinds.len() >= 6
            && kinds[..6].iter().all(|k| *k == JointKind::Revolute);
        Feasibility {
            limits,
            six_r,
            wrist: plan.wrist_margin.to_radians().sin(),
            elbow: plan.elbow_margin.to_radians().sin(),
            shoulder: plan.shoulder_margin,
        }
    }

    /// `Ok` when `q` (model joints, rad / mm) keeps every margin.
    pub fn check(&self, chain: &Chain, q: &[f64]) -> Result<(), Infeasible> {
        for (i, (v, (lo, hi))) in q.iter().zip(&self.limits).enumerate() {
            if v < lo || v > hi {
                return Err(Infeasible::NearLimit(i));
            }
        }
        if !self.six_r {
            return Ok(());
        }
        let m = Margins::of(chain, q);
        if m.wrist < self.wrist {
            return Err(Infeasible::Wrist(m.wrist));
        }
        if let Some(e) = m.elbow
            && e < self.elbow
        {
            return Err(Infeasible::Elbow(e));
        }
        if m.shoulder < self.shoulder {
            return Err(Infeasible::Shoulder(m.shoulder));
        }
        Ok(())
    }
}

/// Distances of a 6R configuration from its singularities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Margins {
    /// |sin| of the angle between joint axes 4 and 6.
    pub wrist: f64,
    /// |sin| of the elbow angle, when axes 2 and 3 are parallel.
    pub elbow: Option<f64>,
    /// Distance of the wrist centre from joint 1's axis (mm).
    pub shoulder: f64,
}

impl Margins {
    /// The margins at model joints `q` of a 6R chain, from its joint axes (the angular and
    /// linear columns of the joint Jacobian give each axis line).
    pub fn of(chain: &Chain, q: &[f64]) -> Margins {
        let (pose, j) = chain.joint_jacobian(q, &[]);
        let p = pose.translation.vector;
        let axis = |i: usize| -> (Vector3<f64>, Vector3<f64>) {
            let w: Vector3<f64> = j.fixed_view::<3, 1>(3, i).into();
            let v: Vector3<f64> = j.fixed_view::<3, 1>(0, i).into();
            // v = w × (p − o): p + w × v lies on the axis.
            (p + w.cross(&v), w)
        };
        let (o1, w1) = axis(0);
        let (o2, w2) = axis(1);
        let (o3, w3) = axis(2);
        let (_, w4) = axis(3);
        let (o5, w5) = axis(4);
        let (o6, w6) = axis(5);
        let centre = closest_point(o6, w6, o5, w5);
        let off_axis = |c: Vector3<f64>, o: Vector3<f64>, w: Vector3<f64>| {
            let r = c - o;
            r - w * w.dot(&r)
        };
        let shoulder = off_axis(centre, o1, w1).norm();
        let elbow = (w2.cross(&w3).norm() < 1e-6).then(|| {
            let (r2, r3) = (off_axis(centre, o2, w2), off_axis(centre, o3, w2));
            let d = r2.norm() * r3.norm();
            if d > 0.0 {
                r2.cross(&r3).norm() / d
            } else {
                0.0
            }
        });
        Margins {
            wrist: w4.cross(&w6).norm(),
            elbow,
            shoulder,
        }
    }
}

/// The point of line (o, w) nearest to line (p, u) (w, u unit); `o` for parallel lines.
fn closest_point(
    o: Vector3<f64>,
    w: Vector3<f64>,
    p: Vector3<f64>,
    u: Vector3<f64>,
) -> Vector3<f64> {
    let r = o - p;
    let b = w.dot(&u);
    let denom = 1.0 - b * b;
    if denom < 1e-12 {
        return o;
    }
    let t = (b * u.dot(&r) - w.dot(&r)) / denom;
    o + w * t
}
