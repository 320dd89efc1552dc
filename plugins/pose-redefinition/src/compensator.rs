//! [`PoseRedefinition`]: the pose-redefinition compensator of Eq. 7, linearised or iterated.

use nalgebra::Isometry3;

use robcal_sdk::kinematics::Chain;
use robcal_sdk::kinematics::PreparedChain;
use robcal_sdk::kinematics::ik::{IkError, IkOptions, InverseKinematics};
use robcal_sdk::model::RobotModelFile;
use robcal_sdk::{CompensatedTarget, CompensationRequest, Compensator, Error, Result};

use crate::frames::ControllerFrame;
use crate::pose_error::PoseError;
use crate::settings::PoseRedefinitionSettings;

/// Pose-redefinition compensation (Ginani & Motta, Eq. 7).
///
/// For a desired pose P_d (measuring frame) the controller's joints are the nominal IK of P_d
/// (in the controller's frame); the calibrated model predicts where the robot really goes, the
/// error [d φ] of that prediction against P_d (which the nominal model reaches at those joints,
/// to the IK tolerance) is taken in P_d's own frame ([`PoseError`]), and the target sent is
/// P_c = P_d·Tx(−dx)Ty(−dy)Tz(−dz)Rx(−φx)Ry(−φy)Rz(−φz). Joint configuration: the nominal IK
/// follows its start, the previous target's joints (or the request's seed), so a path keeps
/// its configuration.
///
/// With `iterate = true` the correction is repeated: the residual of the calibrated model at the
/// nominal-IK joints of the current P_c against P_d (again in P_d's frame) is turned into an
/// Eq. 7 correction about P_d and carried over to P_c, P_c ← P_d·C·P_d⁻¹·P_c, until position and
/// orientation are within `tolerance_mm` / `tolerance_deg`. Its fixed point is exact (the
/// calibrated model lands on P_d), unlike the one-step method, which is first-order.
///
/// With `correct_orientation = false`, and always for a calibrated model marked
/// `position_only = true` (calibrated from positions alone), φ is set to zero: only the
/// position is corrected, P_c keeps P_d's orientation and the iteration stops on the position
/// tolerance alone.
#[derive(Debug, Clone, Default)]
pub struct PoseRedefinition {
    settings: PoseRedefinitionSettings,
    /// The models of the last request, parsed: a caller sending one target per request (each
    /// with its own seed) sends the same two models every time.
    parsed: Option<Box<ParsedModels>>,
}

/// Two models' TOML texts and what they parse to.
#[derive(Debug, Clone)]
struct ParsedModels {
    nominal_toml: String,
    calibrated_toml: String,
    nominal: RobotModelFile,
    calibrated: RobotModelFile,
}

/// The two models of one request, built once, with the nominal IK and its joint buffers, so
/// that compensating a target allocates nothing but its result.
struct Models {
    nominal: InverseKinematics,
    calibrated: PreparedChain,
    frame: ControllerFrame,
    /// The joints of the last solve, and the next one's.
    joints: Vec<f64>,
    next: Vec<f64>,
}

impl PoseRedefinition {
    /// A compensator with the given settings.
    pub fn new(settings: PoseRedefinitionSettings) -> PoseRedefinition {
        PoseRedefinition {
            settings,
            parsed: None,
        }
    }

    /// A compensator from its settings table (TOML text; see [`PoseRedefinitionSettings`]).
    pub fn from_settings(settings_toml: &str) -> Result<PoseRedefinition> {
        Ok(PoseRedefinition::new(PoseRedefinitionSettings::from_toml(
            settings_toml,
        )?))
    }

    /// The settings in use.
    pub fn settings(&self) -> &PoseRedefinitionSettings {
        &self.settings
    }

    /// Compensates `targets` (desired TCP poses in the measuring frame, mm) between a nominal
    /// chain (the controller's, in its base frame) and a calibrated chain (the real robot in
    /// the measuring frame). `seed`: model joints (rad / mm) for the first IK; empty = zero.
    /// The outer error is for the whole request (models that do not match, a bad seed); each
    /// target has its own result.
    pub fn compensate_chains(
        &self,
        nominal: &Chain,
        calibrated: &Chain,
        targets: &[Isometry3<f64>],
        seed: &[f64],
    ) -> Result<Vec<Result<CompensatedTarget>>> {
        self.compensate_in_frame(nominal, calibrated, None, targets, seed)
    }

    /// [`Self::compensate_chains`] with the measuring ← controller transform given
    /// (`None`: B_cal · B_nom⁻¹ from the models' base links).
    pub fn compensate_in_frame(
        &self,
        nominal: &Chain,
        calibrated: &Chain,
        controller_frame: Option<&Isometry3<f64>>,
        targets: &[Isometry3<f64>],
        seed: &[f64],
    ) -> Result<Vec<Result<CompensatedTarget>>> {
        let mut models = Models::new(nominal, calibrated, controller_frame, &self.ik_options())?;
        let joint_count = nominal.joint_count();
        let seed = if seed.is_empty() {
            vec![0.0; joint_count]
        } else if seed.len() == joint_count && seed.iter().all(|v| v.is_finite()) {
            seed.to_vec()
        } else {
            return Err(Error::Invalid(format!(
                "seed: expected {joint_count} finite joint values (or none), found {seed:?}"
            )));
        };

        // Warm start: consecutive targets are usually close, so the previous solution is a far
        // better IK start than the fixed seed. A failure from the warm start is retried from the
        // seed, so the result never depends on whether the previous target succeeded.
        let mut warm = seed.clone();
        let mut results = Vec::with_capacity(targets.len());
        for desired in targets {
            if !is_finite(desired) {
                results.push(Err(Error::Invalid(format!(
                    "the target is not a finite pose: {desired}"
                ))));
                continue;
            }
            let mut result = self.compensate_target(&mut models, desired, &warm);
            if result.is_err() && warm != seed {
                result = self.compensate_target(&mut models, desired, &seed);
            }
            if let Ok(target) = &result {
                warm.clone_from(&target.joints);
            }
            results.push(result);
        }
        Ok(results)
    }

    fn ik_options(&self) -> IkOptions {
        IkOptions {
            max_iterations: self.settings.ik_max_iterations,
            tolerance_mm: self.settings.ik_tolerance_mm,
            tolerance_rad: self.settings.ik_tolerance_deg.to_radians(),
            position_only: false,
            ..IkOptions::default()
        }
    }

    /// Compensates one desired pose (measuring frame), the nominal IK starting from `seed`.
    fn compensate_target(
        &self,
        models: &mut Models,
        desired: &Isometry3<f64>,
        seed: &[f64],
    ) -> Result<CompensatedTarget> {
        let settings = &self.settings;

        // The joints the controller takes for the uncompensated target, and where the
        // calibrated model says they really put the TCP.
        models.solve(desired, Some(seed), "desired pose")?;
        let mut landed = models.calibrated.forward(&models.joints);
        let mut compensated = *desired;
        let max_iterations = if settings.iterate {
            settings.max_iterations
        } else {
            1
        };
        let tolerance_rad = settings.tolerance_deg.to_radians();
        let mut residual = f64::NAN;
        let mut angle = f64::NAN;
        for iteration in 1..=max_iterations {
            let mut error = PoseError::between(desired, &landed);
            if !settings.correct_orientation {
                error.rotation = [0.0; 3];
            }
            let correction = error.correction();
            compensated = if iteration == 1 {
                // Eq. 7 as written: the correction multiplies P_d on the right.
                desired * correction
            } else {
                // The same correction about P_d, carried over to the current P_c.
                desired * correction * desired.inverse() * compensated
            };
            let correction_mm =
                (compensated.translation.vector - desired.translation.vector).norm();
            models.solve(&compensated, None, "compensated pose")?;
            landed = models.calibrated.forward(&models.joints);
            residual = (landed.translation.vector - desired.translation.vector).norm();
            angle = if settings.correct_orientation {
                landed.rotation.angle_to(&desired.rotation)
            } else {
                0.0
            };
            if !settings.iterate || (residual <= settings.tolerance_mm && angle <= tolerance_rad) {
                // The limit is on the correction the robot is sent, the one reported: an
                // intermediate iterate is never commanded.
                if correction_mm > settings.max_correction_mm {
                    return Err(Error::Invalid(format!(
                        "the correction of {correction_mm:.3} mm exceeds max_correction_mm = {} mm",
                        settings.max_correction_mm
                    )));
                }
                return Ok(CompensatedTarget {
                    pose: models.frame.to_controller(&compensated),
                    joints: models.joints.clone(),
                    predicted_residual: residual,
                    correction: correction_mm,
                    iterations: iteration,
                });
            }
        }
        Err(Error::Numerical(format!(
            "not within tolerance after {max_iterations} iterations: residual {residual:.3e} mm \
             (tolerance {} mm), {:.3e} deg (tolerance {} deg)",
            settings.tolerance_mm,
            angle.to_degrees(),
            settings.tolerance_deg
        )))
    }
}

impl Compensator for PoseRedefinition {
    fn compensate(
        &mut self,
        request: &CompensationRequest,
    ) -> Result<Vec<Result<CompensatedTarget>>> {
        let cached = self.parsed.take().filter(|p| {
            p.nominal_toml == request.nominal && p.calibrated_toml == request.calibrated
        });
        let parsed = match cached {
            Some(parsed) => parsed,
            None => {
                // The source name prefixes the model error: "nominal model:12:3: …".
                let parse = |text: &str, which: &str| {
                    RobotModelFile::from_toml(text, which).map_err(|e| Error::Config(e.to_string()))
                };
                Box::new(ParsedModels {
                    nominal: parse(&request.nominal, "nominal model")?,
                    calibrated: parse(&request.calibrated, "calibrated model")?,
                    nominal_toml: request.nominal.clone(),
                    calibrated_toml: request.calibrated.clone(),
                })
            }
        };
        let result = self.compensate_parsed(&parsed, request);
        self.parsed = Some(parsed);
        result
    }
}

impl PoseRedefinition {
    /// [`Compensator::compensate`] of `request` with its models parsed.
    fn compensate_parsed(
        &self,
        parsed: &ParsedModels,
        request: &CompensationRequest,
    ) -> Result<Vec<Result<CompensatedTarget>>> {
        let (nominal, calibrated) = (&parsed.nominal, &parsed.calibrated);
        // A model calibrated from positions alone says so itself: whoever sends the request,
        // its orientations are not corrected.
        let compensator = if calibrated.position_only() && self.settings.correct_orientation {
            &PoseRedefinition::new(PoseRedefinitionSettings {
                correct_orientation: false,
                ..self.settings.clone()
            })
        } else {
            self
        };
        compensator.compensate_in_frame(
            nominal.chain(),
            calibrated.chain(),
            request.controller_frame.as_ref(),
            &request.targets,
            &request.seed,
        )
    }
}

impl Models {
    fn new(
        nominal: &Chain,
        calibrated: &Chain,
        controller_frame: Option<&Isometry3<f64>>,
        ik: &IkOptions,
    ) -> Result<Models> {
        if nominal.joint_kinds() != calibrated.joint_kinds() {
            return Err(Error::Invalid(format!(
                "the nominal model has joints {:?} but the calibrated model {:?}; they must \
                 describe the same robot",
                nominal.joint_kinds(),
                calibrated.joint_kinds()
            )));
        }
        let n = nominal.joint_count();
        Ok(Models {
            nominal: InverseKinematics::new(nominal, &[], ik),
            calibrated: calibrated.prepare(&[]),
            frame: match controller_frame {
                Some(f) => ControllerFrame::from_transform(*f),
                None => ControllerFrame::new(nominal, calibrated)?,
            },
            joints: vec![0.0; n],
            next: vec![0.0; n],
        })
    }

    /// The nominal IK of `pose` (measuring frame) into `joints`, from `seed` (`None`: from the
    /// last solve's joints).
    fn solve(&mut self, pose: &Isometry3<f64>, seed: Option<&[f64]>, what: &str) -> Result<()> {
        let target = self.frame.to_controller(pose);
        let seed = seed.unwrap_or(&self.joints);
        let solved = self.nominal.solve_into(&target, seed, &mut self.next);
        std::mem::swap(&mut self.joints, &mut self.next);
        solved.map_err(|e| ik_error(what, e))
    }
}

fn ik_error(what: &str, error: IkError) -> Error {
    match error {
        IkError::NoConvergence { .. } => {
            Error::Numerical(format!("nominal IK of the {what}: {error}"))
        }
        _ => Error::Invalid(format!("nominal IK of the {what}: {error}")),
    }
}

fn is_finite(pose: &Isometry3<f64>) -> bool {
    pose.translation.vector.iter().all(|v| v.is_finite())
        && pose.rotation.coords.iter().all(|v| v.is_finite())
}
