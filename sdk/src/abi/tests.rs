//! Round trips of every component kind through the export macro, the `extern "C"` entry points
//! and both adapters, in-process (the dlopen path is tested in `tests/tests/plugins.rs`).

use nalgebra::{DMatrix, Isometry3, Point3, UnitQuaternion, Vector3};

use crate::testing::InProcess;
use crate::{
    CompensatedTarget, CompensationRequest, Compensator, ComponentKind, ConfigurationReading,
    ConfigurationRequest, ControllerStatus, Error, Evaluation, Iteration, Measurement,
    MeasurementDevice, Problem, Program, ProgramFormat, ProgramFrame, ProgramTarget, Result,
    RobotController, RobotModel, Simulator, Solution, SolutionConfiguration, Solver, StopReason,
    TargetId, TargetSolutions,
};

struct Tracker {
    offset: f64,
}
impl Tracker {
    fn from_settings(settings: &str) -> Result<Self> {
        let table: toml::Table =
            toml::from_str(settings).map_err(|e| Error::Config(format!("settings: {e}")))?;
        let offset = table
            .get("offset")
            .and_then(toml::Value::as_float)
            .ok_or_else(|| Error::Config("settings: `offset` (mm, a float) is missing".into()))?;
        Ok(Tracker { offset })
    }
}
impl MeasurementDevice for Tracker {
    fn measure(&mut self) -> Result<Measurement> {
        Ok(Measurement {
            position: Point3::new(self.offset, 2.0, 3.0),
            orientation: Some(UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3)),
            uncertainty: 0.087,
            orientation_sigma: Some(1e-4),
        })
    }
    /// Measures where it is told to, shifted by the offset in x.
    fn measure_near(&mut self, expected: Option<Point3<f64>>) -> Result<Measurement> {
        let mut m = self.measure()?;
        if let Some(p) = expected {
            m.position = p + Vector3::x() * self.offset;
        }
        Ok(m)
    }
}

struct Broken;
impl MeasurementDevice for Broken {
    fn measure(&mut self) -> Result<Measurement> {
        panic!("laser lost the target")
    }
}

struct PanicsOnDrop;
impl MeasurementDevice for PanicsOnDrop {
    fn measure(&mut self) -> Result<Measurement> {
        Err(Error::Device("no target".into()))
    }
}
impl Drop for PanicsOnDrop {
    fn drop(&mut self) {
        panic!("dropping the device panicked");
    }
}

struct Controller {
    joints: Vec<f64>,
}
impl RobotController for Controller {
    fn joints(&mut self) -> Result<Vec<f64>> {
        Ok(self.joints.clone())
    }
    fn tcp(&mut self) -> Result<Isometry3<f64>> {
        Ok(Isometry3::new(
            Vector3::new(950.0, 0.0, 1585.0),
            Vector3::new(0.0, 0.5, 0.0),
        ))
    }
    fn move_joints(&mut self, target: &[f64]) -> Result<()> {
        if target.len() != 6 {
            return Err(Error::Invalid(format!(
                "expected 6 joints, got {}",
                target.len()
            )));
        }
        self.joints = target.to_vec();
        Ok(())
    }
    fn move_linear(&mut self, target: &Isometry3<f64>) -> Result<()> {
        self.joints = vec![target.translation.x; 6];
        Ok(())
    }
    fn status(&mut self) -> Result<ControllerStatus> {
        Ok(ControllerStatus {
            ready: true,
            errors: vec!["E42".into()],
        })
    }
}

struct Model;
impl RobotModel for Model {
    fn description(&self) -> Result<String> {
        Ok("name = \"test\"\n".into())
    }
}

/// Gauss–Newton on a problem that must be linear: one step from x₀.
struct OneStep;
impl Solver for OneStep {
    fn solve(&mut self, problem: &mut dyn Problem) -> Result<Solution> {
        let x0 = problem.initial();
        assert_eq!(problem.parameter_names().len(), x0.len());
        assert_eq!(problem.bounds().len(), x0.len());
        let Evaluation {
            residuals,
            jacobian,
        } = problem.evaluate(&x0)?;
        let r = nalgebra::DVector::from_vec(residuals);
        let step = (jacobian.transpose() * &jacobian)
            .lu()
            .solve(&(jacobian.transpose() * -r))
            .ok_or_else(|| Error::Numerical("singular normal equations".into()))?;
        let x: Vec<f64> = x0.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
        let after = problem.evaluate(&x)?;
        let cost = 0.5 * after.residuals.iter().map(|r| r * r).sum::<f64>();
        Ok(Solution {
            x,
            cost,
            iterations: 1,
            stop: StopReason::StepSize,
            active_bounds: vec![1],
            history: vec![Iteration {
                index: 1,
                cost,
                damping: 0.0,
                accepted: true,
            }],
        })
    }
}

struct Shift;
impl Compensator for Shift {
    fn compensate(
        &mut self,
        request: &CompensationRequest,
    ) -> Result<Vec<Result<CompensatedTarget>>> {
        Ok(request
            .targets
            .iter()
            .map(|t| {
                if t.translation.x < 0.0 {
                    return Err(Error::Invalid("target behind the robot".into()));
                }
                Ok(CompensatedTarget {
                    pose: Isometry3::from_parts(
                        (t.translation.vector + Vector3::new(0.5, 0.0, 0.0)).into(),
                        t.rotation,
                    ),
                    joints: request.seed.clone(),
                    predicted_residual: 0.01,
                    correction: 0.5,
                    iterations: 1,
                })
            })
            .collect())
    }
}

/// A simulator whose server "ended" with an error, reported once by `stop`; dropping it
/// records that it was stopped.
struct Echo {
    endpoint: String,
    failure: Option<Error>,
}
impl Simulator for Echo {
    fn endpoint(&self) -> Result<String> {
        Ok(self.endpoint.clone())
    }
    fn stop(&mut self) -> Result<()> {
        self.failure.take().map_or(Ok(()), Err)
    }
}

/// A format of one number per line, each line a target at x = the number (mm). Its
/// configuration data `+` or `-` names the sign of the first joint; `?` panics, and anything
/// else is refused.
struct Lines;
impl ProgramFormat for Lines {
    fn extensions(&self) -> Result<Vec<String>> {
        Ok(vec!["lines".into(), "LN".into()])
    }
    fn configurations(
        &self,
        request: &ConfigurationRequest,
    ) -> Result<Vec<Result<ConfigurationReading>>> {
        let sign = |q: &[f64]| if q[0] < 0.0 { "-" } else { "+" };
        Ok(request
            .targets
            .iter()
            .map(|t| match t.configuration.as_str() {
                "?" => panic!("no reading `?`"),
                "" => Ok(ConfigurationReading::default()),
                c @ ("+" | "-") => Ok(ConfigurationReading {
                    named: Some(c.to_owned()),
                    solutions: t
                        .solutions
                        .iter()
                        .map(|q| SolutionConfiguration {
                            configuration: sign(q).to_owned(),
                            matches: sign(q) == c,
                        })
                        .collect(),
                }),
                other => Err(Error::Invalid(format!("`{other}`: expected + or -"))),
            })
            .collect())
    }
    fn parse(&self, text: &str) -> Result<Program> {
        let mut targets = Vec::new();
        let mut start = 0;
        for (i, line) in text.split_inclusive('\n').enumerate() {
            let number = line.trim_end();
            let x: f64 = number
                .parse()
                .map_err(|_| Error::Invalid(format!("{}:1: expected a number", i + 1)))?;
            targets.push(ProgramTarget {
                name: format!("p{}", i + 1),
                line: i + 1,
                column: 1,
                spans: vec![(start, start + number.len())],
                pose: Isometry3::translation(x, 0.0, 0.0),
                configuration: "cf".into(),
                tool: (i == 0).then(|| "tool0".into()),
                work_object: None,
            });
            start += line.len();
        }
        Ok(Program {
            targets,
            tools: vec![ProgramFrame {
                name: "tool0".into(),
                pose: Isometry3::translation(0.0, 0.0, 100.0),
                line: 1,
            }],
            work_objects: Vec::new(),
        })
    }
    fn write(&self, text: &str, replacements: &[(TargetId, Isometry3<f64>)]) -> Result<String> {
        let program = self.parse(text)?;
        let mut out = text.to_owned();
        for (id, pose) in replacements.iter().rev() {
            let (a, b) = program.targets[*id].spans[0];
            out.replace_range(a..b, &pose.translation.vector.x.to_string());
        }
        Ok(out)
    }
}

crate::export_plugin! {
    name: "abi-selftest",
    device "tracker": "Tracker with a settable offset" => Tracker::from_settings,
    device "broken": "Panics on measure" => |_: &str| Ok(Broken),
    device "panics-on-create": "Panics in its constructor" => |_: &str| -> Result<Broken> { panic!("no settings for you") },
    device "panics-on-drop": "Panics when dropped" => |_: &str| Ok(PanicsOnDrop),
    controller "ctl": "In-memory controller" => |_: &str| Ok(Controller { joints: vec![0.0; 6] }),
    robot_model "model": "Fixed description" => |_: &str| Ok(Model),
    solver "one-step": "One Gauss–Newton step" => |_: &str| Ok(OneStep),
    compensator "shift": "Moves targets 0.5 mm in x" => |_: &str| Ok(Shift),
    simulator "echo": "Serves nothing, on the endpoint its settings name" => |s: &str| Ok(Echo {
        endpoint: s.trim().to_owned(),
        failure: Some(Error::Device("the line went dead".into())),
    }),
    program_format "lines": "One number per line" => |_: &str| Ok(Lines),
}

fn expect_err<T>(result: Result<T>) -> Error {
    match result {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

#[test]
fn the_export_macro_uses_abi_stables_symbol_name() {
    // export_plugin! spells the mangled name out because macro_rules cannot build an
    // identifier from a constant; this keeps the two in step.
    assert_eq!(
        super::__private::ROOT_MODULE_LOADER_NAME,
        "_1as_0lib_1header_0root_bmodule_bloader"
    );
}

fn plugin() -> InProcess<RobcalPlugin> {
    InProcess::<RobcalPlugin>::new().unwrap()
}

#[test]
fn manifest_lists_name_versions_and_components() {
    let plugin = plugin();
    let m = plugin.manifest();
    assert_eq!(m.library, "abi-selftest");
    assert_eq!(m.version, env!("CARGO_PKG_VERSION"));
    assert_eq!(m.sdk_version, crate::SDK_VERSION);
    let names: Vec<(ComponentKind, &str)> = m
        .components
        .iter()
        .map(|c| (c.kind, c.name.as_str()))
        .collect();
    assert_eq!(names.len(), 10);
    assert!(names.contains(&(ComponentKind::Simulator, "echo")));
    assert!(names.contains(&(ComponentKind::Solver, "one-step")));
    assert_eq!(
        m.components[0].description,
        "Tracker with a settable offset"
    );
}

#[test]
fn device_round_trips_position_orientation_and_uncertainty() {
    let mut device = plugin()
        .create::<dyn MeasurementDevice>("tracker", "offset = 1.25")
        .unwrap();
    let m = device.measure().unwrap();
    let direct = Tracker { offset: 1.25 }.measure().unwrap();
    assert_eq!(m.position, direct.position);
    assert_eq!(m.uncertainty, 0.087);
    assert_eq!(m.orientation_sigma, Some(1e-4));
    assert!(
        m.orientation
            .unwrap()
            .angle_to(&direct.orientation.unwrap())
            < 1e-12
    );
}

#[test]
fn measure_near_carries_the_expected_position_both_ways() {
    let mut device = plugin()
        .create::<dyn MeasurementDevice>("tracker", "offset = 1.25")
        .unwrap();
    let near = device
        .measure_near(Some(Point3::new(100.0, -50.0, 7.5)))
        .unwrap();
    assert_eq!(near.position, Point3::new(101.25, -50.0, 7.5));
    let searched = device.measure_near(None).unwrap();
    assert_eq!(searched.position, Point3::new(1.25, 2.0, 3.0));
    // A device without its own measure_near falls back to measure, across the ABI too.
    let mut broken = plugin()
        .create::<dyn MeasurementDevice>("broken", "")
        .unwrap();
    let message = expect_err(broken.measure_near(Some(Point3::origin()))).to_string();
    assert!(message.contains("`measure_near`"), "{message}");
    assert!(message.contains("laser lost the target"), "{message}");
}

#[test]
fn rejected_settings_keep_the_plugins_message() {
    let err = expect_err(plugin().create::<dyn MeasurementDevice>("tracker", "offset = \"far\""));
    assert_eq!(
        err,
        Error::Config("settings: `offset` (mm, a float) is missing".into())
    );
    let err = expect_err(plugin().create::<dyn MeasurementDevice>("tracker", "offset = ["));
    assert!(
        matches!(&err, Error::Config(m) if m.starts_with("settings: ")),
        "{err}"
    );
}

#[test]
fn unknown_component_names_what_the_library_offers() {
    let err = expect_err(plugin().create::<dyn MeasurementDevice>("nope", "")).to_string();
    assert!(err.contains("no device named `nope`"), "{err}");
    assert!(err.contains("device `tracker`"), "{err}");
}

#[test]
fn panics_become_errors_naming_component_and_method() {
    let plugin = plugin();
    let mut device = plugin
        .create::<dyn MeasurementDevice>("broken", "")
        .unwrap();
    let err = device.measure().unwrap_err();
    let Error::Panic(message) = &err else {
        panic!("expected a panic error, got {err:?}")
    };
    assert!(message.contains("device `broken`"), "{message}");
    assert!(message.contains("abi-selftest"), "{message}");
    assert!(message.contains("`measure`"), "{message}");
    assert!(message.contains("laser lost the target"), "{message}");
    // The component and the library stay usable.
    assert!(device.measure().is_err());
    assert!(
        plugin
            .create::<dyn MeasurementDevice>("tracker", "offset = 0.0")
            .unwrap()
            .measure()
            .is_ok()
    );

    let err = expect_err(plugin.create::<dyn MeasurementDevice>("panics-on-create", ""));
    assert!(
        matches!(&err, Error::Panic(m) if m.contains("`create`") && m.contains("no settings for you")),
        "{err:?}"
    );
}

#[test]
fn controller_round_trips_every_method() {
    let mut ctl = plugin().create::<dyn RobotController>("ctl", "").unwrap();
    ctl.move_joints(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
    assert_eq!(ctl.joints().unwrap(), vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    let err = ctl.move_joints(&[1.0]).unwrap_err();
    assert_eq!(err, Error::Invalid("expected 6 joints, got 1".into()));
    let tcp = ctl.tcp().unwrap();
    assert!((tcp.translation.vector - Vector3::new(950.0, 0.0, 1585.0)).norm() < 1e-12);
    assert!((tcp.rotation.angle() - 0.5).abs() < 1e-12);
    ctl.move_linear(&Isometry3::translation(7.0, 0.0, 0.0))
        .unwrap();
    assert_eq!(ctl.joints().unwrap(), vec![7.0; 6]);
    assert_eq!(
        ctl.status().unwrap(),
        ControllerStatus {
            ready: true,
            errors: vec!["E42".into()]
        }
    );
}

#[test]
fn robot_model_round_trips_its_description() {
    let model = plugin().create::<dyn RobotModel>("model", "").unwrap();
    assert_eq!(model.description().unwrap(), "name = \"test\"\n");
}

/// r(x) = A x − b with a known solution.
struct Linear {
    evaluations: usize,
    panic_on_evaluate: bool,
}
impl Problem for Linear {
    fn parameter_names(&self) -> Vec<String> {
        vec!["B.Tx".into(), "1.Tz".into()]
    }
    fn initial(&self) -> Vec<f64> {
        vec![0.0, 0.0]
    }
    fn bounds(&self) -> Vec<(f64, f64)> {
        vec![(f64::NEG_INFINITY, f64::INFINITY), (-1.0, 1.0)]
    }
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation> {
        if self.panic_on_evaluate {
            panic!("host model exploded");
        }
        self.evaluations += 1;
        let a = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 2.0, 1.0, 1.0]);
        let b = nalgebra::DVector::from_vec(vec![1.0, 4.0, 3.0]);
        let r = &a * nalgebra::DVector::from_column_slice(x) - b;
        Ok(Evaluation {
            residuals: r.as_slice().to_vec(),
            jacobian: a,
        })
    }
}

#[test]
fn solver_gets_the_hosts_problem_and_returns_the_solution() {
    let mut solver = plugin().create::<dyn Solver>("one-step", "").unwrap();
    let mut problem = Linear {
        evaluations: 0,
        panic_on_evaluate: false,
    };
    let solution = solver.solve(&mut problem).unwrap();
    assert_eq!(problem.evaluations, 2);
    assert!((solution.x[0] - 1.0).abs() < 1e-12 && (solution.x[1] - 2.0).abs() < 1e-12);
    assert!(solution.cost < 1e-20);
    assert_eq!(solution.stop, StopReason::StepSize);
    assert_eq!(solution.active_bounds, vec![1]);
    assert_eq!(solution.history.len(), 1);
}

#[test]
fn a_panicking_host_problem_becomes_an_error_in_the_solver() {
    let mut solver = plugin().create::<dyn Solver>("one-step", "").unwrap();
    let mut problem = Linear {
        evaluations: 0,
        panic_on_evaluate: true,
    };
    let err = solver.solve(&mut problem).unwrap_err();
    assert!(
        matches!(&err, Error::Panic(m) if m.contains("host model exploded") && m.contains("evaluate")),
        "{err:?}"
    );
}

#[test]
fn compensator_takes_the_batch_and_keeps_per_target_errors() {
    let mut compensator = plugin().create::<dyn Compensator>("shift", "").unwrap();
    let request = CompensationRequest {
        nominal: "a".into(),
        calibrated: "b".into(),
        targets: vec![
            Isometry3::translation(100.0, 0.0, 0.0),
            Isometry3::translation(-5.0, 0.0, 0.0),
        ],
        seed: vec![0.1; 6],
        controller_frame: None,
    };
    let out = compensator.compensate(&request).unwrap();
    assert_eq!(out.len(), 2);
    let first = out[0].as_ref().unwrap();
    assert!((first.pose.translation.x - 100.5).abs() < 1e-12);
    assert_eq!(first.joints, vec![0.1; 6]);
    assert_eq!(
        out[1],
        Err(Error::Invalid("target behind the robot".into()))
    );
}

#[test]
fn a_panic_while_dropping_a_component_does_not_abort() {
    let device = plugin()
        .create::<dyn MeasurementDevice>("panics-on-drop", "")
        .unwrap();
    drop(device);
    // Reaching this line is the test: an unwinding panic in the `extern "C"` destructor
    // would have aborted the test process.
}

#[test]
fn simulator_reports_its_endpoint_and_the_error_its_server_ended_with() {
    let mut sim = plugin()
        .create::<dyn Simulator>("echo", "localhost:5020")
        .unwrap();
    assert_eq!(sim.endpoint().unwrap(), "localhost:5020");
    assert_eq!(sim.stop(), Err(Error::Device("the line went dead".into())));
    assert_eq!(sim.stop(), Ok(()));
}

#[test]
fn a_component_of_the_wrong_kind_is_an_error_naming_both_kinds() {
    let plugin = plugin();
    let component = plugin
        .create_component(ComponentKind::Simulator, "echo", "pty")
        .unwrap();
    assert_eq!(component.kind(), ComponentKind::Simulator);
    let err = expect_err(component.into_kind::<dyn MeasurementDevice>());
    assert_eq!(
        err,
        Error::Invalid("expected a device, got a simulator".into())
    );
    // Asking for a kind the name does not have is refused by the library.
    let err = expect_err(plugin.create::<dyn Simulator>("tracker", "")).to_string();
    assert!(err.contains("has no simulator named `tracker`"), "{err}");
}

#[test]
fn program_format_parses_and_writes_across_the_abi() {
    let format = plugin().create::<dyn ProgramFormat>("lines", "").unwrap();
    let program = format.parse("12.5\n-3\n").unwrap();
    assert_eq!(program, Lines.parse("12.5\n-3\n").unwrap());
    assert_eq!(program.targets[1].spans, vec![(5, 7)]);
    assert_eq!(program.targets[0].tool.as_deref(), Some("tool0"));
    assert_eq!(program.tools[0].pose.translation.vector.z, 100.0);
    let text = format
        .write("12.5\n-3\n", &[(1, Isometry3::translation(7.25, 0.0, 0.0))])
        .unwrap();
    assert_eq!(text, "12.5\n7.25\n");
    let err = format.parse("x\n").unwrap_err().to_string();
    assert!(err.contains("1:1: expected a number"), "{err}");
}

#[test]
fn program_format_reads_configurations_and_extensions_across_the_abi() {
    let format = plugin().create::<dyn ProgramFormat>("lines", "").unwrap();
    assert_eq!(format.extensions().unwrap(), ["lines", "LN"]);
    let target = |configuration: &str| TargetSolutions {
        configuration: configuration.into(),
        solutions: vec![vec![0.5, 1.0], vec![-0.5, 1.0]],
    };
    let request = ConfigurationRequest {
        nominal: "robot TOML".into(),
        targets: vec![target("-"), target(""), target("x")],
    };
    let readings = format.configurations(&request).unwrap();
    assert_eq!(readings, Lines.configurations(&request).unwrap());
    let minus = readings[0].as_ref().unwrap();
    assert_eq!(minus.named.as_deref(), Some("-"));
    let matches: Vec<bool> = minus.solutions.iter().map(|s| s.matches).collect();
    assert_eq!(matches, [false, true]);
    assert_eq!(minus.solutions[0].configuration, "+");
    assert_eq!(readings[1], Ok(ConfigurationReading::default()));
    let err = readings[2].clone().unwrap_err().to_string();
    assert!(err.contains("`x`: expected + or -"), "{err}");

    // A panic in the format is an error naming it and the method.
    let request = ConfigurationRequest {
        nominal: String::new(),
        targets: vec![target("?")],
    };
    let err = expect_err(format.configurations(&request));
    let Error::Panic(message) = &err else {
        panic!("expected a panic error, got {err:?}")
    };
    assert!(message.contains("program-format `lines`"), "{message}");
    assert!(
        message.contains("`configurations` panicked: no reading `?`"),
        "{message}"
    );
}
