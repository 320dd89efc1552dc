//! The robot TOML as written, with spans, before validation.

use std::collections::BTreeMap;

use serde::Deserialize;
use toml::Spanned;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawModel {
    pub name: Spanned<String>,
    #[serde(default)]
    pub description: Option<String>,
    pub links: Spanned<Vec<Spanned<RawLink>>>,
    #[serde(default)]
    pub mapping: Option<Spanned<RawMapping>>,
    #[serde(default)]
    pub controller_model: Option<Vec<Spanned<String>>>,
    #[serde(default)]
    pub representatives: Option<Vec<Spanned<String>>>,
    #[serde(default)]
    pub controller_frame: Option<Spanned<RawControllerFrame>>,
    #[serde(default)]
    pub position_only: bool,
    #[serde(default)]
    pub calibrated_range: Option<Spanned<RawCalibratedRange>>,
    pub priors: Option<Spanned<RawPriors>>,
    #[serde(default)]
    pub gravity: Option<Spanned<Vec<f64>>>,
    #[serde(default)]
    pub payload: Option<Spanned<RawMass>>,
}

/// A point mass: `{ kg, com }` (kg, mm).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawMass {
    pub kg: Spanned<f64>,
    pub com: Option<Spanned<Vec<f64>>>,
}

/// A link's `compliance = { value, identify, prior }` (rad/(N·m)).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCompliance {
    pub value: Option<Spanned<f64>>,
    #[serde(default)]
    pub identify: bool,
    pub prior: Option<Spanned<f64>>,
}

/// The `[controller_frame]` table: the controller's base frame in the measuring frame.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawControllerFrame {
    pub position: Spanned<Vec<f64>>,
    pub angles: Spanned<Vec<f64>>,
}

/// The `[calibrated_range]` table: joint ranges (deg, mm) and TCP box (mm) of the data.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCalibratedRange {
    pub joints: Spanned<Vec<Spanned<Vec<f64>>>>,
    pub tcp_min: Spanned<Vec<f64>>,
    pub tcp_max: Spanned<Vec<f64>>,
}

/// The `[priors]` table: default prior σ by parameter kind (mm, deg).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPriors {
    pub length: Option<Spanned<f64>>,
    pub angle: Option<Spanned<f64>>,
    pub compliance: Option<Spanned<f64>>,
}

/// One `[[links]]` table; which keys are allowed depends on `convention`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawLink {
    pub name: Spanned<String>,
    pub convention: Spanned<String>,
    // DH / HM parameters (mm, deg).
    pub theta: Option<Spanned<f64>>,
    pub d: Option<Spanned<f64>>,
    pub l: Option<Spanned<f64>>,
    pub alpha: Option<Spanned<f64>>,
    pub beta: Option<Spanned<f64>>,
    // Frame parameters (mm, deg).
    #[serde(rename = "Tx")]
    pub tx: Option<Spanned<f64>>,
    #[serde(rename = "Ty")]
    pub ty: Option<Spanned<f64>>,
    #[serde(rename = "Tz")]
    pub tz: Option<Spanned<f64>>,
    #[serde(rename = "Rx")]
    pub rx: Option<Spanned<f64>>,
    #[serde(rename = "Ry")]
    pub ry: Option<Spanned<f64>>,
    #[serde(rename = "Rz")]
    pub rz: Option<Spanned<f64>>,
    // Free step list.
    pub steps: Option<Spanned<Vec<Spanned<RawStep>>>>,
    pub identify: Option<Vec<Spanned<String>>>,
    pub bounds: Option<BTreeMap<Spanned<String>, Spanned<Vec<f64>>>>,
    pub priors: Option<BTreeMap<Spanned<String>, Spanned<f64>>>,
    pub joint: Option<Spanned<RawJoint>>,
    pub mass: Option<Spanned<RawMass>>,
    pub compliance: Option<Spanned<RawCompliance>>,
}

/// One entry of a `steps = [...]` list.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawStep {
    pub kind: Spanned<String>,
    pub value: Spanned<f64>,
    pub name: Option<Spanned<String>>,
    #[serde(default)]
    pub identify: bool,
    pub bounds: Option<Spanned<Vec<f64>>>,
    pub prior: Option<Spanned<f64>>,
}

/// A link's `joint = { ... }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawJoint {
    pub kind: Spanned<String>,
    pub limits: Spanned<Vec<f64>>,
    pub step: Option<Spanned<String>>,
}

/// The `[mapping]` table (controller → model joints).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawMapping {
    pub sign: Option<Spanned<Vec<f64>>>,
    pub offset: Option<Spanned<Vec<f64>>>,
    pub coupling: Option<Spanned<Vec<Vec<f64>>>>,
}
