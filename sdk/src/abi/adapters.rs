//! Adapters both ways between the plain traits of [`crate::component`] and their
//! `#[sabi_trait]` objects.
//!
//! - [`Exported`] wraps a plain component (or the host's [`Problem`]) so it can be handed across
//!   the ABI; every call runs inside `catch_unwind`, and a panic comes back as
//!   [`Error::Panic`] naming the component and the method.
//! - The `Imported*` types wrap a trait object received across the ABI and implement the plain
//!   trait again, so code on the other side never sees abi_stable types.

use std::mem::ManuallyDrop;
use std::panic::{AssertUnwindSafe, catch_unwind};

use abi_stable::{
    RMut,
    sabi_trait::TD_Opaque,
    std_types::{RBox, RResult, RSlice, RString, RVec},
};
use nalgebra::Isometry3;

use super::{
    FfiBound, FfiCompensatedTarget, FfiCompensationRequest, FfiCompensator, FfiCompensator_TO,
    FfiControllerStatus, FfiEvaluation, FfiMeasurement, FfiMeasurementDevice,
    FfiMeasurementDevice_TO, FfiPose, FfiProblem, FfiProblem_TO, FfiRobotController,
    FfiRobotController_TO, FfiRobotModel, FfiRobotModel_TO, FfiSolution, FfiSolver, FfiSolver_TO,
    PluginError,
};
use crate::{
    CompensatedTarget, CompensationRequest, Compensator, ControllerStatus, Error, Evaluation,
    Measurement, MeasurementDevice, Problem, Result, RobotController, RobotModel, Solution, Solver,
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
}

/// A robot model received across the ABI.
pub struct ImportedRobotModel {
    label: String,
    obj: FfiRobotModel_TO<'static, RBox<()>>,
}

impl ImportedRobotModel {
    /// The component's label: kind, name and library.
    pub fn label(&self) -> &str {
        &self.label
    }
}

impl RobotModel for ImportedRobotModel {
    fn description(&self) -> Result<String> {
        plain(self.obj.description()).map(RString::into_string)
    }
}

/// A controller received across the ABI.
pub struct ImportedRobotController {
    label: String,
    obj: FfiRobotController_TO<'static, RBox<()>>,
}

impl ImportedRobotController {
    /// The component's label: kind, name and library.
    pub fn label(&self) -> &str {
        &self.label
    }
}

impl RobotController for ImportedRobotController {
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

/// A measuring device received across the ABI.
pub struct ImportedMeasurementDevice {
    label: String,
    obj: FfiMeasurementDevice_TO<'static, RBox<()>>,
}

impl ImportedMeasurementDevice {
    /// The component's label: kind, name and library.
    pub fn label(&self) -> &str {
        &self.label
    }
}

impl MeasurementDevice for ImportedMeasurementDevice {
    fn measure(&mut self) -> Result<Measurement> {
        plain(self.obj.measure())?
            .to_measurement()
            .map_err(|e| from_peer(&self.label, e))
    }
}

/// A solver received across the ABI.
pub struct ImportedSolver {
    label: String,
    obj: FfiSolver_TO<'static, RBox<()>>,
}

impl ImportedSolver {
    /// The component's label: kind, name and library.
    pub fn label(&self) -> &str {
        &self.label
    }
}

impl Solver for ImportedSolver {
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

/// A compensator received across the ABI.
pub struct ImportedCompensator {
    label: String,
    obj: FfiCompensator_TO<'static, RBox<()>>,
}

impl ImportedCompensator {
    /// The component's label: kind, name and library.
    pub fn label(&self) -> &str {
        &self.label
    }
}

impl Compensator for ImportedCompensator {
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

/// A component of any kind, in plain Rust.
pub enum Component {
    /// A robot model.
    RobotModel(Box<dyn RobotModel>),
    /// A controller link.
    RobotController(Box<dyn RobotController>),
    /// A measuring device.
    MeasurementDevice(Box<dyn MeasurementDevice>),
    /// A solver.
    Solver(Box<dyn Solver>),
    /// A compensator.
    Compensator(Box<dyn Compensator>),
}

impl std::fmt::Debug for Component {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Component::{:?}", self.kind())
    }
}

impl Component {
    /// Its kind.
    pub fn kind(&self) -> crate::ComponentKind {
        use crate::ComponentKind as K;
        match self {
            Component::RobotModel(_) => K::RobotModel,
            Component::RobotController(_) => K::RobotController,
            Component::MeasurementDevice(_) => K::MeasurementDevice,
            Component::Solver(_) => K::Solver,
            Component::Compensator(_) => K::Compensator,
        }
    }

    /// Wraps it for the ABI; `label` names it in panic messages.
    pub fn export(self, label: &str) -> super::FfiComponent {
        use super::FfiComponent as F;
        match self {
            Component::RobotModel(c) => F::RobotModel(FfiRobotModel_TO::from_value(
                Exported::new(label, c),
                TD_Opaque,
            )),
            Component::RobotController(c) => F::RobotController(FfiRobotController_TO::from_value(
                Exported::new(label, c),
                TD_Opaque,
            )),
            Component::MeasurementDevice(c) => F::MeasurementDevice(
                FfiMeasurementDevice_TO::from_value(Exported::new(label, c), TD_Opaque),
            ),
            Component::Solver(c) => {
                F::Solver(FfiSolver_TO::from_value(Exported::new(label, c), TD_Opaque))
            }
            Component::Compensator(c) => F::Compensator(FfiCompensator_TO::from_value(
                Exported::new(label, c),
                TD_Opaque,
            )),
        }
    }

    /// Unwraps a component received across the ABI into the plain traits.
    pub fn import(component: super::FfiComponent, label: &str) -> Component {
        use super::FfiComponent as F;
        let label = label.to_owned();
        match component {
            F::RobotModel(obj) => {
                Component::RobotModel(Box::new(ImportedRobotModel { label, obj }))
            }
            F::RobotController(obj) => {
                Component::RobotController(Box::new(ImportedRobotController { label, obj }))
            }
            F::MeasurementDevice(obj) => {
                Component::MeasurementDevice(Box::new(ImportedMeasurementDevice { label, obj }))
            }
            F::Solver(obj) => Component::Solver(Box::new(ImportedSolver { label, obj })),
            F::Compensator(obj) => {
                Component::Compensator(Box::new(ImportedCompensator { label, obj }))
            }
        }
    }
}
