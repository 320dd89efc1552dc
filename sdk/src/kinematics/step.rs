//! Elementary transforms: the six kinds of step a link is made of.

use std::fmt;
use std::str::FromStr;

/// The kind of an elementary transform: a translation along, or a rotation about, one axis of
/// the current frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub enum StepKind {
    /// Translation along x (mm).
    Tx,
    /// Translation along y (mm).
    Ty,
    /// Translation along z (mm).
    Tz,
    /// Rotation about x (rad).
    Rx,
    /// Rotation about y (rad).
    Ry,
    /// Rotation about z (rad).
    Rz,
}

impl StepKind {
    /// Every kind, in the order Tx, Ty, Tz, Rx, Ry, Rz.
    pub const ALL: [StepKind; 6] = [
        StepKind::Tx,
        StepKind::Ty,
        StepKind::Tz,
        StepKind::Rx,
        StepKind::Ry,
        StepKind::Rz,
    ];

    /// `true` for Rx, Ry, Rz (value in rad), `false` for Tx, Ty, Tz (value in mm).
    pub fn is_rotation(self) -> bool {
        matches!(self, StepKind::Rx | StepKind::Ry | StepKind::Rz)
    }

    /// The axis of the current frame the step acts along or about: 0 = x, 1 = y, 2 = z.
    pub fn axis(self) -> usize {
        match self {
            StepKind::Tx | StepKind::Rx => 0,
            StepKind::Ty | StepKind::Ry => 1,
            StepKind::Tz | StepKind::Rz => 2,
        }
    }

    /// The name used in files and parameter names: "Tx" … "Rz".
    pub fn as_str(self) -> &'static str {
        match self {
            StepKind::Tx => "Tx",
            StepKind::Ty => "Ty",
            StepKind::Tz => "Tz",
            StepKind::Rx => "Rx",
            StepKind::Ry => "Ry",
            StepKind::Rz => "Rz",
        }
    }
}

impl fmt::Display for StepKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A step kind name that is none of Tx, Ty, Tz, Rx, Ry, Rz.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseStepKindError(pub String);

impl fmt::Display for ParseStepKindError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "unknown step kind `{}` (expected one of Tx, Ty, Tz, Rx, Ry, Rz)",
            self.0
        )
    }
}

impl std::error::Error for ParseStepKindError {}

impl FromStr for StepKind {
    type Err = ParseStepKindError;

    /// Parses "Tx" … "Rz" (exact case).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        StepKind::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| ParseStepKindError(s.to_owned()))
    }
}

/// One elementary transform of a link, with its nominal value and whether its error
/// parameter δ is identified.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// What the step does.
    pub kind: StepKind,
    /// Nominal value: mm for translations, rad for rotations.
    pub value: f64,
    /// `true` when an error parameter δ on this step is identified.
    pub identify: bool,
    /// Parameter name `"<link>.<step>"`, e.g. `"2.Tx"`.
    pub name: String,
}

impl Step {
    /// A step named `"<link>.<kind>"`, not identified.
    pub fn new(link: &str, kind: StepKind, value: f64) -> Step {
        Step {
            kind,
            value,
            identify: false,
            name: format!("{link}.{kind}"),
        }
    }
}
