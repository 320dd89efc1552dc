//! Joint compliance under gravity: the weight of the links and the payload loads every joint
//! with a torque τ(q) that changes with the pose, and a compliant joint gives way by
//! Δq = c·τ(q). No geometric parameter can absorb this, so each compliance c is an error
//! parameter of its own ([`ParameterClass::Compliance`](super::ParameterClass)).
//!
//! Units: masses in kg, centres of mass in mm (in their link's frame), gravity in m/s², torques
//! in N·m, compliance in rad/(N·m). Only revolute joints are compliant.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::link::Link;
use super::step::StepKind;

/// Standard gravity of a floor-mounted robot in its base frame: 9.81 m/s² along −z (m/s²).
pub const DEFAULT_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

/// A point mass carried by a link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mass {
    /// Mass (kg).
    pub kg: f64,
    /// Centre of mass in the link's frame, the frame at the end of the link's steps (mm).
    pub com: Vector3<f64>,
}

/// One compliant joint.
#[derive(Debug, Clone, PartialEq)]
pub struct JointCompliance {
    /// The joint (0-based, chain joint order).
    pub joint: usize,
    /// Nominal compliance c (rad/(N·m)); its error parameter δ adds to it.
    pub value: f64,
    /// `true` when δ of this compliance is identified.
    pub identify: bool,
    /// Parameter name `"<link>.c"`.
    pub name: String,
}

/// The gravity load of a chain and the compliance of its joints.
#[derive(Debug, Clone, PartialEq)]
pub struct Compliance {
    /// Point masses by link index (a link may carry several).
    pub masses: Vec<(usize, Mass)>,
    /// The payload, in the tool frame (the frame at the end of the chain).
    pub payload: Option<Mass>,
    /// Gravity (m/s²) in the robot's base frame: the frame at the end of the chain's first
    /// link, so that a base link that places the robot in a measuring frame turns it with the
    /// robot. [`DEFAULT_GRAVITY`] for a floor-mounted robot.
    pub gravity: Vector3<f64>,
    /// The compliant joints, in joint order.
    pub joints: Vec<JointCompliance>,
}

impl Default for Compliance {
    fn default() -> Self {
        Compliance {
            masses: Vec::new(),
            payload: None,
            gravity: Vector3::from(DEFAULT_GRAVITY),
            joints: Vec::new(),
        }
    }
}

impl Compliance {
    /// Number of identified compliances (error parameters of the compliance class).
    pub fn identified_count(&self) -> usize {
        self.joints.iter().filter(|j| j.identify).count()
    }

    /// Whether any mass loads the chain.
    pub fn is_loaded(&self) -> bool {
        self.masses.iter().any(|(_, m)| m.kg != 0.0) || self.payload.is_some_and(|m| m.kg != 0.0)
    }
}

/// One elementary transform as an isometry (mm, rad).
fn elementary(kind: StepKind, value: f64) -> Isometry3<f64> {
    let mut axis = Vector3::zeros();
    axis[kind.axis()] = 1.0;
    if kind.is_rotation() {
        Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_scaled_axis(axis * value),
        )
    } else {
        Isometry3::from_parts(Translation3::from(axis * value), UnitQuaternion::identity())
    }
}

/// Gravity torque about every joint (N·m, chain joint order; 0 for a prismatic joint) of the
/// undeflected chain of `links` loaded by `load` at joints `q` (rad/mm) with the geometric
/// errors `delta_geometric` (the geometric part of δ, chain order; empty = nominal):
/// τ_j = Σ_i a_j · ((r_i − o_j) × m_i g) over the masses i beyond joint j, with a_j the joint's
/// axis and o_j its origin, r_i the mass's position (m). It is the generalised gravity force
/// −∂V/∂q_j of the potential energy V = −Σ m_i g·r_i.
///
/// # Panics
/// When `q` is not one value per joint.
pub fn gravity_torques(
    links: &[Link],
    load: &Compliance,
    q: &[f64],
    delta_geometric: &[f64],
) -> Vec<f64> {
    let joints = links.iter().filter(|l| l.joint.is_some()).count();
    assert_eq!(q.len(), joints, "one joint value per joint");
    let mut tau = vec![0.0; q.len()];
    if !load.is_loaded() {
        return tau;
    }
    // Walk the chain: joint axes (revolute only), then masses at the end of their links.
    let mut pose = Isometry3::identity();
    let mut axes: Vec<Option<(Point3<f64>, Vector3<f64>)>> = Vec::with_capacity(q.len());
    let mut weights: Vec<(Point3<f64>, Vector3<f64>, usize)> = Vec::new();
    let mut gravity = load.gravity;
    let (mut d, mut j) = (0usize, 0usize);
    let last = links.len().saturating_sub(1);
    for (li, link) in links.iter().enumerate() {
        let joint_step = link.joint.as_ref().map(|jt| jt.step);
        for (si, step) in link.steps.iter().enumerate() {
            let mut value = step.value;
            if step.identify {
                value += delta_geometric.get(d).copied().unwrap_or(0.0);
                d += 1;
            }
            if joint_step == Some(si) {
                value += q[j];
                let axis = step.kind.is_rotation().then(|| {
                    let mut a = Vector3::zeros();
                    a[step.kind.axis()] = 1.0;
                    (Point3::from(pose.translation.vector), pose.rotation * a)
                });
                axes.push(axis);
                j += 1;
            }
            pose *= elementary(step.kind, value);
        }
        if li == 0 {
            gravity = pose.rotation * load.gravity;
        }
        // The joints before this link's end move it: those are the first `j`.
        for (_, m) in load.masses.iter().filter(|(l, _)| *l == li) {
            weights.push((pose * Point3::from(m.com), gravity * m.kg, j));
        }
        if li == last
            && let Some(m) = load.payload
        {
            weights.push((pose * Point3::from(m.com), gravity * m.kg, j));
        }
    }
    for (joint, axis) in axes.iter().enumerate() {
        let Some((origin, a)) = axis else { continue };
        tau[joint] = weights
            .iter()
            .filter(|(_, _, moved_by)| joint < *moved_by)
            .map(|(r, force, _)| a.dot(&((r - origin) / 1000.0).cross(force)))
            .sum();
    }
    tau
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::tests::irb2000;
    use crate::kinematics::{Chain, ParameterClass};

    /// The IRB2000 of Table 1 standing tilted (so gravity is not along the base link's z in the
    /// world frame), masses on links 2 and 4 off their frame origins, a payload off the TCP,
    /// shoulder and elbow compliant and identified.
    fn loaded_irb2000(c: f64) -> Chain {
        let mut chain = irb2000();
        chain.links[0].steps[3].value = 0.3; // B.Rx
        chain.links[0].steps[5].value = 2.0; // B.Rz
        let joint = |j: usize, name: &str| JointCompliance {
            joint: j,
            value: c,
            identify: true,
            name: name.into(),
        };
        chain.with_compliance(Compliance {
            masses: vec![
                (
                    3,
                    Mass {
                        kg: 40.0,
                        com: Vector3::new(30.0, -20.0, 10.0),
                    },
                ),
                (
                    5,
                    Mass {
                        kg: 25.0,
                        com: Vector3::new(0.0, 15.0, -40.0),
                    },
                ),
            ],
            payload: Some(Mass {
                kg: 20.0,
                com: Vector3::new(10.0, 0.0, 80.0),
            }),
            gravity: Vector3::from(DEFAULT_GRAVITY),
            joints: vec![joint(1, "2.c"), joint(2, "3.c")],
        })
    }

    /// Where a point fixed in link `link`'s frame (mm) is, by forward kinematics of the chain
    /// cut after that link with one more link translating to the point.
    fn point_on_link(chain: &Chain, link: usize, at: Vector3<f64>, q: &[f64]) -> Vector3<f64> {
        let mut links = chain.links[..=link].to_vec();
        links.push(Link::frame("P", [at.x, at.y, at.z, 0.0, 0.0, 0.0]));
        let cut = Chain::new(links);
        cut.position(&q[..cut.joint_count()], &[])
    }

    /// Potential energy (J) of the masses at q: V = −Σ m g·r, g turned with the base link.
    fn potential(chain: &Chain, q: &[f64]) -> f64 {
        let base = Chain::new(chain.links[..1].to_vec()).forward(&[], &[]);
        let g = base.rotation * chain.compliance.gravity;
        let last = chain.links.len() - 1;
        let masses = chain.compliance.masses.iter().copied();
        let payload = chain.compliance.payload.map(|m| (last, m));
        masses
            .chain(payload)
            .map(|(link, m)| -m.kg * g.dot(&(point_on_link(chain, link, m.com, q) / 1000.0)))
            .sum()
    }

    #[test]
    fn torques_are_minus_the_gradient_of_the_potential_energy() {
        let chain = loaded_irb2000(0.0);
        for q in [
            [0.4, -0.3, 0.5, 1.2, -0.8, 0.3],
            [-1.0, 0.5, -0.2, 0.1, 1.1, -2.0],
            [2.0, 1.1, 0.4, -0.7, 0.2, 0.9],
        ] {
            let tau = gravity_torques(&chain.links, &chain.compliance, &q, &[]);
            // Shoulder and elbow carry hundreds of N·m here: a test that could fail.
            assert!(tau[1].abs() > 50.0, "{tau:?}");
            for j in 0..q.len() {
                let h = 1e-6;
                let (mut plus, mut minus) = (q, q);
                plus[j] += h;
                minus[j] -= h;
                let expected = -(potential(&chain, &plus) - potential(&chain, &minus)) / (2.0 * h);
                assert!(
                    (tau[j] - expected).abs() < 1e-5 * (1.0 + expected.abs()),
                    "joint {j} at {q:?}: {} vs {expected}",
                    tau[j]
                );
            }
        }
    }

    #[test]
    fn the_loaded_arm_stands_at_q_plus_c_tau() {
        let c = 5e-7;
        let chain = loaded_irb2000(c);
        let rigid = irb2000();
        let mut rigid = rigid;
        rigid.links[0] = chain.links[0].clone();
        let q = [0.4, -0.3, 0.5, 1.2, -0.8, 0.3];
        let tau = gravity_torques(&chain.links, &chain.compliance, &q, &[]);
        let mut qd = q;
        qd[1] += c * tau[1];
        qd[2] += c * tau[2];
        let a = chain.forward(&q, &[]).translation.vector;
        let b = rigid.forward(&qd, &[]).translation.vector;
        assert!((a - b).norm() < 1e-9, "{a} vs {b}");
        // And the sag is there: more than 0.2 mm at 5e-7 rad/(N·m).
        let undeflected = rigid.forward(&q, &[]).translation.vector;
        assert!(
            (a - undeflected).norm() > 0.2,
            "{}",
            (a - undeflected).norm()
        );
    }

    #[test]
    fn inverse_kinematics_reaches_a_pose_of_the_loaded_arm() {
        use crate::kinematics::ik::{IkOptions, InverseKinematics};
        // The chain identifies its compliances: IK must still solve for the joints alone.
        let chain = loaded_irb2000(5e-6);
        let q = [0.4, -0.3, 0.5, 1.2, -0.8, 0.3];
        let target = chain.forward(&q, &[]);
        let mut ik = InverseKinematics::new(&chain, &[], &IkOptions::default());
        let got = ik
            .solve(&target, &[0.35, -0.25, 0.45, 1.1, -0.75, 0.35])
            .expect("a reachable pose");
        let miss = (chain.forward(&got, &[]).translation.vector - target.translation.vector).norm();
        assert!(miss < 1e-6, "missed by {miss} mm");
        let mut rigid = irb2000();
        rigid.links[0] = chain.links[0].clone();
        let sag = (rigid.forward(&got, &[]).translation.vector - target.translation.vector).norm();
        assert!(sag > 1.0, "the solution should allow for the sag: {sag} mm");
    }

    #[test]
    fn compliance_columns_match_central_differences() {
        let chain = loaded_irb2000(3e-7);
        let params = chain.error_parameters();
        let n = params.len();
        assert_eq!(n, 27);
        assert_eq!(params[25].name, "2.c");
        assert_eq!(params[26].class, ParameterClass::Compliance);
        let mut delta = vec![0.0; n];
        delta[8] = 0.002; // 1.Rx
        delta[25] = 1e-7;
        delta[26] = -2e-7;
        let q = [0.7, 0.2, -0.4, 0.9, 0.6, -1.3];
        let (pose, jac) = chain.parameter_jacobian(&q, &delta);
        assert!((pose.translation.vector - chain.position(&q, &delta)).norm() < 1e-12);
        for col in [25, 26] {
            let h = 1e-9;
            let (mut plus, mut minus) = (delta.clone(), delta.clone());
            plus[col] += h;
            minus[col] -= h;
            let (fp, fm) = (chain.forward(&q, &plus), chain.forward(&q, &minus));
            let dp = (fp.translation.vector - fm.translation.vector) / (2.0 * h);
            let dr = (fp.rotation * fm.rotation.inverse()).scaled_axis() / (2.0 * h);
            let analytic_p: Vector3<f64> = jac.fixed_view::<3, 1>(0, col).into_owned();
            let analytic_r: Vector3<f64> = jac.fixed_view::<3, 1>(3, col).into_owned();
            // ∂P/∂c is J_q·τ: hundreds of thousands of mm per rad/(N·m).
            assert!(analytic_p.norm() > 1e4, "{analytic_p}");
            assert!(
                (analytic_p - dp).norm() < 1e-5 * dp.norm(),
                "column {col}: {analytic_p} vs {dp}"
            );
            assert!(
                (analytic_r - dr).norm() < 1e-5 * dr.norm().max(1.0),
                "column {col}: {analytic_r} vs {dr}"
            );
        }
        // Folding δ into the chain predicts the same poses.
        let folded = chain.with_delta(&delta);
        let a = folded.forward(&q, &[]);
        let b = chain.forward(&q, &delta);
        assert!((a.translation.vector - b.translation.vector).norm() < 1e-9);
    }

    #[test]
    fn a_rigid_chain_is_not_loaded() {
        let chain = irb2000();
        assert_eq!(
            gravity_torques(&chain.links, &chain.compliance, &[0.1; 6], &[]),
            vec![0.0; 6]
        );
        assert_eq!(chain.error_parameter_count(), 25);
    }
}
