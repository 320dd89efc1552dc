//! Adapters both ways between the plain traits of [`crate::component`] and their
//! `#[sabi_trait]` objects.
//!
//! - [`Exported`] wraps a plain component (or the host's [`Problem`]) so it can be handed across
//!   the ABI; every call runs inside `catch_unwind`, and a panic comes back as
//!   [`Error::Panic`] naming the component and the method.
//! - [`Imported`] wraps a trait object received across the ABI and implements the plain trait
//!   again, so code on the other side never sees abi_stable types.
//!
//! The methods are written once per trait here; which kind goes with which object is
//! [`super::kind`]'s table.

use std::mem::ManuallyDrop;
use std::panic::{AssertUnwindSafe, catch_unwind};

use abi_stable::{
    RMut,
    sabi_trait::TD_Opaque,
    std_types::{RBox, ROption, RResult, RSlice, RStr, RString, RVec},
};
use nalgebra::{Isometry3, Point3};

use super::{
    FfiBound, FfiCompensatedTarget, FfiCompensationRequest, FfiCompensator, FfiCompensator_TO,
    FfiConfigurationReading, FfiConfigurationRequest, FfiControllerStatus, FfiEvaluation,
    FfiMeasurement, FfiMeasurementDevice, FfiMeasurementDevice_TO, FfiNormalEquations, FfiPose,
    FfiProblem, FfiProblem_TO, FfiProgram, FfiProgramFormat, FfiProgramFormat_TO, FfiReplacement,
    FfiRobotController, FfiRobotController_TO, FfiRobotModel, FfiRobotModel_TO, FfiSimulator,
    FfiSimulator_TO, FfiSolution, FfiSolver, FfiSolver_TO, PluginError,
};
use crate::solver::NormalEquations;
use crate::{
    CompensatedTarget, CompensationRequest, Compensator, ConfigurationReading,
    ConfigurationRequest, ControllerStatus, Error, Evaluation, Measurement, MeasurementDevice,
    Problem, Program, ProgramFormat, Result, RobotController, RobotModel, Simulator, Solution,
    Solver, TargetId,
};

/// The text of a panic payload (`&str` or `String` payloads; others are named as such).
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "(panic payload is not a string)".to_owned()
    }
}

/// Runs `f`, turning a panic into [`Error::Panic`] that names `label` and `method`.
pub fn guard<R>(label: &str, method: &str, f: impl FnOnce() -> Result<R>) -> Result<R> {
    // The component is not used again by this call after a panic; the caller decides whether to
    // use it again, so asserting unwind safety here is sound.
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(result) => result,
        Err(payload) => Err(Error::Panic(format!(
            "{label}: `{method}` panicked: {}",
            panic_message(payload.as_ref())
        ))),
    }
}

fn ffi<T>(result: Result<T>) -> RResult<T, PluginError> {
    result.map_err(PluginError::from).into()
}

fn plain<T>(result: RResult<T, PluginError>) -> Result<T> {
    result.into_result().map_err(Error::from)
}

/// Prefixes an error about malformed data received from the other side with its source.
fn from_peer(label: &str, error: Error) -> Error {
    match error {
        Error::Invalid(m) => Error::Invalid(format!("{label} returned malformed data: {m}")),
        other => other,
    }
}

/// A plain component (or problem) made ready to cross the ABI as a `#[sabi_trait]` object.
pub struct Exported<T: ?Sized> {
    label: String,
    // Dropped by hand, inside `catch_unwind`: the drop runs behind abi_stable's `extern "C"`
    // destructor, where an unwinding panic would abort the process.
    inner: ManuallyDrop<Box<T>>,
}

impl<T: ?Sized> Drop for Exported<T> {
    fn drop(&mut self) {
        let inner = &mut self.inner;
        // A panic while dropping has nowhere to go but the panic hook, which has printed it.
        // SAFETY: `inner` is dropped exactly once, here, and never used afterwards.
        let _ = catch_unwind(AssertUnwindSafe(|| unsafe { ManuallyDrop::drop(inner) }));
    }
}

impl<T: ?Sized> Exported<T> {
    /// Wraps `inner`; `label` names it in panic messages (e.g. ``device `romer` (robcal_romer)``).
    pub fn new(label: impl Into<String>, inner: Box<T>) -> Self {
        Exported {
            label: label.into(),
            inner: ManuallyDrop::new(inner),
        }
    }
}

impl FfiRobotModel for Exported<dyn RobotModel> {
    fn description(&self) -> RResult<RString, PluginError> {
        ffi(guard(&self.label, "description", || {
            self.inner.description().map(RString::from)
        }))
    }
}

impl FfiRobotController for Exported<dyn RobotController> {
    fn joints(&mut self) -> RResult<RVec<f64>, PluginError> {
        let Exported { label, inner } = self;
        ffi(guard(label, "joints", || inner.joints().map(RVec::from)))
    }
    fn tcp(&mut self) -> RResult<FfiPose, PluginError> {
        let Exported { label, inner } = self;
        ffi(guard(label, "tcp", || {
            inner.tcp().map(|p| FfiPose::from(&p))
        }))
    }
    fn move_joints(&mut self, target: RSlice<'_, f64>) -> RResult<(), PluginError> {
        let Exported { label, inner } = self;
        ffi(guard(label, "move_joints", || {
            inner.move_joints(target.as_slice())
        }))
    }
    fn move_linear(&mut self, target: FfiPose) -> RResult<(), PluginError> {
        let Exported { label, inner } = self;
        ffi(guard(label, "move_linear", || {
            inner.move_linear(&target.to_isometry()?)
        }))
    }
    fn status(&mut self) -> RResult<FfiControllerStatus, PluginError> {
        let Exported { label, inner } = self;
        ffi(guard(label, "status", || {
            inner.status().map(|s| FfiControllerStatus::from(&s))
        }))
    }
}

impl FfiMeasurementDevice for Exported<dyn MeasurementDevice> {
    fn measure(&mut self) -> RResult<FfiMeasurement, PluginError> {
        let Exported { label, inner } = self;
        ffi(guard(label, "measure", || {
            inner.measure().map(|m| FfiMeasurement::from(&m))
        }))
    }
    fn measure_near(
        &mut self,
        expected: ROption<[f64; 3]>,
    ) -> RResult<FfiMeasurement, PluginError> {
        let Exported { label, inner } = self;
        ffi(guard(label, "measure_near", || {
            let expected = expected.into_option().map(Point3::from);
            inner
                .measure_near(expected)
                .map(|m| FfiMeasurement::from(&m))
        }))
    }
}

impl FfiSolver for Exported<dyn Solver> {
    fn solve(
        &mut self,
        problem: FfiProblem_TO<'_, RMut<'_, ()>>,
    ) -> RResult<FfiSolution, PluginError> {
        let Exported { label, inner } = self;
        let mut problem = ImportedProblem { obj: problem };
        ffi(guard(label, "solve", || {
            inner.solve(&mut problem).map(|s| FfiSolution::from(&s))
        }))
    }
}

impl FfiCompensator for Exported<dyn Compensator> {
    fn compensate(
        &mut self,
        request: &FfiCompensationRequest,
    ) -> RResult<RVec<RResult<FfiCompensatedTarget, PluginError>>, PluginError> {
        let Exported { label, inner } = self;
        ffi(guard(label, "compensate", || {
            let request = request.to_request()?;
            let targets = inner.compensate(&request)?;
            Ok(targets
                .into_iter()
                .map(|t| ffi(t.map(|t| FfiCompensatedTarget::from(&t))))
                .collect())
        }))
    }
}

impl FfiSimulator for Exported<dyn Simulator> {
    fn endpoint(&self) -> RResult<RString, PluginError> {
        ffi(guard(&self.label, "endpoint", || {
            self.inner.endpoint().map(RString::from)
        }))
    }
    fn stop(&mut self) -> RResult<(), PluginError> {
        let Exported { label, inner } = self;
        ffi(guard(label, "stop", || inner.stop()))
    }
}

impl FfiProgramFormat for Exported<dyn ProgramFormat> {
    fn parse(&self, text: RStr<'_>) -> RResult<FfiProgram, PluginError> {
        ffi(guard(&self.label, "parse", || {
            self.inner
                .parse(text.as_str())
                .map(|p| FfiProgram::from(&p))
        }))
    }
    fn write(
        &self,
        text: RStr<'_>,
        replacements: RSlice<'_, FfiReplacement>,
    ) -> RResult<RString, PluginError> {
        ffi(guard(&self.label, "write", || {
            let replacements = replacements
                .iter()
                .map(FfiReplacement::to_replacement)
                .collect::<Result<Vec<_>>>()?;
            self.inner
                .write(text.as_str(), &replacements)
                .map(RString::from)
        }))
    }
    fn extensions(&self) -> RResult<RVec<RString>, PluginError> {
        ffi(guard(&self.label, "extensions", || {
            Ok(self
                .inner
                .extensions()?
                .into_iter()
                .map(RString::from)
                .collect())
        }))
    }
    fn configurations(
        &self,
        request: &FfiConfigurationRequest,
    ) -> RResult<RVec<RResult<FfiConfigurationReading, PluginError>>, PluginError> {
        ffi(guard(&self.label, "configurations", || {
            let readings = self.inner.configurations(&request.to_request())?;
            Ok(readings
                .into_iter()
                .map(|r| ffi(r.map(|r| FfiConfigurationReading::from(&r))))
                .collect())
        }))
    }
}

/// The host's problem as handed to a plugin's solver. Names, start and bounds are read once,
/// before the solve, so that only `evaluate` runs host code during the solve.
struct ExportedProblem<'a> {
    names: RVec<RString>,
    initial: RVec<f64>,
    bounds: RVec<FfiBound>,
    inner: &'a mut dyn Problem,
}

impl FfiProblem for ExportedProblem<'_> {
    fn parameter_names(&self) -> RVec<RString> {
        self.names.clone()
    }
    fn initial(&self) -> RVec<f64> {
        self.initial.clone()
    }
    fn bounds(&self) -> RVec<FfiBound> {
        self.bounds.clone()
    }
    fn evaluate(&mut self, x: RSlice<'_, f64>) -> RResult<FfiEvaluation, PluginError> {
        let inner = &mut *self.inner;
        ffi(guard("the host's problem", "evaluate", || {
            inner
                .evaluate(x.as_slice())
                .map(|e| FfiEvaluation::from(&e))
        }))
    }
    fn normal_equations(&mut self, x: RSlice<'_, f64>) -> RResult<FfiNormalEquations, PluginError> {
        let inner = &mut *self.inner;
        ffi(guard("the host's problem", "normal_equations", || {
            inner
                .normal_equations(x.as_slice())
                .map(|e| FfiNormalEquations::from(&e))
        }))
    }
}

/// The host's problem as a plugin's solver sees it: the plain [`Problem`] trait.
struct ImportedProblem<'a, 'b> {
    obj: FfiProblem_TO<'a, RMut<'b, ()>>,
}

impl Problem for ImportedProblem<'_, '_> {
    fn parameter_names(&self) -> Vec<String> {
        self.obj
            .parameter_names()
            .into_iter()
            .map(RString::into_string)
            .collect()
    }
    fn initial(&self) -> Vec<f64> {
        self.obj.initial().into_vec()
    }
    fn bounds(&self) -> Vec<(f64, f64)> {
        self.obj
            .bounds()
            .iter()
            .map(|b| (b.lower, b.upper))
            .collect()
    }
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation> {
        plain(self.obj.evaluate(x.into()))?
            .to_evaluation()
            .map_err(|e| from_peer("the host's problem", e))
    }
    fn normal_equations(&mut self, x: &[f64]) -> Result<NormalEquations> {
        plain(self.obj.normal_equations(x.into()))?
            .to_normal_equations()
            .map_err(|e| from_peer("the host's problem", e))
    }
}

/// A component received across the ABI (`obj`, its `#[sabi_trait]` object), behind the plain
/// trait of its kind.
pub struct Imported<O> {
    label: String,
    obj: O,
}

impl<O> Imported<O> {
    /// Wraps `obj`; `label` names it in error messages (kind, name and library).
    pub fn new(label: &str, obj: O) -> Self {
        Imported {
            label: label.to_owned(),
            obj,
        }
    }

    /// The component's label: kind, name and library.
    pub fn label(&self) -> &str {
        &self.label
    }
}

impl RobotModel for Imported<FfiRobotModel_TO<'static, RBox<()>>> {
    fn description(&self) -> Result<String> {
        plain(self.obj.description()).map(RString::into_string)
    }
}

impl RobotController for Imported<FfiRobotController_TO<'static, RBox<()>>> {
    fn joints(&mut self) -> Result<Vec<f64>> {
        plain(self.obj.joints()).map(RVec::into_vec)
    }
    fn tcp(&mut self) -> Result<Isometry3<f64>> {
        plain(self.obj.tcp())?
            .to_isometry()
            .map_err(|e| from_peer(&self.label, e))
    }
    fn move_joints(&mut self, target: &[f64]) -> Result<()> {
        plain(self.obj.move_joints(target.into()))
    }
    fn move_linear(&mut self, target: &Isometry3<f64>) -> Result<()> {
        plain(self.obj.move_linear(target.into()))
    }
    fn status(&mut self) -> Result<ControllerStatus> {
        plain(self.obj.status()).map(|s| ControllerStatus::from(&s))
    }
}

impl MeasurementDevice for Imported<FfiMeasurementDevice_TO<'static, RBox<()>>> {
    fn measure(&mut self) -> Result<Measurement> {
        plain(self.obj.measure())?
            .to_measurement()
            .map_err(|e| from_peer(&self.label, e))
    }
    fn measure_near(&mut self, expected: Option<Point3<f64>>) -> Result<Measurement> {
        let expected = expected.map(|p| [p.x, p.y, p.z]);
        plain(self.obj.measure_near(expected.into()))?
            .to_measurement()
            .map_err(|e| from_peer(&self.label, e))
    }
}

impl Solver for Imported<FfiSolver_TO<'static, RBox<()>>> {
    fn solve(&mut self, problem: &mut dyn Problem) -> Result<Solution> {
        let (names, initial, bounds) = guard("the host's problem", "setup", || {
            let names: RVec<RString> = problem
                .parameter_names()
                .into_iter()
                .map(RString::from)
                .collect();
            let initial = RVec::from(problem.initial());
            let bounds: RVec<FfiBound> = problem
                .bounds()
                .into_iter()
                .map(|(lower, upper)| FfiBound { lower, upper })
                .collect();
            Ok((names, initial, bounds))
        })?;
        let mut exported = ExportedProblem {
            names,
            initial,
            bounds,
            inner: problem,
        };
        let obj = FfiProblem_TO::from_ptr(&mut exported, TD_Opaque);
        let solution = plain(self.obj.solve(obj))?;
        Ok(Solution::from(&solution))
    }
}

impl Compensator for Imported<FfiCompensator_TO<'static, RBox<()>>> {
    fn compensate(
        &mut self,
        request: &CompensationRequest,
    ) -> Result<Vec<Result<CompensatedTarget>>> {
        let request = FfiCompensationRequest::from(request);
        let targets = plain(self.obj.compensate(&request))?;
        Ok(targets
            .into_iter()
            .map(|t| plain(t).and_then(|t| t.to_target().map_err(|e| from_peer(&self.label, e))))
            .collect())
    }
}

impl Simulator for Imported<FfiSimulator_TO<'static, RBox<()>>> {
    fn endpoint(&self) -> Result<String> {
        plain(self.obj.endpoint()).map(RString::into_string)
    }
    fn stop(&mut self) -> Result<()> {
        plain(self.obj.stop())
    }
}

impl ProgramFormat for Imported<FfiProgramFormat_TO<'static, RBox<()>>> {
    fn parse(&self, text: &str) -> Result<Program> {
        plain(self.obj.parse(text.into()))?
            .to_program()
            .map_err(|e| from_peer(&self.label, e))
    }
    fn write(&self, text: &str, replacements: &[(TargetId, Isometry3<f64>)]) -> Result<String> {
        let replacements: Vec<FfiReplacement> =
            replacements.iter().map(FfiReplacement::from).collect();
        plain(self.obj.write(text.into(), replacements.as_slice().into())).map(RString::into_string)
    }
    fn extensions(&self) -> Result<Vec<String>> {
        plain(self.obj.extensions()).map(|e| e.into_iter().map(RString::into_string).collect())
    }
    fn configurations(
        &self,
        request: &ConfigurationRequest,
    ) -> Result<Vec<Result<ConfigurationReading>>> {
        let request = FfiConfigurationRequest::from(request);
        let readings = plain(self.obj.configurations(&request))?;
        Ok(readings
            .into_iter()
            .map(|r| plain(r).map(|r| r.to_reading()))
            .collect())
    }
}
