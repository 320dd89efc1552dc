//! The component kinds as `#[sabi_trait]` objects: one per plain trait of
//! [`crate::component`], with FFI-safe arguments and `RResult<_, PluginError>` results.
//!
//! Calls are batched where the data is: one `evaluate` returns every residual and the whole
//! Jacobian (one `normal_equations` the residuals with JᵀJ and Jᵀr), one `compensate` takes the
//! whole target batch.

// The generated `*_TO` types and vtables are named, and their impls placed, by abi_stable.
#![allow(non_camel_case_types, missing_docs, non_local_definitions)]

use abi_stable::{
    sabi_trait,
    std_types::{ROption, RResult, RSlice, RStr, RString, RVec},
};

use super::{
    FfiBound, FfiCompensatedTarget, FfiCompensationRequest, FfiConfigurationReading,
    FfiConfigurationRequest, FfiControllerStatus, FfiEvaluation, FfiMeasurement,
    FfiNormalEquations, FfiPose, FfiProgram, FfiReplacement, FfiSolution, PluginError,
};

/// [`crate::RobotModel`] across the ABI.
#[sabi_trait]
pub trait FfiRobotModel: Send {
    /// Robot TOML text.
    fn description(&self) -> RResult<RString, PluginError>;
}

/// [`crate::RobotController`] across the ABI.
#[sabi_trait]
pub trait FfiRobotController: Send {
    /// Joint values, controller convention (rad / mm).
    fn joints(&mut self) -> RResult<RVec<f64>, PluginError>;
    /// Controller TCP pose (mm).
    fn tcp(&mut self) -> RResult<FfiPose, PluginError>;
    /// Joint move (rad / mm).
    fn move_joints(&mut self, target: RSlice<'_, f64>) -> RResult<(), PluginError>;
    /// Cartesian move (mm).
    fn move_linear(&mut self, target: FfiPose) -> RResult<(), PluginError>;
    /// Controller status.
    fn status(&mut self) -> RResult<FfiControllerStatus, PluginError>;
}

/// [`crate::MeasurementDevice`] across the ABI.
#[sabi_trait]
pub trait FfiMeasurementDevice: Send {
    /// One TCP measurement.
    fn measure(&mut self) -> RResult<FfiMeasurement, PluginError>;
    /// One TCP measurement near the expected position (device frame, mm), when known.
    fn measure_near(&mut self, expected: ROption<[f64; 3]>)
    -> RResult<FfiMeasurement, PluginError>;
}

/// [`crate::Problem`] across the ABI, implemented by the host and handed to a plugin's solver.
///
/// Names, start and bounds are fixed for a problem: the host reads them once (guarded against
/// panics) before the solve, so only `evaluate` can fail.
#[sabi_trait]
pub trait FfiProblem {
    /// Parameter names.
    fn parameter_names(&self) -> RVec<RString>;
    /// Starting point.
    fn initial(&self) -> RVec<f64>;
    /// Bounds per parameter.
    fn bounds(&self) -> RVec<FfiBound>;
    /// Residuals and the whole Jacobian at `x`.
    fn evaluate(&mut self, x: RSlice<'_, f64>) -> RResult<FfiEvaluation, PluginError>;
    /// Residuals, JᵀJ and Jᵀr at `x` ([`crate::Problem::normal_equations`]).
    ///
    /// Added after the first 0.1 release, at the end of the vtable and with a default: a solver
    /// built against this SDK runs on a host built before it, whose vtable lacks the method,
    /// through this default, which forms them from `evaluate`. abi_stable's layout check lets a
    /// library's vtable be longer than the host's, not shorter, so a host built with this
    /// method refuses a plugin built before it as an incompatible ABI layout (`VTable: too many
    /// fields`): such a plugin must be rebuilt.
    fn normal_equations(&mut self, x: RSlice<'_, f64>) -> RResult<FfiNormalEquations, PluginError> {
        use abi_stable::std_types::RResult::{RErr, ROk};
        match self.evaluate(x) {
            ROk(e) => match e
                .to_evaluation()
                .and_then(|e| crate::solver::NormalEquations::from_evaluation(&e))
            {
                Ok(normal) => ROk(FfiNormalEquations::from(&normal)),
                Err(e) => RErr(PluginError::from(e)),
            },
            RErr(e) => RErr(e),
        }
    }
}

/// [`crate::Solver`] across the ABI.
#[sabi_trait]
pub trait FfiSolver: Send {
    /// Solves the host's problem.
    fn solve(
        &mut self,
        problem: FfiProblem_TO<'_, abi_stable::RMut<'_, ()>>,
    ) -> RResult<FfiSolution, PluginError>;
}

/// [`crate::Compensator`] across the ABI.
#[sabi_trait]
pub trait FfiCompensator: Send {
    /// Compensates the whole batch; each target has its own result.
    fn compensate(
        &mut self,
        request: &FfiCompensationRequest,
    ) -> RResult<RVec<RResult<FfiCompensatedTarget, PluginError>>, PluginError>;
}

/// [`crate::Simulator`] across the ABI.
#[sabi_trait]
pub trait FfiSimulator: Send {
    /// Where a client reaches it (a pseudo-terminal path, `host:port`).
    fn endpoint(&self) -> RResult<RString, PluginError>;
    /// Stops the server; the first error it ended with.
    fn stop(&mut self) -> RResult<(), PluginError>;
}

/// [`crate::ProgramFormat`] across the ABI.
#[sabi_trait]
pub trait FfiProgramFormat: Send {
    /// The program's targets and frames.
    fn parse(&self, text: RStr<'_>) -> RResult<FfiProgram, PluginError>;
    /// The text with the listed targets rewritten.
    fn write(
        &self,
        text: RStr<'_>,
        replacements: RSlice<'_, FfiReplacement>,
    ) -> RResult<RString, PluginError>;
    /// The file name extensions it reads.
    fn extensions(&self) -> RResult<RVec<RString>, PluginError>;
    /// The targets' configuration data read on their solutions; each target has its own
    /// result.
    fn configurations(
        &self,
        request: &FfiConfigurationRequest,
    ) -> RResult<RVec<RResult<FfiConfigurationReading, PluginError>>, PluginError>;
}
