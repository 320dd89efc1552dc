//! Job files (`configs/jobs/*.toml`): which plugins play robot model, controller, device,
//! solver and compensator, the calibration volumes, validation and output.
//!
//! Unknown keys, missing sections and wrong types are rejected with the file, line and the
//! expected form (serde's `deny_unknown_fields` plus toml's spans).

use std::path::{Path, PathBuf};

use anyhow::bail;

use crate::io::limits;
use serde::Deserialize;

/// A parsed job file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Job {
    /// General settings.
    pub job: JobSection,
    /// The robot-model component.
    pub robot: ComponentSection,
    /// The controller component.
    pub controller: ComponentSection,
    /// The measuring-device component.
    pub device: ComponentSection,
    /// The solver component.
    pub solver: ComponentSection,
    /// The compensator component (used by the validation step).
    pub compensator: Option<ComponentSection>,
    /// The payload the robot carries while measured (`[payload]`), replacing the model's.
    pub payload: Option<PayloadSection>,
    /// How the calibration points are planned.
    #[serde(default)]
    pub plan: PlanSection,
    /// How parameters are identified from the measurements.
    #[serde(default)]
    pub identification: IdentificationSection,
    /// The calibration volumes (Figs. 8–9), at least one.
    #[serde(rename = "volume")]
    pub volumes: Vec<Volume>,
    /// The validation step: compensated targets sent to the robot and measured.
    pub validation: Option<ValidationSection>,
    /// Identify the controller's own model from the TCP it reports, before the calibration.
    pub controller_model: Option<ControllerModelSection>,
    /// Serial simulators started before the controller and device (`simulator`).
    pub simulator: Option<crate::simulator::SimulatorSection>,
    /// ISO 9283 pose accuracy and repeatability, uncompensated and compensated.
    pub iso9283: Option<Iso9283Section>,
    /// Where the job file was read from (not part of the file).
    #[serde(skip)]
    pub path: PathBuf,
}

/// `[job]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobSection {
    /// A name for reports.
    pub name: String,
    /// Output folder, relative to the working directory.
    pub output: PathBuf,
    /// Extra folders searched for plugins, relative to the job file.
    #[serde(default)]
    pub plugin_dirs: Vec<PathBuf>,
    /// Seed for the planner's random choices (held-out and validation points).
    #[serde(default)]
    pub seed: u64,
}

/// A component section: `plugin = "<component name>"` and its settings table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComponentSection {
    /// The component's name as its plugin registers it.
    pub plugin: String,
    /// The component's own settings, passed to the plugin as TOML text.
    #[serde(default)]
    pub settings: toml::Table,
}

impl ComponentSection {
    /// The settings table as TOML text for the plugin.
    pub fn settings_text(&self) -> String {
        toml::to_string(&self.settings).unwrap_or_default()
    }
}

/// `[plan]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanSection {
    /// TCP orientation for every point unless a volume sets its own (deg, fixed-axis XYZ): the
    /// axis of the orientation cones.
    #[serde(default = "default_orientation")]
    pub orientation: [f64; 3],
    /// Calibration orientations: largest tilt of the tool axis from the nominal one (deg);
    /// 0 = every calibration point at the nominal orientation.
    #[serde(default)]
    pub cone: f64,
    /// Calibration orientations: largest turn about the tool axis, either way (deg).
    #[serde(default)]
    pub turn: f64,
    /// Held-out and validation orientations: largest tilt of the tool axis (deg, 0 = nominal).
    #[serde(default)]
    pub orientation_spread: f64,
    /// Held-out and validation orientations: largest turn about the tool axis (deg).
    #[serde(default)]
    pub spread_turn: f64,
    /// Feasible candidate poses per volume the calibration orientations are chosen from
    /// (each position gets `pool / positions` orientations, rounded up).
    #[serde(default = "default_pool")]
    pub pool: usize,
    /// The selection criterion on the scaled identification Jacobian: `D` (log det, the
    /// default), `O1` (geometric mean of the singular values), `O2` (inverse condition
    /// number), `O3` (smallest singular value) or `O4` (noise amplification index).
    #[serde(default)]
    pub criterion: Criterion,
    /// Distance kept from every joint limit (deg for revolute joints, mm for prismatic).
    #[serde(default = "default_limit_margin")]
    pub limit_margin: f64,
    /// Wrist singularity margin: smallest angle between the 4th and 6th joint axes (deg).
    #[serde(default = "default_singularity_margin")]
    pub wrist_margin: f64,
    /// Elbow singularity margin: smallest angle of the arm's elbow from stretched (deg).
    #[serde(default = "default_singularity_margin")]
    pub elbow_margin: f64,
    /// Shoulder singularity margin: smallest distance of the wrist centre from joint 1's axis (mm).
    #[serde(default = "default_shoulder_margin")]
    pub shoulder_margin: f64,
    /// Held-out evaluation points per volume, random inside the cube, at orientations within
    /// `orientation_spread` / `spread_turn`.
    #[serde(default = "default_held_out")]
    pub held_out: usize,
    /// Extra held-out points per volume, random inside the cube, at the nominal orientation.
    #[serde(default)]
    pub held_out_nominal: usize,
    /// Extra held-out points per volume outside the cube (within `outside_margin` of it), at
    /// orientations within the spread.
    #[serde(default)]
    pub held_out_outside: usize,
    /// How far outside the cube the outside points may lie (mm).
    #[serde(default = "default_outside_margin")]
    pub outside_margin: f64,
    /// Measurement noise for the predicted accuracy (mm, 3-D RMS); the device's `noise_mm`
    /// or `sigma_mm` setting, else 0.087 mm (the ROMER arm's), when absent.
    pub noise_mm: Option<f64>,
    /// Prior magnitude of a length error parameter, for the error unidentified directions
    /// can still cause (mm).
    #[serde(default = "default_prior_mm")]
    pub prior_mm: f64,
    /// Prior magnitude of an angle error parameter (deg).
    #[serde(default = "default_prior_deg")]
    pub prior_deg: f64,
    /// IK seed (model joints, deg / mm); the nominal zero pose when absent.
    pub ik_seed: Option<Vec<f64>>,
    /// Position weight of orientation residuals when the device measures orientation (mm/rad).
    /// When absent: the device's stated position σ over its stated orientation σ, or
    /// `pipeline::settings::DEFAULT_ORIENTATION_WEIGHT` when it states none.
    #[serde(default)]
    pub orientation_weight: Option<f64>,
}

impl Default for PlanSection {
    fn default() -> Self {
        toml::from_str("").expect("every [plan] key has a default")
    }
}

fn default_orientation() -> [f64; 3] {
    [0.0, 90.0, 0.0]
}
fn default_held_out() -> usize {
    10
}

/// `[identification]`: the settings of every fit of the job (see `robcal identify --help` for
/// their meaning; the defaults are the same, filled in when the job is resolved,
/// `pipeline::settings`). An absent key is `None` here.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdentificationSection {
    /// Keep an unconverged fit (iteration limit) instead of failing the job.
    #[serde(default)]
    pub accept_unconverged: bool,
    /// The device's stated position σ per axis (mm); estimated from the data when absent.
    pub measurement_sigma: Option<f64>,
    /// `huber` or `squared`.
    pub loss: Option<String>,
    /// Huber threshold on the standardised point residual.
    pub huber_k: Option<f64>,
    /// Standardised point residual above which a point is reported.
    pub outlier_threshold: Option<f64>,
    /// Selection, the numerical guard: smallest relative singular value of a fitted direction.
    pub min_singular_ratio: Option<f64>,
    /// Selection: folds of the cross-validation deciding the parameters without a prior (0: fit
    /// every direction the guard keeps), and of `select = "cv"`.
    pub folds: Option<usize>,
    /// `rule` (the selection rule) or `cv` (candidate sets compared by k-fold held-out error).
    pub select: Option<String>,
    /// Selection: largest posterior σ / prior σ of a fitted parameter with a prior.
    pub max_prior_ratio: Option<f64>,
    /// Links whose joint compliance (rad/(N·m)) is tried as an error parameter, kept only when
    /// the held-out gate says so (docs/compliance.md).
    #[serde(default)]
    pub compliance: Vec<String>,
    /// Prior σ of those compliances (rad/(N·m)) where the model gives none.
    pub compliance_prior: Option<f64>,
    /// Folds of the held-out gate.
    pub gate_folds: Option<usize>,
}

/// `[payload]`: the load on the flange while measuring.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadSection {
    /// Mass (kg).
    pub kg: f64,
    /// Centre of mass in the tool frame (mm); default the TCP.
    #[serde(default)]
    pub com: [f64; 3],
}

/// A payload of `kg` with its centre of mass at `com` (tool frame, mm), checked; `what` names
/// the setting in errors.
pub fn payload(kg: f64, com: [f64; 3], what: &str) -> anyhow::Result<robcal_sdk::model::MassSpec> {
    use robcal_sdk::model::{MAX_LENGTH_MM, MAX_MASS_KG};
    if !(kg.is_finite() && (0.0..=MAX_MASS_KG).contains(&kg)) {
        bail!("{what}: kg is {kg}, expected a finite mass in [0, {MAX_MASS_KG}] kg");
    }
    if !com
        .iter()
        .all(|c| c.is_finite() && c.abs() <= MAX_LENGTH_MM)
    {
        bail!("{what}: com is {com:?}, expected three finite numbers [x, y, z] in mm (tool frame)");
    }
    Ok(robcal_sdk::model::MassSpec { kg, com })
}

fn default_pool() -> usize {
    540
}
fn default_limit_margin() -> f64 {
    5.0
}
fn default_singularity_margin() -> f64 {
    10.0
}
fn default_shoulder_margin() -> f64 {
    100.0
}
fn default_outside_margin() -> f64 {
    200.0
}
fn default_prior_mm() -> f64 {
    crate::identification::options::DEFAULT_ASSUMED_MM
}
fn default_prior_deg() -> f64 {
    crate::identification::options::DEFAULT_ASSUMED_DEG
}

/// How points are laid out on a cube.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CubePattern {
    /// 3×3×3 grid: corners, edge midpoints, face centres and the centre (27 points).
    Grid27,
    /// The 12 edge midpoints.
    Edges12,
}

/// `[[volume]]`: a cubic calibration region.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Volume {
    /// Region name, used in reports and the measurement file's `region` column.
    pub name: String,
    /// Cube centre in the robot's nominal base frame (mm).
    pub center: [f64; 3],
    /// Cube side (mm).
    pub side: f64,
    /// 27 (3×3×3 grid) or 12 (edge midpoints).
    pub points: usize,
    /// TCP orientation for this volume (deg, fixed-axis XYZ); the plan's when absent.
    pub orientation: Option<[f64; 3]>,
}

impl Volume {
    /// The point pattern, from `points`.
    pub fn pattern(&self) -> anyhow::Result<CubePattern> {
        match self.points {
            27 => Ok(CubePattern::Grid27),
            12 => Ok(CubePattern::Edges12),
            n => bail!(
                "volume `{}`: points = {n}; expected 27 (3×3×3 grid) or 12 (edge midpoints)",
                self.name
            ),
        }
    }
}

/// `[controller_model]`: the paper's "Control Unit Model Identification", run on the joint
/// values and controller-reported TCP recorded with every calibration point.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerModelSection {
    /// Parameters to identify (default: Table 2's `1.Tz`, `2.Tx`, `3.Tx`, `4.Tz`, `6.Tz`).
    pub params: Option<Vec<String>>,
}

/// `[validation]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValidationSection {
    /// Validation targets per volume, random inside the cube.
    #[serde(default = "default_validation_points")]
    pub points: usize,
    /// Also run the iterated compensation and compare.
    #[serde(default = "default_true")]
    pub iterate: bool,
}

/// `[iso9283]`: ISO 9283 pose accuracy (AP) and pose repeatability (RP) at the five test
/// poses of the standard's cube, each measured `cycles` times, targets sent as they are and
/// compensated (`docs/iso9283.md`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Iso9283Section {
    /// The cube: the `[[volume]]` of this name. Without `volume`, `center` and `side`: the
    /// first of the largest volumes (the standard's cube spans the most used workspace).
    pub volume: Option<String>,
    /// The cube's centre in the robot's nominal base frame (mm), with `side`, instead of a
    /// volume.
    pub center: Option<[f64; 3]>,
    /// The cube's side (mm), with `center`.
    pub side: Option<f64>,
    /// The diagonal plane the test poses lie in.
    #[serde(default)]
    pub plane: DiagonalPlane,
    /// TCP orientation at the five poses (deg, fixed-axis XYZ); the `[plan]` orientation
    /// when absent.
    pub orientation: Option<[f64; 3]>,
    /// Measurement cycles P1 → P5 per series (the standard's 30).
    #[serde(default = "default_iso9283_cycles")]
    pub cycles: usize,
}

/// The diagonal planes of the ISO 9283 cube, named by their corners: C1–C4 the corners of the
/// cube's lower face (z − side/2) counter-clockwise from (−x, −y), C5–C8 those of the upper
/// face above C1–C4 (`docs/iso9283.md`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
pub enum DiagonalPlane {
    /// C1–C2–C7–C8: through the lower −y edge and the upper +y edge.
    #[default]
    #[serde(rename = "C1-C2-C7-C8")]
    C1C2C7C8,
    /// C2–C3–C8–C5: through the lower +x edge and the upper −x edge.
    #[serde(rename = "C2-C3-C8-C5")]
    C2C3C8C5,
    /// C3–C4–C5–C6: through the lower +y edge and the upper −y edge.
    #[serde(rename = "C3-C4-C5-C6")]
    C3C4C5C6,
    /// C4–C1–C6–C7: through the lower −x edge and the upper +x edge.
    #[serde(rename = "C4-C1-C6-C7")]
    C4C1C6C7,
}

impl DiagonalPlane {
    /// The plane's corners, numbered 1–8 as in the standard, in the order of its name.
    pub fn corners(self) -> [usize; 4] {
        match self {
            DiagonalPlane::C1C2C7C8 => [1, 2, 7, 8],
            DiagonalPlane::C2C3C8C5 => [2, 3, 8, 5],
            DiagonalPlane::C3C4C5C6 => [3, 4, 5, 6],
            DiagonalPlane::C4C1C6C7 => [4, 1, 6, 7],
        }
    }

    /// The name used in job files (`C1-C2-C7-C8`, …).
    pub fn as_str(self) -> &'static str {
        match self {
            DiagonalPlane::C1C2C7C8 => "C1-C2-C7-C8",
            DiagonalPlane::C2C3C8C5 => "C2-C3-C8-C5",
            DiagonalPlane::C3C4C5C6 => "C3-C4-C5-C6",
            DiagonalPlane::C4C1C6C7 => "C4-C1-C6-C7",
        }
    }
}

/// Fewest and most cycles of an `[iso9283]` series: two for a standard deviation at all.
pub const ISO9283_CYCLES: (usize, usize) = (2, 1000);

fn default_iso9283_cycles() -> usize {
    30
}

/// The ISO 9283 cube of a job: centre (mm, nominal base frame), side (mm), and the volume it
/// is, when it is one.
#[derive(Debug, Clone, PartialEq)]
pub struct Iso9283Cube {
    /// Centre (mm).
    pub center: [f64; 3],
    /// Side (mm).
    pub side: f64,
    /// The `[[volume]]` it is, if any.
    pub volume: Option<String>,
}

impl Iso9283Section {
    /// The cube the section names (checked by [`Job::parse`]).
    pub fn cube(&self, volumes: &[Volume]) -> anyhow::Result<Iso9283Cube> {
        if let (Some(center), Some(side)) = (self.center, self.side) {
            return Ok(Iso9283Cube {
                center,
                side,
                volume: None,
            });
        }
        let chosen = match &self.volume {
            Some(name) => volumes.iter().find(|v| &v.name == name).ok_or_else(|| {
                let names: Vec<&str> = volumes.iter().map(|v| v.name.as_str()).collect();
                anyhow::anyhow!(
                    "[iso9283] volume = {name:?}: no [[volume]] of that name; expected one of {names:?}"
                )
            })?,
            // The first of the largest (max_by keeps the last of equals).
            None => volumes
                .iter()
                .rev()
                .max_by(|a, b| a.side.total_cmp(&b.side))
                .ok_or_else(|| anyhow::anyhow!("[iso9283]: no [[volume]] to take the cube from"))?,
        };
        Ok(Iso9283Cube {
            center: chosen.center,
            side: chosen.side,
            volume: Some(chosen.name.clone()),
        })
    }

    /// Every field within range; errors name the field and what was expected.
    fn validate(&self, job: &Job) -> anyhow::Result<()> {
        match (&self.volume, self.center, self.side) {
            (Some(_), Some(_), _) | (Some(_), _, Some(_)) => bail!(
                "[iso9283]: `volume` and `center`/`side` both given; expected either a volume's name or an explicit centre and side"
            ),
            (None, Some(_), None) => {
                bail!("[iso9283] center without side; expected `side` (mm) as well")
            }
            (None, None, Some(_)) => {
                bail!("[iso9283] side without center; expected `center` = [x, y, z] (mm) as well")
            }
            _ => {}
        }
        if let Some(c) = self.center {
            for (axis, v) in ["x", "y", "z"].iter().zip(c) {
                limits::length(v, &format!("[iso9283] center {axis}"))?;
            }
        }
        if let Some(side) = self.side {
            let (lo, hi) = (limits::MIN_SIDE_MM, limits::MAX_LENGTH_MM);
            if !(side >= lo && side <= hi) {
                bail!("[iso9283] side = {side:?}; expected a cube side in [{lo}, {hi}] mm");
            }
        }
        self.cube(&job.volumes)?;
        if let Some(o) = self.orientation {
            orientation(o, "[iso9283] orientation")?;
        }
        let (lo, hi) = ISO9283_CYCLES;
        if !(lo..=hi).contains(&self.cycles) {
            bail!(
                "[iso9283] cycles = {}; expected a number of cycles from {lo} to {hi} (the standard's 30)",
                self.cycles
            );
        }
        if job.compensator.is_none() {
            bail!(
                "[iso9283] needs a [compensator] section: the second series sends the poses compensated"
            );
        }
        Ok(())
    }
}

fn default_validation_points() -> usize {
    10
}
fn default_true() -> bool {
    true
}

impl Job {
    /// Reads and validates a job file.
    pub fn read(path: &Path) -> anyhow::Result<Job> {
        let text = crate::io::limits::read_text(path, "job file")?;
        Self::parse(&text, path)
    }

    /// Parses and validates job text; `path` names the file in errors.
    pub fn parse(text: &str, path: &Path) -> anyhow::Result<Job> {
        let mut job: Job = toml::from_str(text)
            .map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e.to_string().trim_end()))?;
        job.path = path.to_path_buf();
        job.validate()
            .map_err(|e| anyhow::anyhow!("{}: {e:#}", path.display()))?;
        Ok(job)
    }

    /// Every number within its physical range and every name usable in a file name; each
    /// error names the section, the field and the accepted range.
    fn validate(&self) -> anyhow::Result<()> {
        if self.job.output.as_os_str().is_empty() {
            bail!("[job] output = \"\"; expected the output folder's path");
        }
        if self.volumes.is_empty() {
            bail!("no [[volume]]: a job needs at least one calibration volume");
        }
        validate_volumes(&self.volumes)?;
        orientation(self.plan.orientation, "[plan] orientation")?;
        let spread = self.plan.orientation_spread;
        if !(0.0..=limits::MAX_SPREAD_DEG).contains(&spread) {
            bail!(
                "[plan] orientation_spread = {spread:?}; expected a tilt in [0, {}] deg",
                limits::MAX_SPREAD_DEG
            );
        }
        count(self.plan.held_out, "[plan] held_out")?;
        if let Some(v) = &self.validation {
            count(v.points, "[validation] points")?;
        }
        for (i, q) in self.plan.ik_seed.iter().flatten().enumerate() {
            limits::length(*q, &format!("[plan] ik_seed[{i}]"))?;
        }
        if let Some(w) = self.plan.orientation_weight {
            limits::positive(w, "[plan] orientation_weight (mm per rad)")?;
        }
        let p = &self.plan;
        for (key, value, max) in [
            ("cone", p.cone, 90.0),
            ("turn", p.turn, 180.0),
            ("orientation_spread", p.orientation_spread, 90.0),
            ("spread_turn", p.spread_turn, 180.0),
            ("limit_margin", p.limit_margin, f64::INFINITY),
            ("wrist_margin", p.wrist_margin, 90.0),
            ("elbow_margin", p.elbow_margin, 90.0),
            ("shoulder_margin", p.shoulder_margin, f64::INFINITY),
            ("outside_margin", p.outside_margin, f64::INFINITY),
            ("prior_mm", p.prior_mm, f64::INFINITY),
            ("prior_deg", p.prior_deg, f64::INFINITY),
        ] {
            if !(value >= 0.0 && value <= max) {
                bail!("[plan] {key} = {value}; expected a number from 0 to {max}");
            }
        }
        if let Some(n) = p.noise_mm
            && !(n.is_finite() && n > 0.0)
        {
            bail!("[plan] noise_mm = {n}; expected a positive length in mm");
        }
        if p.cone > 0.0 && p.pool == 0 {
            bail!("[plan] pool = 0; expected at least one candidate pose per volume");
        }
        if let Some(iso) = &self.iso9283 {
            iso.validate(self)?;
        }
        Ok(())
    }

    /// Plugin folders named by the job, resolved against the job file's folder.
    pub fn plugin_dirs(&self) -> Vec<PathBuf> {
        let base = self.path.parent().unwrap_or(Path::new("."));
        self.job.plugin_dirs.iter().map(|d| base.join(d)).collect()
    }
}

/// Every `[[volume]]`: a usable, unique name, a point pattern, its centre, side and
/// orientation within range.
fn validate_volumes(volumes: &[Volume]) -> anyhow::Result<()> {
    let mut names = std::collections::HashSet::new();
    for v in volumes {
        let at = format!("[[volume]] `{}`", v.name.escape_debug());
        limits::file_name_part(&v.name, "[[volume]] name")?;
        v.pattern()?;
        for (axis, c) in ["x", "y", "z"].iter().zip(v.center) {
            limits::length(c, &format!("{at}: center {axis}"))?;
        }
        let (lo, hi) = (limits::MIN_SIDE_MM, limits::MAX_LENGTH_MM);
        if !(v.side >= lo && v.side <= hi) {
            bail!(
                "{at}: side = {:?}; expected a cube side in [{lo}, {hi}] mm",
                v.side
            );
        }
        if let Some(o) = v.orientation {
            orientation(o, &format!("{at}: orientation"))?;
        }
        if !names.insert(v.name.as_str()) {
            bail!(
                "volume `{}` appears twice; volume names must be unique",
                v.name
            );
        }
    }
    Ok(())
}

/// A TCP orientation (deg, fixed-axis XYZ) of finite angles within ±360°.
fn orientation(angles: [f64; 3], what: &str) -> anyhow::Result<()> {
    for (axis, a) in ["rx", "ry", "rz"].iter().zip(angles) {
        if a.is_nan() || a.abs() > 360.0 {
            bail!("{what} {axis} = {a:?}; expected a finite angle in [-360, 360] deg");
        }
    }
    Ok(())
}

/// A number of planned points per volume, at most [`limits::MAX_POINTS_PER_VOLUME`].
fn count(n: usize, what: &str) -> anyhow::Result<()> {
    if n > limits::MAX_POINTS_PER_VOLUME {
        bail!(
            "{what} = {n}; expected at most {} points per volume",
            limits::MAX_POINTS_PER_VOLUME
        );
    }
    Ok(())
}

/// An observability criterion of a pose set (larger is better).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
pub enum Criterion {
    /// D-optimal: log det of JᵀJ over the identifiable subspace.
    #[default]
    D,
    /// O1: geometric mean of the singular values, over √(rows).
    O1,
    /// O2: inverse condition number σ_min / σ_max.
    O2,
    /// O3: smallest singular value.
    O3,
    /// O4: noise amplification index σ_min² / σ_max.
    O4,
}

impl Criterion {
    /// The name used in job files (`D`, `O1` … `O4`).
    pub fn as_str(self) -> &'static str {
        match self {
            Criterion::D => "D",
            Criterion::O1 => "O1",
            Criterion::O2 => "O2",
            Criterion::O3 => "O3",
            Criterion::O4 => "O4",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
[job]
name = "t"
output = "out/t"

[robot]
plugin = "irb2000"

[controller]
plugin = "virtual-controller"
settings = { seed = 3 }

[device]
plugin = "virtual-arm"

[solver]
plugin = "lm"

[[volume]]
name = "a"
center = [1000.0, 0.0, 1000.0]
side = 400.0
points = 27
"#;

    #[test]
    fn parses_a_minimal_job() {
        let job = Job::parse(MINIMAL, Path::new("job.toml")).unwrap();
        assert_eq!(job.volumes.len(), 1);
        assert_eq!(job.controller.settings_text().trim(), "seed = 3");
        assert_eq!(job.plan.held_out, 10);
    }

    #[test]
    fn typo_is_rejected_with_line() {
        let text = MINIMAL.replace("side = 400.0", "sied = 400.0");
        let err = Job::parse(&text, Path::new("job.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("job.toml"), "{err}");
        assert!(err.contains("line 22"), "{err}");
        assert!(err.contains("sied"), "{err}");
    }

    #[test]
    fn wrong_type_and_missing_section_are_rejected() {
        let text = MINIMAL.replace("side = 400.0", "side = \"big\"");
        let err = Job::parse(&text, Path::new("job.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 22") && err.contains("side"), "{err}");
        let text = MINIMAL.replace("[solver]\nplugin = \"lm\"", "");
        let err = Job::parse(&text, Path::new("job.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("solver"), "{err}");
        let text = MINIMAL.replace("points = 27", "points = 8");
        let err = Job::parse(&text, Path::new("job.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("expected 27") && err.contains("`a`"), "{err}");
    }

    #[test]
    fn numbers_out_of_range_and_unusable_names_are_refused() {
        let err = |from: &str, to: &str| {
            let text = MINIMAL.replace(from, to);
            assert_ne!(text, MINIMAL, "{from}");
            format!(
                "{:#}",
                Job::parse(&text, Path::new("job.toml")).unwrap_err()
            )
        };
        let plan = |line: &str| err("[[volume]]", &format!("[plan]\n{line}\n\n[[volume]]"));
        for (line, expect) in [
            ("orientation_spread = nan", "orientation_spread = NaN"),
            ("orientation_spread = inf", "[0, 90] deg"),
            ("orientation_spread = -1.0", "orientation_spread = -1.0"),
            ("orientation = [nan, 90, 0]", "[plan] orientation rx = NaN"),
            ("held_out = 100000000", "[plan] held_out = 100000000"),
            ("orientation_weight = -5.0", "orientation_weight"),
            ("ik_seed = [0, 0, 1e300]", "ik_seed[2]"),
        ] {
            let e = plan(line);
            assert!(
                e.contains("job.toml: ") && e.contains(expect),
                "{line}: {e}"
            );
        }
        let e = err("name = \"a\"", "name = \"ext/left\"");
        assert!(
            e.contains("`ext/left` cannot be used in a file name"),
            "{e}"
        );
        let e = err("side = 400.0", "side = 1e-9");
        assert!(
            e.contains("side = 1e-9") && e.contains("[1, 100000] mm"),
            "{e}"
        );
        let e = err("output = \"out/t\"", "output = \"\"");
        assert!(e.contains("[job] output"), "{e}");
        let e = err(
            "center = [1000.0, 0.0, 1000.0]",
            "center = [1000.0, nan, 1000.0]",
        );
        assert!(e.contains("center y is NaN"), "{e}");
    }

    /// `[iso9283]`: defaults, the cube from a volume, explicit or the largest, and every bad
    /// field named with what was expected.
    #[test]
    fn iso9283_sections() {
        let with = |section: &str| {
            format!(
                "{MINIMAL}\n[[volume]]\nname = \"big\"\ncenter = [900.0, 0.0, 900.0]\nside = 600.0\npoints = 12\n\n[compensator]\nplugin = \"pose-redefinition\"\n\n{section}"
            )
        };
        let parse = |section: &str| Job::parse(&with(section), Path::new("job.toml"));
        let job = parse("[iso9283]\n").unwrap();
        let iso = job.iso9283.as_ref().unwrap();
        assert_eq!(iso.cycles, 30);
        assert_eq!(iso.plane, DiagonalPlane::C1C2C7C8);
        let cube = iso.cube(&job.volumes).unwrap();
        assert_eq!(cube.volume.as_deref(), Some("big"), "the largest volume");
        assert_eq!((cube.center, cube.side), ([900.0, 0.0, 900.0], 600.0));
        let job = parse("[iso9283]\nvolume = \"a\"\nplane = \"C3-C4-C5-C6\"\n").unwrap();
        let iso = job.iso9283.as_ref().unwrap();
        assert_eq!(iso.cube(&job.volumes).unwrap().side, 400.0);
        assert_eq!(iso.plane.corners(), [3, 4, 5, 6]);
        let job = parse("[iso9283]\ncenter = [1.0, 2.0, 3.0]\nside = 50.0\n").unwrap();
        let cube = job.iso9283.as_ref().unwrap().cube(&job.volumes).unwrap();
        assert_eq!(
            (cube.center, cube.side, cube.volume),
            ([1.0, 2.0, 3.0], 50.0, None)
        );
        for (section, expect) in [
            (
                "volume = \"c\"",
                "[iso9283] volume = \"c\": no [[volume]] of that name; expected one of [\"a\", \"big\"]",
            ),
            (
                "plane = \"C1-C2\"",
                "unknown variant `C1-C2`, expected one of `C1-C2-C7-C8`",
            ),
            (
                "cycles = 0",
                "[iso9283] cycles = 0; expected a number of cycles from 2 to 1000",
            ),
            ("cycles = -3", "cycles"),
            ("center = [0.0, 0.0, 0.0]", "[iso9283] center without side"),
            ("side = 100.0", "[iso9283] side without center"),
            (
                "volume = \"a\"\nside = 100.0",
                "`volume` and `center`/`side` both given",
            ),
            (
                "center = [0.0, nan, 0.0]\nside = 100.0",
                "[iso9283] center y is NaN",
            ),
            (
                "center = [0.0, 0.0, 0.0]\nside = 0.0",
                "[iso9283] side = 0.0; expected a cube side in [1, 100000] mm",
            ),
            (
                "orientation = [0.0, 400.0, 0.0]",
                "[iso9283] orientation ry = 400.0",
            ),
            ("cylces = 30", "unknown field `cylces`"),
        ] {
            let err = format!(
                "{:#}",
                parse(&format!("[iso9283]\n{section}\n")).unwrap_err()
            );
            assert!(
                err.contains("job.toml") && err.contains(expect),
                "{section}: {err}"
            );
        }
        let text = format!("{MINIMAL}\n[iso9283]\n");
        let err = format!(
            "{:#}",
            Job::parse(&text, Path::new("job.toml")).unwrap_err()
        );
        assert!(err.contains("[iso9283] needs a [compensator]"), "{err}");
    }

    #[test]
    fn the_vendor_device_readme_snippet_is_a_valid_device_section() {
        let readme = include_str!("../../examples/vendor-device/README.md");
        let start = readme.find("```toml\n").unwrap() + "```toml\n".len();
        let snippet = &readme[start..start + readme[start..].find("```").unwrap()];
        let text = MINIMAL.replace("[device]\nplugin = \"virtual-arm\"\n", snippet);
        assert_ne!(text, MINIMAL);
        let job = Job::parse(&text, Path::new("job.toml")).unwrap();
        assert_eq!(job.device.plugin, "sim-tracker");
        assert!(job.device.settings.contains_key("offset"));
    }
}
