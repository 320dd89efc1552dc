//! The JSON report of a run (`report.json`) and the per-region table (Fig. 10 as text).
//! Every field is documented in the README; units are mm and deg.

pub mod plan;

use serde::Serialize;
use sha2::{Digest, Sha256};

use crate::identification::{
    Calibration, ControllerParameter, Correlation, CorrelationMatrix, DroppedParameter, ErrorStats,
    Loss, Observation, Outlier, ParameterResult, Selection,
};
use crate::job::Job;
use robcal_sdk::kinematics::identifiability::Identifiability;
use robcal_sdk::model::RobotModelFile;

/// Everything a run found.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// What was run.
    pub job: JobInfo,
    /// Per calibration region: calibrated on its points, evaluated on its held-out points.
    pub regions: Vec<RegionResult>,
    /// The calibration over all regions' calibration points (the written `calibrated.toml`).
    pub calibration: CalibrationSummary,
    /// Validation targets per region, uncompensated and compensated.
    pub validation: Vec<ValidationResult>,
    /// The controller's own model, when the job asked for it.
    pub controller_model: Option<ControllerModelResult>,
    /// ISO 9283 pose accuracy and repeatability, when the job has `[iso9283]`.
    pub iso9283: Option<crate::iso9283::Iso9283Report>,
    /// The plan: orientation design per region and every planned point.
    pub plan: plan::PlanReport,
}

/// The controller-model step's result (Table 2).
#[derive(Debug, Clone, Serialize)]
pub struct ControllerModelResult {
    /// Per parameter: value, standard error, significant or numerical noise.
    pub parameters: Vec<ControllerParameter>,
    /// Residual σ̂ of the fit (mm).
    pub sigma: f64,
    /// The updated nominal model's file name, beside the report (to use as the robot model
    /// when a parameter is significant).
    pub model_file: String,
}

/// The job and its inputs.
#[derive(Debug, Clone, Serialize)]
pub struct JobInfo {
    /// The job's name.
    pub name: String,
    /// The job file.
    pub file: String,
    /// SHA-256 of the job file, hex.
    pub file_sha256: String,
    /// The robot model's name.
    pub robot: String,
    /// Component names: robot model, controller, device, solver, compensator.
    pub components: Vec<ComponentInfo>,
    /// The planner's seed.
    pub seed: u64,
    /// When the report was written (RFC 3339, UTC).
    pub date: String,
    /// robcal's version.
    pub robcal_version: String,
}

/// One component of the job.
#[derive(Debug, Clone, Serialize)]
pub struct ComponentInfo {
    /// `robot-model`, `controller`, `device`, `solver` or `compensator`.
    pub kind: String,
    /// The component's name.
    pub name: String,
    /// The plugin library it comes from (name, version, SDK version), when known.
    pub library: Option<crate::components::Provenance>,
}

impl JobInfo {
    /// Describes `job` run with `model`, its components' libraries taken from `components`.
    pub fn new(
        job: &Job,
        model: &RobotModelFile,
        components: &dyn crate::components::ComponentSource,
    ) -> anyhow::Result<Self> {
        use robcal_sdk::ComponentKind as K;
        let bytes = std::fs::read(&job.path).unwrap_or_default();
        let mut parts = vec![
            (K::RobotModel, &job.robot.plugin),
            (K::RobotController, &job.controller.plugin),
            (K::MeasurementDevice, &job.device.plugin),
            (K::Solver, &job.solver.plugin),
        ];
        if let Some(c) = &job.compensator {
            parts.push((K::Compensator, &c.plugin));
        }
        let components = parts
            .into_iter()
            .map(|(kind, name)| ComponentInfo {
                kind: kind.as_str().to_string(),
                name: name.clone(),
                library: components.provenance(kind, name),
            })
            .collect();
        Ok(JobInfo {
            name: job.job.name.clone(),
            file: job.path.display().to_string(),
            file_sha256: sha256_hex(&bytes),
            robot: model.name().to_string(),
            components,
            seed: job.job.seed,
            date: humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string(),
            robcal_version: env!("CARGO_PKG_VERSION").to_string(),
        })
    }
}

/// SHA-256 of bytes, lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    format!("{:x}", Sha256::digest(bytes))
}

/// One region's result (a bar pair of Fig. 10).
#[derive(Debug, Clone, Serialize)]
pub struct RegionResult {
    /// Region (volume) name.
    pub name: String,
    /// Cube side (mm).
    pub side_mm: f64,
    /// Points the region was calibrated on.
    pub calibration_points: usize,
    /// Held-out points it was evaluated on.
    pub evaluation_points: usize,
    /// Eq. 8 before calibration: nominal model with the base registered, on the held-out
    /// points inside the cube at the plan's spread of orientations.
    pub before: ErrorStats,
    /// Eq. 8 after calibration, on the same points.
    pub after: ErrorStats,
    /// Eq. 8 on held-out points inside the cube at the nominal (calibration) orientation.
    pub at_orientation: Option<HeldOutResult>,
    /// Eq. 8 on held-out points inside the cube at random orientations within the spread
    /// (the points of `before` / `after`).
    pub across_orientations: Option<HeldOutResult>,
    /// Eq. 8 on held-out points outside the cube, at random orientations within the spread.
    pub outside: Option<HeldOutResult>,
    /// Solver iterations.
    pub iterations: usize,
    /// Why the solver stopped.
    pub stop: String,
    /// Numerical rank of the region's identification Jacobian.
    pub rank: usize,
    /// Per evaluation point, |M − P| before calibration (mm), in `points` order.
    pub before_errors_mm: Vec<f64>,
    /// Per evaluation point, |M − P| after calibration (mm), in `points` order.
    pub after_errors_mm: Vec<f64>,
    /// Per evaluation point: measured position and error vectors, before and after.
    pub points: Vec<PointError>,
    /// The held-out gate of the region's calibration (see `CalibrationSummary::gate`).
    pub gate: Option<crate::identification::Gate>,
}

/// Eq. 8 on one held-out set of a region, before and after calibration (mm).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HeldOutResult {
    /// Points in the set.
    pub points: usize,
    /// Nominal model with the base registered.
    pub before: ErrorStats,
    /// The region's calibrated model.
    pub after: ErrorStats,
}

/// One evaluation point: where it was measured and its error vectors ΔP = M − P (Eq. 4)
/// before and after calibration, all in the measuring frame (mm).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PointError {
    /// Measured TCP position M (mm, measuring frame).
    pub measured_mm: [f64; 3],
    /// M − P for the reference model (nominal, base registered) (mm).
    pub before_mm: [f64; 3],
    /// M − P for the calibrated model (mm).
    pub after_mm: [f64; 3],
}

impl PointError {
    /// The error vectors of `observations` for `chain` at δ `before` and δ `after`.
    pub fn of(
        chain: &robcal_sdk::kinematics::Chain,
        before: &[f64],
        after: &[f64],
        observations: &[Observation],
    ) -> Vec<PointError> {
        let error = |delta: &[f64], o: &Observation| -> [f64; 3] {
            (o.position.coords - chain.forward(&o.joints, delta).translation.vector).into()
        };
        observations
            .iter()
            .map(|o| PointError {
                measured_mm: o.position.coords.into(),
                before_mm: error(before, o),
                after_mm: error(after, o),
            })
            .collect()
    }
}

/// The overall calibration.
#[derive(Debug, Clone, Serialize)]
pub struct CalibrationSummary {
    /// Per parameter: nominal, δ, standard error, identifiable, at a bound.
    pub parameters: Vec<ParameterResult>,
    /// Solver iterations.
    pub iterations: usize,
    /// Final cost ½‖r‖² (mm²).
    pub final_cost: f64,
    /// Why the solver stopped.
    pub stop: String,
    /// Whether every solve converged (false only when an unconverged fit was accepted).
    pub converged: bool,
    /// Residual standard deviation σ̂ (mm).
    pub sigma: f64,
    /// Measurement σ per axis the residuals were scaled to (mm).
    pub scale_mm: f64,
    /// Whether `scale_mm` was estimated from the data (median point residual).
    pub scale_estimated: bool,
    /// The median σ per axis the points state (mm, `sx,sy,sz` or the device's stated
    /// uncertainty), which weights their rows against each other; `null` when none does.
    pub stated_sigma_mm: Option<f64>,
    /// The loss (`squared` or `huber` with its threshold k on the standardised residual).
    pub loss: Loss,
    /// Reweighting rounds.
    pub rounds: usize,
    /// The selection rule's settings (`min_singular_ratio`, `max_prior_ratio`, `folds`).
    pub selection: Selection,
    /// The cross-validation that decided the parameters without a prior; `null` when it did
    /// not run (a named set, `folds = 0`).
    pub cross_validation: Option<crate::identification::CrossValidation>,
    /// The candidate sets compared by held-out error (`--select cv`); `null` otherwise.
    pub candidates: Option<crate::identification::CandidateComparison>,
    /// Parameters not fitted and the criterion each failed.
    pub dropped: Vec<DroppedParameter>,
    /// Points with a standardised residual above the outlier threshold.
    pub outliers: Vec<Outlier>,
    /// Fitted parameter pairs with |ρ| ≥ 0.9, largest first.
    pub correlations: Vec<Correlation>,
    /// The full posterior correlation matrix of the fitted parameters (names + ρ).
    pub correlation_matrix: CorrelationMatrix,
    /// Eq. 8 on the calibration points, reference model (base registered).
    pub fit_before: ErrorStats,
    /// Eq. 8 on the calibration points, calibrated model.
    pub fit_after: ErrorStats,
    /// Rank, condition number, observability indices, groups that cannot be told apart.
    pub identifiability: Identifiability,
    /// The held-out gate on the compliance class: classes tried, kept or dropped, and the
    /// held-out figures that decided; `null` when no compliance was identified.
    pub gate: Option<crate::identification::Gate>,
}

impl From<&Calibration> for CalibrationSummary {
    fn from(c: &Calibration) -> Self {
        CalibrationSummary {
            parameters: c.parameters.clone(),
            iterations: c.solution.iterations,
            final_cost: c.solution.cost,
            stop: c.solution.stop.as_str().to_string(),
            converged: c.converged,
            sigma: c.sigma,
            scale_mm: c.scale,
            scale_estimated: c.scale_estimated,
            stated_sigma_mm: c.stated_sigma,
            loss: c.loss,
            rounds: c.rounds,
            selection: c.selection,
            cross_validation: c.cross_validation.clone(),
            candidates: c.candidates.clone(),
            dropped: c.dropped.clone(),
            outliers: c.outliers.clone(),
            correlations: c.correlations.clone(),
            correlation_matrix: c.correlation_matrix.clone(),
            fit_before: c.before,
            fit_after: c.after,
            identifiability: c.identifiability.clone(),
            gate: c.gate.clone(),
        }
    }
}

/// Validation of one region: where the robot lands for targets sent uncompensated and
/// compensated (measured distance to the target, mm).
#[derive(Debug, Clone, Serialize)]
pub struct ValidationResult {
    /// Region name.
    pub region: String,
    /// Number of targets.
    pub targets: usize,
    /// Targets sent as they are (nominal IK).
    pub uncompensated: ErrorStats,
    /// Targets compensated by the linearised method.
    pub compensated: ErrorStats,
    /// Targets compensated by the iterated method, when run.
    pub iterated: Option<ErrorStats>,
    /// Position error the calibrated model predicts for the linearised compensation (mm).
    pub compensated_predicted: ErrorStats,
    /// Position error the calibrated model predicts for the iterated compensation (mm).
    pub iterated_predicted: Option<ErrorStats>,
}

/// A parameter value for a table: `decimals` places in mm or deg, three significant digits in
/// scientific notation for a compliance (rad/(N·m), values around 1e-7).
pub fn parameter_value(v: f64, unit: &str, decimals: usize) -> String {
    if unit == crate::identification::result::COMPLIANCE_UNIT {
        format!("{v:.2e}")
    } else {
        format!("{v:.decimals$}")
    }
}

impl CalibrationSummary {
    /// The parameter table as text: name, nominal, δ, standard error, prior σ, how much the
    /// data informed δ, flags.
    pub fn parameter_table(&self) -> String {
        let mut out = format!(
            "{:<10} {:>5} {:>12} {:>12} {:>12} {:>9} {:>8}  {}\n",
            "parameter", "unit", "nominal", "delta", "std error", "prior σ", "informed", "notes"
        );
        for p in &self.parameters {
            let mut notes = Vec::new();
            if !p.identifiable {
                notes.push("not fitted");
            }
            if p.weak {
                notes.push("weak");
            }
            if p.at_bound {
                notes.push("at bound");
            }
            out.push_str(&format!(
                "{:<10} {:>5} {:>12} {:>12} {:>12} {:>9} {:>8}  {}\n",
                p.name,
                p.unit,
                parameter_value(p.nominal, &p.unit, 4),
                parameter_value(p.delta, &p.unit, 5),
                p.std_error
                    .map_or("-".to_string(), |e| parameter_value(e, &p.unit, 5)),
                p.prior
                    .map_or("-".to_string(), |e| parameter_value(e, &p.unit, 4)),
                p.data_informed
                    .map_or("-".to_string(), |f| format!("{:.0} %", 100.0 * f)),
                notes.join(", ")
            ));
        }
        out
    }

    /// What a person should know beyond the table: the selection criterion and what it
    /// dropped, outlying points, strongly correlated pairs, an unconverged fit.
    pub fn diagnostics(&self) -> String {
        let mut out = String::new();
        if !self.converged {
            out.push_str(&format!(
                "WARNING: the fit did NOT converge (stopped on {}, cost {:e} mm²); accepted with --accept-unconverged\n",
                self.stop, self.final_cost
            ));
        }
        out.push_str(&self.selection.statement());
        out.push('\n');
        if let Some(cv) = &self.cross_validation {
            out.push_str(&format!(
                "cross-validation ({}-fold, linearised at the fit): held-out RMS {:.4} mm with every parameter the guard keeps, {:.4} mm with those kept{}\n",
                cv.folds,
                cv.held_out_all_mm,
                cv.held_out_kept_mm,
                if cv.left_out.is_empty() {
                    String::new()
                } else {
                    format!(" (left out: {})", cv.left_out.join(", "))
                }
            ));
        }
        for d in &self.dropped {
            out.push_str(&format!("not fitted: {}: {}\n", d.name, d.reason));
        }
        let stated = self.stated_sigma_mm.map_or(String::new(), |s| {
            format!(
                ", {:.2} × the {s:.4} mm the points state",
                self.scale_mm / s
            )
        });
        out.push_str(&format!(
            "measurement σ {:.4} mm per axis ({}{stated}), loss {}, {} rounds\n",
            self.scale_mm,
            if self.scale_estimated {
                "estimated from the data"
            } else {
                "stated"
            },
            match self.loss {
                Loss::Squared => "squared".to_string(),
                Loss::Huber(k) => format!("Huber k = {k}"),
            },
            self.rounds
        ));
        for o in &self.outliers {
            let at = if o.line > 0 {
                format!("line {}", o.line)
            } else {
                format!("point {}", o.index)
            };
            let what = if o.left_out {
                "outlier, left out of the fit"
            } else {
                "large residual, kept in the fit (squared loss)"
            };
            out.push_str(&format!(
                "{what}: {at}: residual {:.4} mm ({:.1} σ)\n",
                o.residual_mm, o.standardised
            ));
        }
        for c in self.correlations.iter().take(5) {
            out.push_str(&format!(
                "correlated: {} and {}: ρ = {:.4}\n",
                c.parameters[0], c.parameters[1], c.rho
            ));
        }
        out
    }
}

impl CalibrationSummary {
    /// The fitted tool point (the last link's translation steps: nominal + δ, with standard
    /// errors), one line; empty when the model has none.
    pub fn tool_point(&self) -> String {
        let parts: Vec<String> = self
            .parameters
            .iter()
            .filter(|p| p.role == robcal_sdk::kinematics::ParameterRole::ToolPoint)
            .map(|p| {
                let value = p.nominal + p.delta;
                match p.std_error {
                    Some(e) => format!("{} = {value:.4} ± {e:.4} {}", p.name, p.unit),
                    None => format!("{} = {value:.4} {} (not fitted)", p.name, p.unit),
                }
            })
            .collect();
        if parts.is_empty() {
            String::new()
        } else {
            format!("tool point: {}\n", parts.join(", "))
        }
    }
}

impl Report {
    /// The per-region table (Fig. 10 as text), plus validation lines.
    pub fn region_table(&self) -> String {
        let mut out = String::new();
        out.push_str(&format!(
            "{:<16} {:>6} {:>6} {:>9} {:>20} {:>20} {:>13} {:>13} {:>13}\n",
            "region",
            "side",
            "calib",
            "held-out",
            "before Ē ± σ (mm)",
            "after Ē ± σ (mm)",
            "at orient.",
            "across orient.",
            "outside"
        ));
        let after = |h: &Option<HeldOutResult>| {
            h.map_or("-".to_string(), |h| {
                format!("{:.3}/{:.3}", h.before.mean, h.after.mean)
            })
        };
        for r in &self.regions {
            out.push_str(&format!(
                "{:<16} {:>6.0} {:>6} {:>9} {:>20} {:>20} {:>13} {:>13} {:>13}\n",
                r.name,
                r.side_mm,
                r.calibration_points,
                r.evaluation_points,
                format!("{:.3} ± {:.3}", r.before.mean, r.before.std_dev),
                format!("{:.3} ± {:.3}", r.after.mean, r.after.std_dev),
                after(&r.at_orientation),
                after(&r.across_orientations),
                after(&r.outside),
            ));
        }
        out.push_str(
            "(at orient. / across orient. / outside: Ē before/after (mm) on held-out points at \
             the nominal orientation, at random orientations, outside the cube)\n",
        );
        if !self.validation.is_empty() {
            out.push_str(&format!(
                "\n{:<16} {:>7} {:>20} {:>20} {:>20}\n",
                "validation", "targets", "uncompensated (mm)", "compensated (mm)", "iterated (mm)"
            ));
            for v in &self.validation {
                let it = v.iterated.map_or("-".to_string(), |s| {
                    format!("{:.3} ± {:.3}", s.mean, s.std_dev)
                });
                out.push_str(&format!(
                    "{:<16} {:>7} {:>20} {:>20} {:>20}\n",
                    v.region,
                    v.targets,
                    format!(
                        "{:.3} ± {:.3}",
                        v.uncompensated.mean, v.uncompensated.std_dev
                    ),
                    format!("{:.3} ± {:.3}", v.compensated.mean, v.compensated.std_dev),
                    it
                ));
            }
        }
        if let Some(iso) = &self.iso9283 {
            out.push_str(&iso.table());
        }
        let gates = self.regions.iter().map(|r| (r.name.as_str(), &r.gate));
        for (name, gate) in gates.chain([("all regions", &self.calibration.gate)]) {
            if let Some(g) = gate {
                out.push_str(&format!("\n{name}: {}", g.lines()));
            }
        }
        out
    }
}
