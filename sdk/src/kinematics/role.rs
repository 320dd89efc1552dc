//! What each error parameter stands for in a calibration engineer's terms, and the order in
//! which a member of a group the data cannot tell apart is kept: the tool point first, then
//! the tool's orientation, the joint offsets, the link parameters, the base, the compliances.

use super::{Chain, ParameterClass};

/// The part of the robot an error parameter corrects.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum ParameterRole {
    /// A translation step of the last link: where the tool point (TCP, marker, reflector) is
    /// on the flange.
    ToolPoint,
    /// Another step of the last link (not its joint's): the tool's orientation.
    ToolOrientation,
    /// The step a joint's variable adds to: the joint's zero offset.
    JointOffset,
    /// Any other step of a link from the first joint on: lengths, twists, misalignments.
    Link,
    /// A step of a link before the first joint: where the robot stands.
    Base,
    /// A joint's compliance under gravity.
    Compliance,
}

impl ParameterRole {
    /// The role of every error parameter of `chain`, in δ order.
    pub fn of(chain: &Chain) -> Vec<ParameterRole> {
        let last = chain.links.len().saturating_sub(1);
        let first_joint = chain
            .links
            .iter()
            .position(|l| l.joint.is_some())
            .unwrap_or(chain.links.len());
        chain
            .error_parameters()
            .iter()
            .map(|p| {
                let joint_step = chain.links[p.link].joint.as_ref().map(|j| j.step);
                if p.class == ParameterClass::Compliance {
                    ParameterRole::Compliance
                } else if joint_step == Some(p.step) {
                    ParameterRole::JointOffset
                } else if p.link == last && !p.kind.is_rotation() {
                    ParameterRole::ToolPoint
                } else if p.link == last {
                    ParameterRole::ToolOrientation
                } else if p.link < first_joint {
                    ParameterRole::Base
                } else {
                    ParameterRole::Link
                }
            })
            .collect()
    }

    /// The default order of preference over `chain`'s error parameters (indices into δ): by
    /// role as listed in [`ParameterRole`], chain order within a role.
    pub fn default_order(chain: &Chain) -> Vec<usize> {
        let roles = ParameterRole::of(chain);
        let mut order: Vec<usize> = (0..roles.len()).collect();
        order.sort_by_key(|&i| (roles[i], i));
        order
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{Joint, JointKind, Link, Step, StepKind};
    use ParameterRole::{Base, JointOffset, ToolOrientation, ToolPoint};

    fn step(kind: StepKind, name: &str, identify: bool) -> Step {
        Step {
            kind,
            value: 0.0,
            identify,
            name: name.into(),
        }
    }

    #[test]
    fn tool_point_comes_first_and_the_base_last() {
        let revolute = |step| {
            Some(Joint {
                kind: JointKind::Revolute,
                step,
                limits: (-3.0, 3.0),
            })
        };
        let chain = Chain::new(vec![
            Link {
                name: "B".into(),
                steps: vec![
                    step(StepKind::Tz, "B.Tz", true),
                    step(StepKind::Rz, "B.Rz", true),
                ],
                joint: None,
            },
            Link {
                name: "1".into(),
                steps: vec![
                    step(StepKind::Rz, "1.theta", true),
                    step(StepKind::Tz, "1.Tz", true),
                ],
                joint: revolute(0),
            },
            Link {
                name: "T".into(),
                steps: vec![
                    step(StepKind::Rz, "T.theta", true),
                    step(StepKind::Tx, "T.Tx", true),
                    step(StepKind::Ry, "T.Ry", true),
                ],
                joint: revolute(0),
            },
        ]);
        assert_eq!(
            ParameterRole::of(&chain),
            vec![
                Base,
                Base,
                JointOffset,
                ParameterRole::Link,
                JointOffset,
                ToolPoint,
                ToolOrientation
            ]
        );
        assert_eq!(
            ParameterRole::default_order(&chain),
            vec![5, 6, 2, 4, 3, 0, 1]
        );
    }
}
