//! The component traits a plugin implements, in plain Rust.
//!
//! A plugin author implements one or more of these traits and exports constructors with
//! [`crate::export_plugin!`]; the macro adapts them to the stable ABI. The host sees the same
//! traits on the other side, so a component behaves identically whether it was loaded from a
//! dynamic library or constructed in-process (see [`crate::testing`]).
//!
//! Units: lengths in mm, angles in radians, joint vectors in the model's joint units
//! (rad for revolute, mm for prismatic joints).

use nalgebra::{DMatrix, Isometry3, Point3, UnitQuaternion};

use crate::Result;

/// The kinds of component a plugin can provide.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ComponentKind {
    /// A kinematic model description ([`RobotModel`]).
    RobotModel,
    /// A link to a robot controller ([`RobotController`]).
    RobotController,
    /// An external measuring device ([`MeasurementDevice`]).
    MeasurementDevice,
    /// A least-squares solver ([`Solver`]).
    Solver,
    /// A target compensator ([`Compensator`]).
    Compensator,
    /// A simulator serving a device's or controller's protocol ([`Simulator`]).
    Simulator,
    /// A robot program file format ([`ProgramFormat`]).
    ProgramFormat,
}

impl ComponentKind {
    /// Every kind, in a fixed order.
    pub const ALL: [ComponentKind; 7] = [
        ComponentKind::RobotModel,
        ComponentKind::RobotController,
        ComponentKind::MeasurementDevice,
        ComponentKind::Solver,
        ComponentKind::Compensator,
        ComponentKind::Simulator,
        ComponentKind::ProgramFormat,
    ];

    /// The name used in job files and listings (`robot-model`, `controller`, …).
    pub fn as_str(self) -> &'static str {
        match self {
            ComponentKind::RobotModel => "robot-model",
            ComponentKind::RobotController => "controller",
            ComponentKind::MeasurementDevice => "device",
            ComponentKind::Solver => "solver",
            ComponentKind::Compensator => "compensator",
            ComponentKind::Simulator => "simulator",
            ComponentKind::ProgramFormat => "program-format",
        }
    }
}

impl std::fmt::Display for ComponentKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A kinematic model of a robot, served by a plugin.
pub trait RobotModel: Send {
    /// The model in the robot TOML schema of [`crate::model`] (the text of a
    /// `configs/robots/*.toml` file), from which the host builds its chain.
    fn description(&self) -> Result<String>;
}

/// What a controller says about its own state.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerStatus {
    /// `true` when the last commanded move completed and the robot stands still.
    pub ready: bool,
    /// Controller error codes by name (empty when there are none).
    pub errors: Vec<String>,
}

/// A link to a robot controller.
pub trait RobotController: Send {
    /// The joint values as the controller reports them (rad, or mm for prismatic joints),
    /// in the controller's own convention (the robot model maps them to model joints).
    fn joints(&mut self) -> Result<Vec<f64>>;
    /// The TCP pose the controller computes with its own nominal model (mm), in its base frame.
    fn tcp(&mut self) -> Result<Isometry3<f64>>;
    /// Moves to a joint target (controller convention, rad / mm) and waits until it is reached.
    fn move_joints(&mut self, target: &[f64]) -> Result<()>;
    /// Moves to a Cartesian TCP target (mm) in the controller's base frame and waits.
    fn move_linear(&mut self, target: &Isometry3<f64>) -> Result<()>;
    /// The controller's status.
    fn status(&mut self) -> Result<ControllerStatus>;
}

/// One reading of an external measuring device, in the device's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// Measured TCP position (mm).
    pub position: Point3<f64>,
    /// Measured TCP orientation, where the device measures one.
    pub orientation: Option<UnitQuaternion<f64>>,
    /// The device's stated position uncertainty (mm, one standard deviation or its spec), a
    /// 3-D figure: the RMS length of the error vector, σ/√3 per axis. The host weights the
    /// point's residuals by it.
    pub uncertainty: f64,
    /// The device's stated orientation uncertainty (rad, one standard deviation per axis),
    /// where it measures an orientation and states one.
    pub orientation_sigma: Option<f64>,
}

/// An external device that measures the TCP.
pub trait MeasurementDevice: Send {
    /// Takes one measurement of the TCP as it stands now.
    fn measure(&mut self) -> Result<Measurement>;

    /// As [`MeasurementDevice::measure`], with the position where the TCP is expected (device
    /// frame, mm) when the host can predict it, so a device that must find its target (a
    /// laser tracker's beam) can point there first. `None`: no prediction; the device
    /// searches as it would in `measure`. The default ignores the hint.
    fn measure_near(&mut self, expected: Option<Point3<f64>>) -> Result<Measurement> {
        let _ = expected;
        self.measure()
    }
}

/// Residuals and their Jacobian at one parameter vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Residual vector r(x) (measured minus predicted, mm or weighted units); length m.
    pub residuals: Vec<f64>,
    /// Jacobian ∂r/∂x, m × n.
    pub jacobian: DMatrix<f64>,
}

/// A nonlinear least-squares problem: minimise ½‖r(x)‖².
///
/// The host implements it (the identification problem of Eqs. 4–5); solvers only see this.
pub trait Problem {
    /// Names of the parameters, one per entry of x.
    fn parameter_names(&self) -> Vec<String>;
    /// The starting point x₀.
    fn initial(&self) -> Vec<f64>;
    /// Lower and upper bound per parameter (`f64::NEG_INFINITY`/`f64::INFINITY` when free).
    fn bounds(&self) -> Vec<(f64, f64)>;
    /// Residuals and Jacobian at `x`.
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation>;

    /// Residuals, JᵀJ and Jᵀr at `x`: what a Gauss–Newton-type solver needs, in O(n²) memory
    /// beside the residuals instead of the m × n Jacobian. The default forms them from
    /// [`Problem::evaluate`]; a problem with many rows accumulates them over blocks of rows
    /// instead (see [`crate::solver::NormalEquations::accumulate`]).
    fn normal_equations(&mut self, x: &[f64]) -> Result<crate::solver::NormalEquations> {
        crate::solver::NormalEquations::from_evaluation(&self.evaluate(x)?)
    }
}

/// Why a solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// The relative cost change fell below the tolerance.
    CostChange,
    /// The step size fell below the tolerance.
    StepSize,
    /// The gradient norm fell below the tolerance.
    Gradient,
    /// The iteration limit was reached.
    IterationLimit,
}

impl StopReason {
    /// Short name for reports (`cost-change`, `step-size`, `gradient`, `iteration-limit`).
    pub fn as_str(self) -> &'static str {
        match self {
            StopReason::CostChange => "cost-change",
            StopReason::StepSize => "step-size",
            StopReason::Gradient => "gradient",
            StopReason::IterationLimit => "iteration-limit",
        }
    }
}

/// One iteration as a solver reports it, for observers and reports.
#[derive(Debug, Clone, PartialEq)]
pub struct Iteration {
    /// Iteration number, from 1.
    pub index: usize,
    /// Cost ½‖r‖² after the iteration.
    pub cost: f64,
    /// Damping (μ for LM, trust radius Δ for trust-region solvers).
    pub damping: f64,
    /// Whether the step was accepted.
    pub accepted: bool,
}

/// What a solver found.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The parameter vector at the solution.
    pub x: Vec<f64>,
    /// The cost ½‖r(x)‖² at the solution.
    pub cost: f64,
    /// Number of iterations taken.
    pub iterations: usize,
    /// Why the solver stopped.
    pub stop: StopReason,
    /// Indices of parameters that sit on one of their bounds.
    pub active_bounds: Vec<usize>,
    /// The iterations, in order.
    pub history: Vec<Iteration>,
}

/// A nonlinear least-squares solver.
pub trait Solver: Send {
    /// Solves `problem` from its initial point.
    fn solve(&mut self, problem: &mut dyn Problem) -> Result<Solution>;
}

/// A batch of targets to compensate, with the two models to compensate between.
#[derive(Debug, Clone, PartialEq)]
pub struct CompensationRequest {
    /// The nominal model (the controller's), robot TOML text.
    pub nominal: String,
    /// The calibrated model (the real robot in the measuring frame), robot TOML text.
    pub calibrated: String,
    /// Desired TCP poses in the measuring frame (mm).
    pub targets: Vec<Isometry3<f64>>,
    /// Joint vector to start the inverse kinematics from (model joints, rad / mm).
    pub seed: Vec<f64>,
    /// Where the controller's base frame stands in the measuring frame (measuring ←
    /// controller), when the caller knows it better than the two models' base links do — e.g.
    /// the rigid registration of the nominal model onto the measurements. `None`: the
    /// compensator derives it from the models (B_cal · B_nom⁻¹).
    pub controller_frame: Option<Isometry3<f64>>,
}

/// One compensated target.
#[derive(Debug, Clone, PartialEq)]
pub struct CompensatedTarget {
    /// The pose to send to the controller, in its own base frame (mm).
    pub pose: Isometry3<f64>,
    /// The joints the controller will take for it (nominal IK, model joints, rad / mm).
    pub joints: Vec<f64>,
    /// Position error the calibrated model predicts at those joints (mm).
    pub predicted_residual: f64,
    /// Size of the position correction applied (mm).
    pub correction: f64,
    /// Correction iterations used (1 for the linearised method).
    pub iterations: usize,
}

/// A compensator: new targets so the real robot lands on the desired ones.
pub trait Compensator: Send {
    /// Compensates every target; a target that cannot be compensated gets its own error
    /// and the others are still done.
    fn compensate(
        &mut self,
        request: &CompensationRequest,
    ) -> Result<Vec<Result<CompensatedTarget>>>;
}

/// A simulator of a controller or measuring device, shipped with the plugin of its client: it
/// serves the real wire protocol on an endpoint so the client component runs exactly as it
/// would on a real cell. Dropping it stops it.
pub trait Simulator: Send {
    /// Where a client reaches it: a pseudo-terminal path (`/dev/pts/4`) for a serial device,
    /// `host:port` for a network one. Jobs substitute it for `${simulator.NAME}`.
    fn endpoint(&self) -> Result<String>;
    /// Stops the server and returns the first error it ended with (`Ok` once stopped).
    fn stop(&mut self) -> Result<()>;
}

/// A target of a robot program: its index in [`Program::targets`].
pub type TargetId = usize;

/// A Cartesian target of a robot program, as its file states it.
#[derive(Debug, Clone, PartialEq)]
pub struct ProgramTarget {
    /// Its name in the program (a declared variable), or the instruction it is written in
    /// (`MoveL`) for an inline target.
    pub name: String,
    /// Line of the target's value in the file (1-based).
    pub line: usize,
    /// Column of the target's value in its line (1-based, in characters).
    pub column: usize,
    /// Byte ranges `[start, end)` of the numbers of its pose in the file text, in the order the
    /// file writes them; a writer replaces these bytes and no others.
    pub spans: Vec<(usize, usize)>,
    /// The pose as written (mm; the format's rotation converted), in the frame of its work
    /// object: the TCP of its tool.
    pub pose: Isometry3<f64>,
    /// The configuration data (axis quadrants, status and turn bits, external axes), as written;
    /// kept unchanged. Only its format reads it ([`ProgramFormat::configurations`]).
    pub configuration: String,
    /// The tool the program uses with it, by name, where the program says (`None`: the one
    /// given from outside, e.g. KRL's `$TOOL`).
    pub tool: Option<String>,
    /// The work object (base) the program uses with it, by name, where the program says.
    pub work_object: Option<String>,
}

/// A named frame a program declares: a tool (TCP on the flange) or a work object (in the
/// robot's base frame).
#[derive(Debug, Clone, PartialEq)]
pub struct ProgramFrame {
    /// Its name in the program.
    pub name: String,
    /// The frame (mm): flange ← TCP for a tool, base ← object for a work object.
    pub pose: Isometry3<f64>,
    /// Line of its declaration (1-based); 0 for a frame the controller predefines (the flange,
    /// the robot's base frame) that the program uses without declaring it.
    pub line: usize,
}

/// What a [`ProgramFormat`] reads from a program file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Program {
    /// The Cartesian targets, in file order.
    pub targets: Vec<ProgramTarget>,
    /// The tools the file declares.
    pub tools: Vec<ProgramFrame>,
    /// The work objects the file declares.
    pub work_objects: Vec<ProgramFrame>,
}

/// A program target's configuration data and joint vectors of the nominal model that reach
/// it, for its format to read ([`ProgramFormat::configurations`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TargetSolutions {
    /// The target's configuration data, as [`ProgramFormat::parse`] gave it.
    pub configuration: String,
    /// Nominal inverse-kinematics solutions of the target (model joints, rad / mm).
    pub solutions: Vec<Vec<f64>>,
}

/// Program targets' inverse-kinematics solutions, for their format to say which of them each
/// target's configuration data names.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigurationRequest {
    /// The nominal model (robot TOML text, as [`crate::model`] reads it): the arm whose joints
    /// the solutions are.
    pub nominal: String,
    /// One entry per target.
    pub targets: Vec<TargetSolutions>,
}

/// One solution's configuration as a format reads it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SolutionConfiguration {
    /// Its configuration, in the format's notation (e.g. `[0,-1,0,1]`).
    pub configuration: String,
    /// Whether it is the configuration the target's data names.
    pub matches: bool,
}

/// What a target's configuration data says of its solutions.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ConfigurationReading {
    /// The configuration the data names, in the format's notation; `None` when it names none
    /// on this robot, and any solution will do.
    pub named: Option<String>,
    /// With `named`: one entry per solution of the request, in its order.
    pub solutions: Vec<SolutionConfiguration>,
}

/// A robot program file format (ABB RAPID, KUKA KRL…): reads the Cartesian targets of a
/// program and writes new values into the same text, and reads the targets' configuration
/// data on the robot's joints. The host knows a format only through these methods.
pub trait ProgramFormat: Send {
    /// The file name extensions of its programs, without the dot (`mod`, `dat`; compared
    /// without regard to case): the host picks the format of a program file by them.
    fn extensions(&self) -> Result<Vec<String>>;
    /// The targets and frames of `text`; malformed text is an error naming
    /// `line:column` and what was expected there.
    fn parse(&self, text: &str) -> Result<Program>;
    /// `text` with the pose of each listed target (index into [`Program::targets`] of
    /// [`ProgramFormat::parse`] of the same text; mm, the target's work object frame) written in
    /// the format's numbers. Only the bytes of the listed targets' number spans change.
    fn write(&self, text: &str, replacements: &[(TargetId, Isometry3<f64>)]) -> Result<String>;
    /// For each target of `request`, the configuration its data names and, for each of its
    /// solutions, that solution's configuration and whether it is the one named: the host
    /// compensates a target in a solution the format says its data names. Configuration data
    /// the format cannot interpret is an error of that target, naming what was expected; the
    /// other targets are still read.
    fn configurations(
        &self,
        request: &ConfigurationRequest,
    ) -> Result<Vec<Result<ConfigurationReading>>>;
}
