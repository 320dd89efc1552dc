//! The arm configuration of a six-axis arm's joints: on which side of axis 1 the wrist centre
//! is (shoulder) and on which side of the lower arm (elbow). Robot program formats name a
//! target's inverse-kinematics solution by them, with axis quadrants and signs that they read
//! from the joint values themselves.
//!
//! - shoulder: the wrist centre (the origin of axis 5) behind axis 1, at a negative x in the
//!   frame turned with axis 1 (the overhead area);
//! - elbow: the wrist centre on the side of the line through axes 2 and 3 it is on at the
//!   zero joints, or on the other.

use nalgebra::Vector3;

use super::chain::Chain;
use super::link::{JointKind, Link};

/// Where the wrist centre of a six-axis arm is, for one joint vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArmConfiguration {
    /// The wrist centre is behind axis 1 (negative x in the frame turned with axis 1).
    pub shoulder_behind: bool,
    /// The wrist centre is on the side of the line through axes 2 and 3 that it is on at the
    /// zero joints.
    pub elbow_as_at_zero: bool,
}

/// A six-axis arm's geometry, as its configuration is read: the chain up to axes 1, 2, 3 and 5.
#[derive(Debug, Clone)]
pub struct Arm {
    /// The chain up to and with the step of joint 1, 2, 3 and 5.
    upto: [Chain; 4],
    /// Which axis of its step frame joint 3 turns about (0 = x, 1 = y, 2 = z).
    axis3: usize,
    elbow_at_zero: f64,
}

impl Arm {
    /// The arm of a chain with six revolute joints (`None` for any other).
    pub fn new(chain: &Chain) -> Option<Arm> {
        let kinds = chain.joint_kinds();
        if kinds.len() != 6 || kinds.iter().any(|k| *k != JointKind::Revolute) {
            return None;
        }
        let upto = |joint: usize| -> Chain {
            let mut links: Vec<Link> = Vec::new();
            let mut seen = 0;
            for link in &chain.links {
                let mut link = link.clone();
                if let Some(j) = &link.joint {
                    if seen == joint {
                        link.steps.truncate(j.step + 1);
                        links.push(link);
                        break;
                    }
                    seen += 1;
                }
                links.push(link);
            }
            Chain::new(links)
        };
        let mut arm = Arm {
            upto: [upto(0), upto(1), upto(2), upto(4)],
            axis3: chain
                .links
                .iter()
                .filter_map(|l| l.joint.as_ref().map(|j| l.steps[j.step].kind.axis()))
                .nth(2)?,
            elbow_at_zero: 0.0,
        };
        arm.elbow_at_zero = arm.elbow(&[0.0; 6]);
        Some(arm)
    }

    /// The turn of the wrist centre about axis 3 from the line through axes 2 and 3 (sine,
    /// mm²): zero on the line (the elbow singularity), its sign the elbow side.
    fn elbow(&self, q: &[f64]) -> f64 {
        let o2 = self.upto[1].forward(&q[..2], &[]);
        let o3 = self.upto[2].forward(&q[..3], &[]);
        let wc = self.upto[3].position(&q[..5], &[]);
        let axis3: Vector3<f64> = o3.rotation * Vector3::ith(self.axis3, 1.0);
        let lower = o3.translation.vector - o2.translation.vector;
        let upper = wc - o3.translation.vector;
        axis3.dot(&lower.cross(&upper))
    }

    /// The configuration of model joints `q` (rad; at least five values).
    ///
    /// # Panics
    /// If `q` has fewer than five values.
    pub fn configuration(&self, q: &[f64]) -> ArmConfiguration {
        let a1 = self.upto[0].forward(&q[..1], &[]);
        let wc = self.upto[3].position(&q[..5], &[]);
        let in_a1 = a1.inverse_transform_point(&wc.into());
        ArmConfiguration {
            shoulder_behind: in_a1.x < 0.0,
            elbow_as_at_zero: self.elbow(q) * self.elbow_at_zero > 0.0,
        }
    }
}
