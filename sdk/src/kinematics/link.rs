//! Links of a chain: elementary steps, and the joint that moves a link.

use super::step::Step;

/// How a joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JointKind {
    /// Rotation about the designated step's axis; joint value in rad.
    Revolute,
    /// Translation along the designated step's axis; joint value in mm.
    Prismatic,
}

/// A joint variable added to one step of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Revolute (adds to a rotation step) or prismatic (adds to a translation step).
    pub kind: JointKind,
    /// Index in `link.steps` of the step the joint variable adds to.
    pub step: usize,
    /// Lower and upper joint limit (rad or mm).
    pub limits: (f64, f64),
}

/// A link: an ordered product of elementary steps, optionally moved by one joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// Link name as used in parameter names ("B", "1", …).
    pub name: String,
    /// The steps, applied left to right.
    pub steps: Vec<Step>,
    /// The joint that moves this link, if any.
    pub joint: Option<Joint>,
}
