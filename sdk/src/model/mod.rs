//! The robot-model description: the schema of `configs/robots/*.toml`.
//!
//! A model file lists links (base first, tool last), each in one convention — `dh`
//! (Rz(θ)·Tz(d)·Tx(l)·Rx(α), Eq. 1), `hm` (Rz(θ)·Tx(l)·Rx(α)·Ry(β), Eq. 2), `frame`
//! (Tx·Ty·Tz·Rx·Ry·Rz, for base and tool) or `steps` (a free list) — with the error
//! parameters to identify, optional bounds on them, the joints with their limits and an
//! optional controller → model joint mapping. Lengths in mm, angles in degrees. The schema
//! is documented with an example in `docs/kinematics.md`.
//!
//! [`RobotModelFile`] keeps the values as written (file units) so that a calibrated model can be
//! written back in the same form; [`RobotModelFile::chain`] is the same model in internal units
//! (mm, rad).

mod bounds;
mod compliance;
mod error;
mod mapping;
mod parse;
mod range;
mod raw;
#[cfg(test)]
mod tests;
mod write;

use nalgebra::{Isometry3, Point3, Translation3};
use serde::Serialize;

pub use bounds::{MAX_ANGLE_DEG, MAX_LENGTH_MM};
pub use compliance::{ComplianceSpec, MAX_COMPLIANCE, MAX_MASS_KG, MassSpec};
pub use error::ModelError;
pub use mapping::JointMapping;
pub use range::{CalibratedRange, RangeExcess, describe_excesses};

use crate::kinematics::{
    Chain, Joint, JointKind, Link, ParameterRole, Step, StepKind, fixed_xyz_from_rotation,
    rotation_from_fixed_xyz,
};

/// How a link's steps are written in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Convention {
    /// Denavit–Hartenberg Rz(θ)·Tz(d)·Tx(l)·Rx(α) (Eq. 1), keys `theta d l alpha`.
    Dh,
    /// Hayati–Mirmirani Rz(θ)·Tx(l)·Rx(α)·Ry(β) (Eq. 2), keys `theta l alpha beta`.
    Hm,
    /// Six-parameter frame Tx·Ty·Tz·Rx·Ry·Rz, keys `Tx Ty Tz Rx Ry Rz` (default 0).
    Frame,
    /// A free list of steps, `steps = [{ kind, value, name?, identify?, bounds? }, …]`.
    Steps,
}

impl Convention {
    /// Every convention.
    pub const ALL: [Convention; 4] = [
        Convention::Dh,
        Convention::Hm,
        Convention::Frame,
        Convention::Steps,
    ];

    /// The name used in files: `dh`, `hm`, `frame`, `steps`.
    pub fn as_str(self) -> &'static str {
        match self {
            Convention::Dh => "dh",
            Convention::Hm => "hm",
            Convention::Frame => "frame",
            Convention::Steps => "steps",
        }
    }

    /// The keys of a fixed convention and the step each one sets, in chain order
    /// (empty for `steps`).
    pub fn keys(self) -> &'static [(&'static str, StepKind)] {
        use StepKind::*;
        match self {
            Convention::Dh => &[("theta", Rz), ("d", Tz), ("l", Tx), ("alpha", Rx)],
            Convention::Hm => &[("theta", Rz), ("l", Tx), ("alpha", Rx), ("beta", Ry)],
            Convention::Frame => &[
                ("Tx", Tx),
                ("Ty", Ty),
                ("Tz", Tz),
                ("Rx", Rx),
                ("Ry", Ry),
                ("Rz", Rz),
            ],
            Convention::Steps => &[],
        }
    }
}

/// One step as written: value and bounds in file units (mm, deg).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepSpec {
    /// The convention's key for the step (`"d"`, `"alpha"`, …); `None` in a `steps` link.
    pub key: Option<String>,
    /// The step part of the parameter name (`"Tz"` in `"1.Tz"`).
    pub name: String,
    /// What the step does.
    pub kind: StepKind,
    /// Nominal value (mm or deg).
    pub value: f64,
    /// Whether its error parameter is identified.
    pub identify: bool,
    /// Bounds on the error parameter δ (mm or deg), used by bounded solvers when identified.
    pub bounds: Option<(f64, f64)>,
    /// Prior standard deviation of δ (mm or deg): how far from nominal the step is believed
    /// to be before measuring. `None` = the model's `[priors]` default for its kind.
    pub prior: Option<f64>,
}

/// The `[priors]` table: the prior σ of every identified step without its own `prior`, by
/// kind (mm for translations, deg for rotations). The base link (the links before the first
/// joint) takes no default: where the robot stands in the measuring frame is unknown.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct PriorDefaults {
    /// Prior σ of a length error (mm).
    pub length: Option<f64>,
    /// Prior σ of an angle error (deg).
    pub angle: Option<f64>,
    /// Prior σ of a joint compliance (rad/(N·m)).
    pub compliance: Option<f64>,
}

/// A link's joint as written: limits in file units (deg or mm).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointSpec {
    /// Revolute or prismatic.
    #[serde(serialize_with = "serialize_joint_kind")]
    pub kind: JointKind,
    /// Index of the step the joint adds to.
    pub step: usize,
    /// Lower and upper limit (deg or mm).
    pub limits: (f64, f64),
}

fn serialize_joint_kind<S: serde::Serializer>(k: &JointKind, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(joint_kind_str(*k))
}

pub(crate) fn joint_kind_str(k: JointKind) -> &'static str {
    match k {
        JointKind::Revolute => "revolute",
        JointKind::Prismatic => "prismatic",
    }
}

/// One link as written.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinkSpec {
    /// Link name, the first part of its parameter names.
    pub name: String,
    /// How the link is written.
    pub convention: Convention,
    /// Its steps, in order.
    pub steps: Vec<StepSpec>,
    /// Its joint, if it has one.
    pub joint: Option<JointSpec>,
    /// The point mass it carries (`mass = { kg, com }`), if any.
    pub mass: Option<MassSpec>,
    /// Its joint's compliance (`compliance = { value, identify, prior }`), if any.
    pub compliance: Option<ComplianceSpec>,
}

/// The controller's base frame in the measuring frame (`[controller_frame]`): the transform
/// measuring ← controller that a calibration registered, as written in the file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ControllerFrame {
    /// Origin of the controller's base frame in the measuring frame (mm).
    pub position: [f64; 3],
    /// Its orientation, fixed-axis XYZ angles (deg): R = Rz(rz)·Ry(ry)·Rx(rx).
    pub angles: [f64; 3],
}

impl ControllerFrame {
    /// The frame of a transform measuring ← controller (mm).
    pub fn from_isometry(measuring_from_controller: &Isometry3<f64>) -> ControllerFrame {
        let p = measuring_from_controller.translation.vector;
        ControllerFrame {
            position: [p.x, p.y, p.z],
            angles: fixed_xyz_from_rotation(&measuring_from_controller.rotation)
                .map(f64::to_degrees),
        }
    }

    /// The transform measuring ← controller (mm).
    pub fn isometry(&self) -> Isometry3<f64> {
        let [x, y, z] = self.position;
        let [rx, ry, rz] = self.angles.map(f64::to_radians);
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            rotation_from_fixed_xyz(rx, ry, rz),
        )
    }
}

/// A parsed robot model file (see the module documentation for the schema).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotModelFile {
    name: String,
    description: Option<String>,
    links: Vec<LinkSpec>,
    mapping: JointMapping,
    /// Parameters the controller-model identification fits by default (`controller_model`).
    #[serde(default)]
    controller_model: Vec<String>,
    /// Which member of a group the data cannot tell apart is fitted (`representatives`).
    representatives: Vec<String>,
    /// The controller's base frame in the measuring frame, in a calibrated model.
    controller_frame: Option<ControllerFrame>,
    /// Whether the model was calibrated from TCP positions alone (`position_only = true`).
    position_only: bool,
    /// Where the calibration's data lie (`[calibrated_range]`), in a calibrated model.
    calibrated_range: Option<CalibratedRange>,
    /// Default prior σ by parameter kind (`[priors]`).
    priors: PriorDefaults,
    /// The payload in the tool frame (`[payload]`).
    payload: Option<MassSpec>,
    /// Gravity in the robot base frame (m/s², `gravity`).
    gravity: [f64; 3],
    #[serde(skip)]
    chain: Chain,
}

/// Every step's parameter name `<link>.<step>`, identified or not, in chain order, then every
/// compliance's `<link>.c`.
fn step_names(links: &[LinkSpec]) -> Vec<String> {
    links
        .iter()
        .flat_map(|l| {
            l.steps
                .iter()
                .map(move |s| format!("{}.{}", l.name, s.name))
        })
        .chain(
            links
                .iter()
                .filter(|l| l.compliance.is_some())
                .map(|l| compliance::compliance_name(&l.name)),
        )
        .collect()
}

/// File units → internal units for a step value: degrees → radians for rotations.
fn to_internal(kind: StepKind, v: f64) -> f64 {
    if kind.is_rotation() {
        v.to_radians()
    } else {
        v
    }
}

/// Internal units → file units for a step value: radians → degrees for rotations.
fn to_file(kind: StepKind, v: f64) -> f64 {
    if kind.is_rotation() {
        v.to_degrees()
    } else {
        v
    }
}

/// Joint value in file units → internal.
fn joint_to_internal(kind: JointKind, v: f64) -> f64 {
    match kind {
        JointKind::Revolute => v.to_radians(),
        JointKind::Prismatic => v,
    }
}

fn build_chain(links: &[LinkSpec]) -> Chain {
    Chain::new(
        links
            .iter()
            .map(|l| Link {
                name: l.name.clone(),
                steps: l
                    .steps
                    .iter()
                    .map(|s| Step {
                        kind: s.kind,
                        value: to_internal(s.kind, s.value),
                        identify: s.identify,
                        name: format!("{}.{}", l.name, s.name),
                    })
                    .collect(),
                joint: l.joint.as_ref().map(|j| Joint {
                    kind: j.kind,
                    step: j.step,
                    limits: (
                        joint_to_internal(j.kind, j.limits.0),
                        joint_to_internal(j.kind, j.limits.1),
                    ),
                }),
            })
            .collect(),
    )
}

impl RobotModelFile {
    /// Parses robot TOML text; `source` (a file name) prefixes every error:
    /// `"{source}:{line}:{col}: …"`.
    pub fn from_toml(text: &str, source: &str) -> Result<RobotModelFile, ModelError> {
        parse::parse(text, source)
    }

    fn from_parts(
        name: String,
        description: Option<String>,
        links: Vec<LinkSpec>,
        mapping: JointMapping,
    ) -> RobotModelFile {
        let chain = build_chain(&links);
        RobotModelFile {
            name,
            description,
            links,
            mapping,
            controller_model: Vec::new(),
            representatives: Vec::new(),
            controller_frame: None,
            position_only: false,
            calibrated_range: None,
            priors: PriorDefaults::default(),
            payload: None,
            gravity: crate::kinematics::compliance::DEFAULT_GRAVITY,
            chain,
        }
    }

    /// The same model with its chain rebuilt from links, payload and gravity.
    fn rebuilt(mut self) -> RobotModelFile {
        let load = compliance::build(&self.links, self.payload, self.gravity);
        self.chain = build_chain(&self.links).with_compliance(load);
        self
    }

    /// The same model with other links (values or identify flags changed).
    fn with_links(&self, links: Vec<LinkSpec>) -> RobotModelFile {
        RobotModelFile {
            links,
            ..self.clone()
        }
        .rebuilt()
    }

    /// The payload (kg, centre of mass in the tool frame in mm), if any.
    pub fn payload(&self) -> Option<MassSpec> {
        self.payload
    }

    /// The same model carrying `payload` (`None`: none).
    pub fn with_payload(&self, payload: Option<MassSpec>) -> RobotModelFile {
        RobotModelFile {
            payload,
            ..self.clone()
        }
        .rebuilt()
    }

    /// Gravity in the robot base frame (m/s²).
    pub fn gravity(&self) -> [f64; 3] {
        self.gravity
    }

    /// Names of the compliances (`<link>.c`) the model declares, identified or not.
    pub fn compliance_names(&self) -> Vec<String> {
        self.links
            .iter()
            .filter(|l| l.compliance.is_some())
            .map(|l| compliance::compliance_name(&l.name))
            .collect()
    }

    /// The same model with the compliances of `links` (link names) identified, each created
    /// at 0 rad/(N·m) with prior σ `prior` (rad/(N·m)) where the file declares none. A link
    /// that does not exist or carries no revolute joint is an error.
    pub fn with_compliance(
        &self,
        links: &[String],
        prior: Option<f64>,
    ) -> Result<RobotModelFile, ModelError> {
        let mut specs = self.links.clone();
        for name in links {
            let Some(l) = specs.iter_mut().find(|l| &l.name == name) else {
                return Err(self.error(format!(
                    "compliance: no link named `{name}` (expected one of {})",
                    self.links
                        .iter()
                        .map(|l| l.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            };
            if l.joint.as_ref().map(|j| j.kind) != Some(JointKind::Revolute) {
                return Err(self.error(format!(
                    "compliance: link `{name}` has no revolute joint (only a revolute joint can be compliant)"
                )));
            }
            let c = l.compliance.get_or_insert(ComplianceSpec {
                value: 0.0,
                identify: true,
                prior,
            });
            c.identify = true;
            if c.prior.is_none() {
                c.prior = prior;
            }
        }
        Ok(self.with_links(specs))
    }

    /// The same model with no compliance identified (the geometric class alone); compliances
    /// keep their values.
    pub fn without_compliance_identified(&self) -> RobotModelFile {
        let mut links = self.links.clone();
        for c in links.iter_mut().filter_map(|l| l.compliance.as_mut()) {
            c.identify = false;
        }
        self.with_links(links)
    }

    fn error(&self, message: String) -> ModelError {
        ModelError {
            file: format!("model `{}`", self.name),
            line: 0,
            column: 0,
            message,
        }
    }

    /// The parameters (`<link>.<step>`) a controller-model identification fits unless told
    /// otherwise: the link dimensions the controller's own model may differ in (the robot
    /// TOML's `controller_model` list; Table 2 for the IRB2000). `None` when the file has none.
    pub fn controller_model(&self) -> Option<&[String]> {
        (!self.controller_model.is_empty()).then_some(self.controller_model.as_slice())
    }

    /// The model's `representatives` list as written: parameter names and `<link>.*` entries
    /// to keep first when the data cannot tell parameters apart.
    pub fn representatives(&self) -> &[String] {
        &self.representatives
    }

    /// The order of preference over the error parameters (indices into δ) when the data
    /// cannot tell some apart: the `representatives` list first (a `<link>.*` entry stands for
    /// that link's parameters in chain order; entries that are not identified are skipped),
    /// then the rest in [`ParameterRole::default_order`]: tool point, tool orientation, joint
    /// offsets, link parameters, base, compliances.
    pub fn representative_order(&self) -> Vec<usize> {
        let parameters = self.chain.error_parameters();
        let mut order: Vec<usize> = Vec::with_capacity(parameters.len());
        let take = |i: usize, order: &mut Vec<usize>| {
            if !order.contains(&i) {
                order.push(i);
            }
        };
        for entry in &self.representatives {
            match entry.strip_suffix(".*") {
                Some(link) => {
                    for (i, p) in parameters.iter().enumerate() {
                        if self.chain.links[p.link].name == link {
                            take(i, &mut order);
                        }
                    }
                }
                None => {
                    if let Some(i) = parameters.iter().position(|p| &p.name == entry) {
                        take(i, &mut order);
                    }
                }
            }
        }
        for i in ParameterRole::default_order(&self.chain) {
            take(i, &mut order);
        }
        order
    }

    /// The controller's base frame in the measuring frame (`[controller_frame]`), which a
    /// calibration writes into the calibrated model; `None` in a nominal model.
    pub fn controller_frame(&self) -> Option<&ControllerFrame> {
        self.controller_frame.as_ref()
    }

    /// The same model with its `[controller_frame]` set (`None`: removed).
    pub fn with_controller_frame(&self, frame: Option<ControllerFrame>) -> RobotModelFile {
        RobotModelFile {
            controller_frame: frame,
            ..self.clone()
        }
    }

    /// Whether the model was calibrated from TCP positions alone (`position_only = true`): its
    /// orientation predictions are not calibrated (at one fixed TCP orientation they may be off
    /// by degrees while positions are right to the noise), so compensation corrects position only.
    pub fn position_only(&self) -> bool {
        self.position_only
    }

    /// The same model marked as calibrated from positions alone, or not.
    pub fn with_position_only(&self, position_only: bool) -> RobotModelFile {
        RobotModelFile {
            position_only,
            ..self.clone()
        }
    }

    /// The joint ranges and TCP box of the points the model was calibrated on
    /// (`[calibrated_range]`); `None` in a nominal model.
    pub fn calibrated_range(&self) -> Option<&CalibratedRange> {
        self.calibrated_range.as_ref()
    }

    /// The same model with its `[calibrated_range]` set (`None`: removed).
    pub fn with_calibrated_range(&self, range: Option<CalibratedRange>) -> RobotModelFile {
        RobotModelFile {
            calibrated_range: range,
            ..self.clone()
        }
    }

    /// Every way a point lies outside the model's `[calibrated_range]`: its model joints
    /// (internal units, rad / mm) when given, and its TCP position in the model's (measuring)
    /// frame (mm) when given, placed in the controller's base frame by `[controller_frame]`.
    /// Empty when the point is inside, or when the model records no range.
    pub fn outside_calibrated_range(
        &self,
        joints: Option<&[f64]>,
        tcp: Option<&Point3<f64>>,
    ) -> Vec<RangeExcess> {
        let Some(range) = &self.calibrated_range else {
            return Vec::new();
        };
        let to_controller = self
            .controller_frame
            .map(|f| f.isometry().inverse())
            .unwrap_or_else(Isometry3::identity);
        let tcp = tcp.map(|p| to_controller * p);
        range.excesses(&self.chain.joint_kinds(), joints, tcp.as_ref())
    }

    /// The model's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The model's free-text description, if any.
    pub fn description(&self) -> Option<&str> {
        self.description.as_deref()
    }

    /// The links as written (file units).
    pub fn links(&self) -> &[LinkSpec] {
        &self.links
    }

    /// The kinematic chain (mm, rad).
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The controller → model joint mapping (identity when the file has none).
    pub fn mapping(&self) -> &JointMapping {
        &self.mapping
    }

    /// Names of the error parameters, in δ order.
    pub fn parameter_names(&self) -> Vec<String> {
        self.chain
            .error_parameters()
            .into_iter()
            .map(|p| p.name)
            .collect()
    }

    /// Bounds per error parameter (internal units: mm, rad; ±inf where none), same order as
    /// [`Chain::error_parameters`].
    pub fn bounds(&self) -> Vec<(f64, f64)> {
        self.identified_steps()
            .map(|s| match s.bounds {
                Some((lo, hi)) => (to_internal(s.kind, lo), to_internal(s.kind, hi)),
                None => (f64::NEG_INFINITY, f64::INFINITY),
            })
            .chain(
                self.identified_compliances()
                    .map(|_| (f64::NEG_INFINITY, f64::INFINITY)),
            )
            .collect()
    }

    fn identified_compliances(&self) -> impl Iterator<Item = &ComplianceSpec> {
        self.links
            .iter()
            .filter(|l| l.joint.is_some())
            .filter_map(|l| l.compliance.as_ref())
            .filter(|c| c.identify)
    }

    /// The model-wide default prior σ by kind (`[priors]`).
    pub fn prior_defaults(&self) -> PriorDefaults {
        self.priors
    }

    /// Prior σ per error parameter (internal units: mm, rad; `None` = no prior, the data
    /// alone decide), same order as [`Chain::error_parameters`]: the step's own `prior`, else
    /// the `[priors]` default for its kind unless the step is on a link before the first joint.
    pub fn prior_sigmas(&self) -> Vec<Option<f64>> {
        let first_joint = self
            .links
            .iter()
            .position(|l| l.joint.is_some())
            .unwrap_or(self.links.len());
        self.links
            .iter()
            .enumerate()
            .flat_map(|(i, l)| l.steps.iter().map(move |s| (i, s)))
            .filter(|(_, s)| s.identify)
            .map(|(i, s)| {
                let default = if i < first_joint {
                    None
                } else if s.kind.is_rotation() {
                    self.priors.angle
                } else {
                    self.priors.length
                };
                s.prior.or(default).map(|v| to_internal(s.kind, v))
            })
            .chain(
                self.identified_compliances()
                    .map(|c| c.prior.or(self.priors.compliance)),
            )
            .collect()
    }

    fn identified_steps(&self) -> impl Iterator<Item = &StepSpec> {
        self.links
            .iter()
            .flat_map(|l| l.steps.iter())
            .filter(|s| s.identify)
    }

    /// The same model with δ (internal units, δ order) folded into its nominal values, for
    /// writing a calibrated model. The identify flags and bounds are kept.
    ///
    /// # Panics
    /// When `delta` is neither empty nor as long as the error parameters.
    pub fn with_delta(&self, delta: &[f64]) -> RobotModelFile {
        let n = self.chain.error_parameter_count();
        assert!(
            delta.is_empty() || delta.len() == n,
            "δ vector has {} values, the model has {n} error parameters",
            delta.len()
        );
        let mut links = self.links.clone();
        if !delta.is_empty() {
            let steps = links
                .iter_mut()
                .flat_map(|l| l.steps.iter_mut())
                .filter(|s| s.identify);
            let n_geo = self.chain.geometric_parameter_count();
            for (s, d) in steps.zip(&delta[..n_geo]) {
                s.value += to_file(s.kind, *d);
            }
            let compliances = links
                .iter_mut()
                .filter(|l| l.joint.is_some())
                .filter_map(|l| l.compliance.as_mut())
                .filter(|c| c.identify);
            for (c, d) in compliances.zip(&delta[n_geo..]) {
                c.value += d;
            }
        }
        self.with_links(links)
    }

    /// The model with the δ of a fit over only the parameters `fitted` (δ in their chain
    /// order, internal units) folded in. The model's own identify flags are kept, so the result
    /// can be calibrated again as a whole.
    pub fn with_fitted_delta(
        &self,
        fitted: &[String],
        delta: &[f64],
    ) -> Result<RobotModelFile, ModelError> {
        self.with_identified(fitted)?
            .with_delta(delta)
            .with_identified(&self.parameter_names())
    }

    /// A model whose identify flags are replaced: exactly the named parameters (any step of the
    /// chain, by `"<link>.<step>"` name) are identified. An unknown name is an error.
    pub fn with_identified(&self, names: &[String]) -> Result<RobotModelFile, ModelError> {
        let all = step_names(&self.links);
        if let Some(unknown) = names.iter().find(|n| !all.contains(n)) {
            return Err(ModelError {
                file: format!("model `{}`", self.name),
                line: 0,
                column: 0,
                message: format!(
                    "no parameter named `{unknown}` (expected one of {})",
                    all.join(", ")
                ),
            });
        }
        let mut links = self.links.clone();
        for l in &mut links {
            for s in &mut l.steps {
                let full = format!("{}.{}", l.name, s.name);
                s.identify = names.contains(&full);
            }
            let full = compliance::compliance_name(&l.name);
            if let Some(c) = &mut l.compliance {
                c.identify = names.contains(&full);
            }
        }
        Ok(self.with_links(links))
    }

    /// The model as robot TOML, in the same schema; round-trips through
    /// [`RobotModelFile::from_toml`].
    pub fn to_toml(&self) -> String {
        write::to_toml(self)
    }
}
