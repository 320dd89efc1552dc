//! FFI-safe data types (`#[repr(C)]` + `StableAbi`) and their conversions to the plain types of
//! [`crate::component`].
//!
//! Conversions from the FFI side are fallible where the FFI form can hold values the plain type
//! cannot (a zero quaternion, a matrix whose data length does not match rows × cols).

use abi_stable::{
    StableAbi,
    std_types::{ROption, RString, RVec},
};
use nalgebra::{DMatrix, DVector, Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};

use super::FfiComponentKind;

use crate::solver::NormalEquations;

use crate::{
    CompensatedTarget, CompensationRequest, ConfigurationReading, ConfigurationRequest,
    ControllerStatus, Error, Evaluation, Iteration, Measurement, Program, ProgramFrame,
    ProgramTarget, Result, Solution, SolutionConfiguration, StopReason, TargetId, TargetSolutions,
};

/// A rigid pose: position (mm) and unit quaternion `[w, x, y, z]`.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq)]
pub struct FfiPose {
    /// Position (mm).
    pub position: [f64; 3],
    /// Orientation as a unit quaternion, scalar first: `[w, x, y, z]`.
    pub rotation: [f64; 4],
    /// Only in the ABI-skew test build: changes the layout so the host must reject the plugin.
    #[cfg(feature = "__abi-skew-layout")]
    #[doc(hidden)]
    pub skew: f64,
}

impl From<&Isometry3<f64>> for FfiPose {
    fn from(pose: &Isometry3<f64>) -> Self {
        let t = pose.translation.vector;
        let q = pose.rotation.quaternion();
        FfiPose {
            position: [t.x, t.y, t.z],
            rotation: [q.w, q.i, q.j, q.k],
            #[cfg(feature = "__abi-skew-layout")]
            skew: 0.0,
        }
    }
}

impl FfiPose {
    /// The pose as an isometry; the quaternion is renormalised, and must be finite and non-zero.
    pub fn to_isometry(&self) -> Result<Isometry3<f64>> {
        let [x, y, z] = self.position;
        let rotation = unit_quaternion(self.rotation)?;
        if !(x.is_finite() && y.is_finite() && z.is_finite()) {
            return Err(Error::Invalid(format!(
                "pose position must be finite, got [{x}, {y}, {z}] mm"
            )));
        }
        Ok(Isometry3::from_parts(Translation3::new(x, y, z), rotation))
    }
}

fn unit_quaternion([w, x, y, z]: [f64; 4]) -> Result<UnitQuaternion<f64>> {
    let q = Quaternion::new(w, x, y, z);
    let norm = q.norm();
    if !norm.is_finite() || norm < 1e-12 {
        return Err(Error::Invalid(format!(
            "orientation quaternion [w, x, y, z] = [{w}, {x}, {y}, {z}] is not a rotation \
             (expected a finite, non-zero quaternion)"
        )));
    }
    Ok(UnitQuaternion::from_quaternion(q))
}

fn quaternion_array(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

/// [`Measurement`] in FFI-safe form.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct FfiMeasurement {
    /// Measured TCP position (mm).
    pub position: [f64; 3],
    /// Measured orientation `[w, x, y, z]`, where the device measures one.
    pub orientation: ROption<[f64; 4]>,
    /// Position uncertainty (mm).
    pub uncertainty: f64,
    /// Orientation uncertainty (rad), where the device states one.
    pub orientation_sigma: ROption<f64>,
}

impl From<&Measurement> for FfiMeasurement {
    fn from(m: &Measurement) -> Self {
        FfiMeasurement {
            position: [m.position.x, m.position.y, m.position.z],
            orientation: m.orientation.as_ref().map(quaternion_array).into(),
            uncertainty: m.uncertainty,
            orientation_sigma: m.orientation_sigma.into(),
        }
    }
}

impl FfiMeasurement {
    /// The plain measurement.
    pub fn to_measurement(&self) -> Result<Measurement> {
        let [x, y, z] = self.position;
        let orientation = match self.orientation {
            ROption::RSome(q) => Some(unit_quaternion(q)?),
            ROption::RNone => None,
        };
        let orientation_sigma = self.orientation_sigma.into_option();
        if let Some(s) = orientation_sigma
            && !(s.is_finite() && s >= 0.0)
        {
            return Err(Error::Invalid(format!(
                "orientation σ {s}: expected a finite value ≥ 0 (rad)"
            )));
        }
        Ok(Measurement {
            position: Point3::new(x, y, z),
            orientation,
            uncertainty: self.uncertainty,
            orientation_sigma,
        })
    }
}

/// A dense matrix, column-major (the storage order of `nalgebra::DMatrix`).
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct FfiMatrix {
    /// Number of rows.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// `rows * cols` entries, column after column.
    pub data: RVec<f64>,
}

impl From<&DMatrix<f64>> for FfiMatrix {
    fn from(m: &DMatrix<f64>) -> Self {
        FfiMatrix {
            rows: m.nrows(),
            cols: m.ncols(),
            data: m.as_slice().to_vec().into(),
        }
    }
}

impl FfiMatrix {
    /// The matrix; its data length must be `rows * cols`.
    pub fn to_matrix(&self) -> Result<DMatrix<f64>> {
        if self.rows.checked_mul(self.cols) != Some(self.data.len()) {
            return Err(Error::Invalid(format!(
                "matrix of {} × {} holds {} entries, expected {}",
                self.rows,
                self.cols,
                self.data.len(),
                self.rows.saturating_mul(self.cols)
            )));
        }
        Ok(DMatrix::from_column_slice(
            self.rows,
            self.cols,
            self.data.as_slice(),
        ))
    }
}

/// [`Evaluation`] in FFI-safe form: every residual and the whole Jacobian of one evaluation.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct FfiEvaluation {
    /// Residuals, length m.
    pub residuals: RVec<f64>,
    /// Jacobian, m × n.
    pub jacobian: FfiMatrix,
}

impl From<&Evaluation> for FfiEvaluation {
    fn from(e: &Evaluation) -> Self {
        FfiEvaluation {
            residuals: e.residuals.clone().into(),
            jacobian: (&e.jacobian).into(),
        }
    }
}

impl FfiEvaluation {
    /// The plain evaluation; the Jacobian must have one row per residual.
    pub fn to_evaluation(&self) -> Result<Evaluation> {
        let jacobian = self.jacobian.to_matrix()?;
        if jacobian.nrows() != self.residuals.len() {
            return Err(Error::Invalid(format!(
                "Jacobian has {} rows but there are {} residuals",
                jacobian.nrows(),
                self.residuals.len()
            )));
        }
        Ok(Evaluation {
            residuals: self.residuals.to_vec(),
            jacobian,
        })
    }
}

/// [`NormalEquations`] in FFI-safe form: the residuals, JᵀJ and Jᵀr of one evaluation.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct FfiNormalEquations {
    /// Residuals, length m.
    pub residuals: RVec<f64>,
    /// JᵀJ, n × n.
    pub normal: FfiMatrix,
    /// Jᵀr, length n.
    pub gradient: RVec<f64>,
}

impl From<&NormalEquations> for FfiNormalEquations {
    fn from(e: &NormalEquations) -> Self {
        FfiNormalEquations {
            residuals: e.residuals.clone().into(),
            normal: (&e.normal).into(),
            gradient: e.gradient.as_slice().to_vec().into(),
        }
    }
}

impl FfiNormalEquations {
    /// The plain normal equations; JᵀJ must be n × n for a gradient of length n.
    pub fn to_normal_equations(&self) -> Result<NormalEquations> {
        let normal = self.normal.to_matrix()?;
        let n = self.gradient.len();
        if normal.shape() != (n, n) {
            return Err(Error::Invalid(format!(
                "normal matrix is {} × {} for a gradient of {n} entries",
                normal.nrows(),
                normal.ncols()
            )));
        }
        Ok(NormalEquations {
            residuals: self.residuals.to_vec(),
            normal,
            gradient: DVector::from_column_slice(self.gradient.as_slice()),
        })
    }
}

/// Lower and upper bound of one parameter (±∞ when free).
#[repr(C)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq)]
pub struct FfiBound {
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
}

/// [`StopReason`] in FFI-safe form.
#[repr(u8)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq, Eq)]
pub enum FfiStopReason {
    /// [`StopReason::CostChange`].
    CostChange,
    /// [`StopReason::StepSize`].
    StepSize,
    /// [`StopReason::Gradient`].
    Gradient,
    /// [`StopReason::IterationLimit`].
    IterationLimit,
}

impl From<StopReason> for FfiStopReason {
    fn from(s: StopReason) -> Self {
        match s {
            StopReason::CostChange => FfiStopReason::CostChange,
            StopReason::StepSize => FfiStopReason::StepSize,
            StopReason::Gradient => FfiStopReason::Gradient,
            StopReason::IterationLimit => FfiStopReason::IterationLimit,
        }
    }
}

impl From<FfiStopReason> for StopReason {
    fn from(s: FfiStopReason) -> Self {
        match s {
            FfiStopReason::CostChange => StopReason::CostChange,
            FfiStopReason::StepSize => StopReason::StepSize,
            FfiStopReason::Gradient => StopReason::Gradient,
            FfiStopReason::IterationLimit => StopReason::IterationLimit,
        }
    }
}

/// [`Iteration`] in FFI-safe form.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq)]
pub struct FfiIteration {
    /// Iteration number, from 1.
    pub index: u64,
    /// Cost ½‖r‖² after the iteration.
    pub cost: f64,
    /// Damping (μ or trust radius).
    pub damping: f64,
    /// Whether the step was accepted.
    pub accepted: bool,
}

/// [`Solution`] in FFI-safe form.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct FfiSolution {
    /// Parameter vector at the solution.
    pub x: RVec<f64>,
    /// Cost ½‖r(x)‖².
    pub cost: f64,
    /// Iterations taken.
    pub iterations: u64,
    /// Why the solver stopped.
    pub stop: FfiStopReason,
    /// Indices of parameters on a bound.
    pub active_bounds: RVec<u64>,
    /// The iterations, in order.
    pub history: RVec<FfiIteration>,
}

impl From<&Iteration> for FfiIteration {
    fn from(it: &Iteration) -> Self {
        FfiIteration {
            index: it.index as u64,
            cost: it.cost,
            damping: it.damping,
            accepted: it.accepted,
        }
    }
}

impl From<&FfiIteration> for Iteration {
    fn from(it: &FfiIteration) -> Self {
        Iteration {
            index: it.index as usize,
            cost: it.cost,
            damping: it.damping,
            accepted: it.accepted,
        }
    }
}

impl From<&Solution> for FfiSolution {
    fn from(s: &Solution) -> Self {
        FfiSolution {
            x: s.x.clone().into(),
            cost: s.cost,
            iterations: s.iterations as u64,
            stop: s.stop.into(),
            active_bounds: s.active_bounds.iter().map(|&i| i as u64).collect(),
            history: s.history.iter().map(FfiIteration::from).collect(),
        }
    }
}

impl From<&FfiSolution> for Solution {
    fn from(s: &FfiSolution) -> Self {
        Solution {
            x: s.x.to_vec(),
            cost: s.cost,
            iterations: s.iterations as usize,
            stop: s.stop.into(),
            active_bounds: s.active_bounds.iter().map(|&i| i as usize).collect(),
            history: s.history.iter().map(Iteration::from).collect(),
        }
    }
}

/// [`ControllerStatus`] in FFI-safe form.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct FfiControllerStatus {
    /// The last move completed and the robot stands still.
    pub ready: bool,
    /// Controller error codes by name.
    pub errors: RVec<RString>,
}

impl From<&ControllerStatus> for FfiControllerStatus {
    fn from(s: &ControllerStatus) -> Self {
        FfiControllerStatus {
            ready: s.ready,
            errors: s.errors.iter().map(|e| RString::from(e.as_str())).collect(),
        }
    }
}

impl From<&FfiControllerStatus> for ControllerStatus {
    fn from(s: &FfiControllerStatus) -> Self {
        ControllerStatus {
            ready: s.ready,
            errors: s.errors.iter().map(|e| e.to_string()).collect(),
        }
    }
}

/// [`CompensationRequest`] in FFI-safe form: the whole batch of targets.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct FfiCompensationRequest {
    /// Nominal model, robot TOML text.
    pub nominal: RString,
    /// Calibrated model, robot TOML text.
    pub calibrated: RString,
    /// Desired TCP poses (mm).
    pub targets: RVec<FfiPose>,
    /// IK seed (model joints, rad / mm).
    pub seed: RVec<f64>,
    /// Measuring ← controller transform, when the caller gives one.
    pub controller_frame: ROption<FfiPose>,
}

impl From<&CompensationRequest> for FfiCompensationRequest {
    fn from(r: &CompensationRequest) -> Self {
        FfiCompensationRequest {
            nominal: r.nominal.as_str().into(),
            calibrated: r.calibrated.as_str().into(),
            targets: r.targets.iter().map(FfiPose::from).collect(),
            seed: r.seed.clone().into(),
            controller_frame: r.controller_frame.as_ref().map(FfiPose::from).into(),
        }
    }
}

impl FfiCompensationRequest {
    /// The plain request.
    pub fn to_request(&self) -> Result<CompensationRequest> {
        Ok(CompensationRequest {
            nominal: self.nominal.to_string(),
            calibrated: self.calibrated.to_string(),
            targets: self
                .targets
                .iter()
                .map(FfiPose::to_isometry)
                .collect::<Result<_>>()?,
            seed: self.seed.to_vec(),
            controller_frame: match &self.controller_frame {
                ROption::RSome(p) => Some(p.to_isometry()?),
                ROption::RNone => None,
            },
        })
    }
}

/// [`CompensatedTarget`] in FFI-safe form.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct FfiCompensatedTarget {
    /// Pose to send to the controller (mm).
    pub pose: FfiPose,
    /// Joints for it (model joints, rad / mm).
    pub joints: RVec<f64>,
    /// Predicted position error (mm).
    pub predicted_residual: f64,
    /// Size of the correction (mm).
    pub correction: f64,
    /// Correction iterations used.
    pub iterations: u64,
}

impl From<&CompensatedTarget> for FfiCompensatedTarget {
    fn from(t: &CompensatedTarget) -> Self {
        FfiCompensatedTarget {
            pose: (&t.pose).into(),
            joints: t.joints.clone().into(),
            predicted_residual: t.predicted_residual,
            correction: t.correction,
            iterations: t.iterations as u64,
        }
    }
}

impl FfiCompensatedTarget {
    /// The plain compensated target.
    pub fn to_target(&self) -> Result<CompensatedTarget> {
        Ok(CompensatedTarget {
            pose: self.pose.to_isometry()?,
            joints: self.joints.to_vec(),
            predicted_residual: self.predicted_residual,
            correction: self.correction,
            iterations: self.iterations as usize,
        })
    }
}

/// One component a library provides, as its manifest lists it.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct FfiComponentInfo {
    /// Its kind.
    pub kind: FfiComponentKind,
    /// Its name, unique per kind across all loaded libraries.
    pub name: RString,
    /// One-line description.
    pub description: RString,
}

/// What a library says about itself.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct FfiManifest {
    /// Library name.
    pub library: RString,
    /// Library version (the plugin crate's version).
    pub version: RString,
    /// The robcal-sdk version it was built against.
    pub sdk_version: RString,
    /// The components it provides.
    pub components: RVec<FfiComponentInfo>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn pose_round_trips() {
        let pose = Isometry3::new(Vector3::new(1.0, -2.5, 300.0), Vector3::new(0.3, -0.2, 1.1));
        let back = FfiPose::from(&pose).to_isometry().unwrap();
        assert!((back.translation.vector - pose.translation.vector).norm() < 1e-12);
        assert!(back.rotation.angle_to(&pose.rotation) < 1e-12);
    }

    #[test]
    fn zero_quaternion_is_rejected() {
        let mut ffi = FfiPose::from(&Isometry3::identity());
        ffi.rotation = [0.0; 4];
        let err = ffi.to_isometry().unwrap_err();
        assert!(err.to_string().contains("not a rotation"), "{err}");
    }

    #[test]
    fn matrix_is_column_major_and_checks_its_length() {
        let m = DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let ffi = FfiMatrix::from(&m);
        assert_eq!(ffi.data.as_slice(), &[1.0, 4.0, 2.0, 5.0, 3.0, 6.0]);
        assert_eq!(ffi.to_matrix().unwrap(), m);
        let bad = FfiMatrix {
            rows: 2,
            cols: 2,
            data: vec![1.0; 3].into(),
        };
        assert!(
            bad.to_matrix()
                .unwrap_err()
                .to_string()
                .contains("expected 4")
        );
    }
}

/// [`ProgramTarget`] in FFI-safe form.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct FfiProgramTarget {
    /// Name, or the instruction of an inline target.
    pub name: RString,
    /// Line (1-based).
    pub line: u64,
    /// Column (1-based).
    pub column: u64,
    /// Byte ranges `[start, end)` of the pose's numbers.
    pub spans: RVec<[u64; 2]>,
    /// Pose (mm), work object frame.
    pub pose: FfiPose,
    /// Configuration data as written.
    pub configuration: RString,
    /// Tool name, where the program names one.
    pub tool: ROption<RString>,
    /// Work object name, where the program names one.
    pub work_object: ROption<RString>,
}

/// [`ProgramFrame`] in FFI-safe form.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct FfiProgramFrame {
    /// Name.
    pub name: RString,
    /// Frame (mm).
    pub pose: FfiPose,
    /// Line of the declaration (1-based).
    pub line: u64,
}

/// [`Program`] in FFI-safe form.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct FfiProgram {
    /// Targets, in file order.
    pub targets: RVec<FfiProgramTarget>,
    /// Declared tools.
    pub tools: RVec<FfiProgramFrame>,
    /// Declared work objects.
    pub work_objects: RVec<FfiProgramFrame>,
}

/// One new target value for [`crate::ProgramFormat::write`].
#[repr(C)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq)]
pub struct FfiReplacement {
    /// Index into the parsed program's targets.
    pub target: u64,
    /// New pose (mm), work object frame.
    pub pose: FfiPose,
}

fn ffi_string(s: &Option<String>) -> ROption<RString> {
    s.as_deref().map(RString::from).into()
}

fn plain_string(s: &ROption<RString>) -> Option<String> {
    s.as_ref().map(|s| s.to_string()).into_option()
}

fn index(value: u64, what: &str) -> Result<usize> {
    usize::try_from(value).map_err(|_| Error::Invalid(format!("{what} {value} is out of range")))
}

impl From<&ProgramFrame> for FfiProgramFrame {
    fn from(f: &ProgramFrame) -> Self {
        FfiProgramFrame {
            name: f.name.as_str().into(),
            pose: FfiPose::from(&f.pose),
            line: f.line as u64,
        }
    }
}

impl FfiProgramFrame {
    /// The plain frame.
    pub fn to_frame(&self) -> Result<ProgramFrame> {
        Ok(ProgramFrame {
            name: self.name.to_string(),
            pose: self.pose.to_isometry()?,
            line: index(self.line, "line")?,
        })
    }
}

impl From<&Program> for FfiProgram {
    fn from(p: &Program) -> Self {
        FfiProgram {
            targets: p
                .targets
                .iter()
                .map(|t| FfiProgramTarget {
                    name: t.name.as_str().into(),
                    line: t.line as u64,
                    column: t.column as u64,
                    spans: t.spans.iter().map(|&(a, b)| [a as u64, b as u64]).collect(),
                    pose: FfiPose::from(&t.pose),
                    configuration: t.configuration.as_str().into(),
                    tool: ffi_string(&t.tool),
                    work_object: ffi_string(&t.work_object),
                })
                .collect(),
            tools: p.tools.iter().map(FfiProgramFrame::from).collect(),
            work_objects: p.work_objects.iter().map(FfiProgramFrame::from).collect(),
        }
    }
}

impl FfiProgram {
    /// The plain program.
    pub fn to_program(&self) -> Result<Program> {
        let targets = self
            .targets
            .iter()
            .map(|t| {
                Ok(ProgramTarget {
                    name: t.name.to_string(),
                    line: index(t.line, "line")?,
                    column: index(t.column, "column")?,
                    spans: t
                        .spans
                        .iter()
                        .map(|&[a, b]| Ok((index(a, "span start")?, index(b, "span end")?)))
                        .collect::<Result<_>>()?,
                    pose: t.pose.to_isometry()?,
                    configuration: t.configuration.to_string(),
                    tool: plain_string(&t.tool),
                    work_object: plain_string(&t.work_object),
                })
            })
            .collect::<Result<_>>()?;
        Ok(Program {
            targets,
            tools: self
                .tools
                .iter()
                .map(FfiProgramFrame::to_frame)
                .collect::<Result<_>>()?,
            work_objects: self
                .work_objects
                .iter()
                .map(FfiProgramFrame::to_frame)
                .collect::<Result<_>>()?,
        })
    }
}

impl From<&(TargetId, Isometry3<f64>)> for FfiReplacement {
    fn from((target, pose): &(TargetId, Isometry3<f64>)) -> Self {
        FfiReplacement {
            target: *target as u64,
            pose: FfiPose::from(pose),
        }
    }
}

impl FfiReplacement {
    /// The plain replacement.
    pub fn to_replacement(&self) -> Result<(TargetId, Isometry3<f64>)> {
        Ok((index(self.target, "target")?, self.pose.to_isometry()?))
    }
}

/// [`TargetSolutions`] in FFI-safe form.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct FfiTargetSolutions {
    /// Configuration data as the format parsed it.
    pub configuration: RString,
    /// Joint vectors (model joints, rad / mm).
    pub solutions: RVec<RVec<f64>>,
}

/// [`ConfigurationRequest`] in FFI-safe form.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct FfiConfigurationRequest {
    /// Nominal model, robot TOML text.
    pub nominal: RString,
    /// One entry per target.
    pub targets: RVec<FfiTargetSolutions>,
}

/// [`SolutionConfiguration`] in FFI-safe form.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct FfiSolutionConfiguration {
    /// The solution's configuration, in the format's notation.
    pub configuration: RString,
    /// Whether it is the one named.
    pub matches: bool,
}

/// [`ConfigurationReading`] in FFI-safe form.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct FfiConfigurationReading {
    /// The configuration named, if any.
    pub named: ROption<RString>,
    /// One per solution when one is named.
    pub solutions: RVec<FfiSolutionConfiguration>,
}

impl From<&ConfigurationRequest> for FfiConfigurationRequest {
    fn from(r: &ConfigurationRequest) -> Self {
        FfiConfigurationRequest {
            nominal: r.nominal.as_str().into(),
            targets: r
                .targets
                .iter()
                .map(|t| FfiTargetSolutions {
                    configuration: t.configuration.as_str().into(),
                    solutions: t
                        .solutions
                        .iter()
                        .map(|q| RVec::from(q.as_slice()))
                        .collect(),
                })
                .collect(),
        }
    }
}

impl FfiConfigurationRequest {
    /// The plain request.
    pub fn to_request(&self) -> ConfigurationRequest {
        ConfigurationRequest {
            nominal: self.nominal.to_string(),
            targets: self
                .targets
                .iter()
                .map(|t| TargetSolutions {
                    configuration: t.configuration.to_string(),
                    solutions: t.solutions.iter().map(|q| q.to_vec()).collect(),
                })
                .collect(),
        }
    }
}

impl From<&ConfigurationReading> for FfiConfigurationReading {
    fn from(r: &ConfigurationReading) -> Self {
        FfiConfigurationReading {
            named: ffi_string(&r.named),
            solutions: r
                .solutions
                .iter()
                .map(|s| FfiSolutionConfiguration {
                    configuration: s.configuration.as_str().into(),
                    matches: s.matches,
                })
                .collect(),
        }
    }
}

impl FfiConfigurationReading {
    /// The plain reading.
    pub fn to_reading(&self) -> ConfigurationReading {
        ConfigurationReading {
            named: plain_string(&self.named),
            solutions: self
                .solutions
                .iter()
                .map(|s| SolutionConfiguration {
                    configuration: s.configuration.to_string(),
                    matches: s.matches,
                })
                .collect(),
        }
    }
}
