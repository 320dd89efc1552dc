//! Parameter identification (the paper's Eqs. 4–5): the least-squares problem handed to a
//! solver plugin, the rigid registration that seeds the base link, and the results.

use nalgebra::{DMatrix, Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use robcal_sdk::kinematics::identifiability::minimal_set_with_tolerance;
use robcal_sdk::kinematics::registration::kabsch;
use robcal_sdk::kinematics::{Chain, ErrorParameter, StepKind, intrinsic_xyz_from_rotation};
use robcal_sdk::{Evaluation, Problem};

/// One point of an identification: model joints and what was measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Model joint values (rad, or mm for prismatic joints).
    pub joints: Vec<f64>,
    /// Measured TCP position in the measuring frame (mm).
    pub position: Point3<f64>,
    /// Measured TCP orientation, where the device gives one.
    pub orientation: Option<UnitQuaternion<f64>>,
}

/// The identification problem: residuals ΔP = M − P(q; δ) (Eq. 4) over all observations, and
/// the Jacobian of Eq. 5 from the analytic kinematics. The solver's x holds the *free* error
/// parameters; the others stay at their starting values (see [`IdentificationProblem::restrict`]).
pub struct IdentificationProblem<'a> {
    chain: &'a Chain,
    observations: &'a [Observation],
    parameters: Vec<ErrorParameter>,
    /// Full δ (internal units); the free entries are overwritten by the solver's x.
    start: Vec<f64>,
    bounds: Vec<(f64, f64)>,
    /// Indices into δ of the parameters the solver moves.
    free: Vec<usize>,
    /// Weight of orientation residuals (mm per rad).
    orientation_weight: f64,
}

impl<'a> IdentificationProblem<'a> {
    /// A problem over `observations` for every identified parameter of `chain`, starting at
    /// `start` (δ, internal units), with per-parameter `bounds` (empty = unbounded).
    pub fn new(
        chain: &'a Chain,
        observations: &'a [Observation],
        start: Vec<f64>,
        bounds: Vec<(f64, f64)>,
        orientation_weight: f64,
    ) -> Self {
        let parameters = chain.error_parameters();
        let n = parameters.len();
        let bounds = if bounds.len() == n {
            bounds
        } else {
            vec![(f64::NEG_INFINITY, f64::INFINITY); n]
        };
        IdentificationProblem {
            chain,
            observations,
            parameters,
            start,
            bounds,
            free: (0..n).collect(),
            orientation_weight,
        }
    }

    /// Lets the solver move only the parameters at `free` (indices into δ).
    pub fn restrict(mut self, free: Vec<usize>) -> Self {
        self.free = free;
        self
    }

    /// The full δ for the free values `x`.
    pub fn full_delta(&self, x: &[f64]) -> Vec<f64> {
        let mut delta = self.start.clone();
        for (&i, v) in self.free.iter().zip(x) {
            delta[i] = *v;
        }
        delta
    }

    /// Number of residual rows the problem produces.
    pub fn residual_count(&self) -> usize {
        self.observations
            .iter()
            .map(|o| if o.orientation.is_some() { 6 } else { 3 })
            .sum()
    }

    /// Residuals and the Jacobian with respect to every error parameter, at the full δ.
    pub fn evaluate_at(&self, delta: &[f64]) -> Evaluation {
        let m = self.residual_count();
        let n = self.parameters.len();
        let mut residuals = Vec::with_capacity(m);
        let mut jacobian = DMatrix::zeros(m, n);
        let mut row = 0;
        for obs in self.observations {
            let (pose, jac) = self.chain.parameter_jacobian(&obs.joints, delta);
            let p = pose.translation.vector;
            for axis in 0..3 {
                residuals.push(obs.position[axis] - p[axis]);
                for j in 0..n {
                    jacobian[(row + axis, j)] = -jac[(axis, j)];
                }
            }
            row += 3;
            if let Some(measured) = obs.orientation {
                let err = (measured * pose.rotation.inverse()).scaled_axis();
                for axis in 0..3 {
                    residuals.push(self.orientation_weight * err[axis]);
                    for j in 0..n {
                        jacobian[(row + axis, j)] = -self.orientation_weight * jac[(3 + axis, j)];
                    }
                }
                row += 3;
            }
        }
        Evaluation {
            residuals,
            jacobian,
        }
    }
}

impl Problem for IdentificationProblem<'_> {
    fn parameter_names(&self) -> Vec<String> {
        self.free
            .iter()
            .map(|&i| self.parameters[i].name.clone())
            .collect()
    }

    fn initial(&self) -> Vec<f64> {
        self.free.iter().map(|&i| self.start[i]).collect()
    }

    fn bounds(&self) -> Vec<(f64, f64)> {
        self.free.iter().map(|&i| self.bounds[i]).collect()
    }

    fn evaluate(&mut self, x: &[f64]) -> robcal_sdk::Result<Evaluation> {
        if x.len() != self.free.len() || x.iter().any(|v| !v.is_finite()) {
            return Err(robcal_sdk::Error::Invalid(format!(
                "solver asked for the residuals at a vector of {} values (expected {} finite values)",
                x.len(),
                self.free.len()
            )));
        }
        let full = self.evaluate_at(&self.full_delta(x));
        Ok(Evaluation {
            residuals: full.residuals,
            jacobian: full.jacobian.select_columns(&self.free),
        })
    }
}

/// Whether the chain's first link is a full base link `Tx Ty Tz Rx Ry Rz`, all identified.
fn base_is_free(chain: &Chain) -> bool {
    let Some(base) = chain.links.first() else {
        return false;
    };
    base.joint.is_none()
        && base.steps.len() == 6
        && base
            .steps
            .iter()
            .zip(StepKind::ALL)
            .all(|(s, k)| s.kind == k && s.identify)
}

/// Seeds the base link's δ from a rigid registration of the model's predicted TCP positions
/// (at `delta`) onto the measured ones, so a robot standing anywhere in the measuring frame
/// starts close. Returns `None` (δ unchanged) when the base is not a free 6-step link or the
/// points do not determine a rotation.
pub fn seed_base(chain: &Chain, observations: &[Observation], delta: &[f64]) -> Option<Vec<f64>> {
    if !base_is_free(chain) {
        return None;
    }
    let predicted: Vec<Point3<f64>> = observations
        .iter()
        .map(|o| Point3::from(chain.forward(&o.joints, delta).translation.vector))
        .collect();
    let measured: Vec<Point3<f64>> = observations.iter().map(|o| o.position).collect();
    let registration = kabsch(&predicted, &measured).ok()?;
    // New base = registration · current base; decompose into Tx Ty Tz Rx Ry Rz.
    let base = &chain.links[0];
    let value = |i: usize| base.steps[i].value + delta[i];
    let current = Isometry3::from_parts(
        Translation3::new(value(0), value(1), value(2)),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), value(3))
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), value(4))
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), value(5)),
    );
    let new = registration * current;
    let angles = intrinsic_xyz_from_rotation(&new.rotation);
    let t = new.translation.vector;
    let mut seeded = delta.to_vec();
    let target = [t.x, t.y, t.z, angles[0], angles[1], angles[2]];
    for i in 0..6 {
        seeded[i] = target[i] - base.steps[i].value;
    }
    Some(seeded)
}

/// Position errors |M − P| per observation for a chain at δ (mm).
pub fn position_errors(chain: &Chain, delta: &[f64], observations: &[Observation]) -> Vec<f64> {
    observations
        .iter()
        .map(|o| (o.position.coords - chain.forward(&o.joints, delta).translation.vector).norm())
        .collect()
}

/// Eq. 8 of the paper: mean Ē and σ of the position errors, plus max and RMS (mm).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ErrorStats {
    /// Number of points.
    pub n: usize,
    /// Mean error Ē (mm).
    pub mean: f64,
    /// Standard deviation σ of the error magnitudes (mm, population form as in Eq. 8).
    pub std_dev: f64,
    /// Largest error (mm).
    pub max: f64,
    /// Root mean square error (mm).
    pub rms: f64,
}

impl ErrorStats {
    /// The statistics of `errors` (mm); all zero for an empty slice.
    pub fn of(errors: &[f64]) -> Self {
        let n = errors.len();
        if n == 0 {
            return ErrorStats {
                n,
                mean: 0.0,
                std_dev: 0.0,
                max: 0.0,
                rms: 0.0,
            };
        }
        let nf = n as f64;
        let mean = errors.iter().sum::<f64>() / nf;
        let std_dev = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / nf).sqrt();
        let max = errors.iter().copied().fold(0.0, f64::max);
        let rms = (errors.iter().map(|e| e * e).sum::<f64>() / nf).sqrt();
        ErrorStats {
            n,
            mean,
            std_dev,
            max,
            rms,
        }
    }
}

/// Smallest relative singular value (unit-scaled Jacobian columns) of a direction the
/// identification fits: noise is amplified by about its inverse, so weaker directions — left
/// by one fixed TCP orientation, say — are not fitted. Their parameters keep their start values.
pub const IDENTIFIABLE_RATIO: f64 = 1e-4;

/// Settings of a calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationOptions {
    /// Weight of orientation residuals (mm per rad), when orientation is measured.
    pub orientation_weight: f64,
    /// Seed the base link from a rigid registration before iterating.
    pub seed_base: bool,
}

impl Default for CalibrationOptions {
    fn default() -> Self {
        CalibrationOptions {
            orientation_weight: 500.0,
            seed_base: true,
        }
    }
}

/// One identified parameter, in file units (mm or deg).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ParameterResult {
    /// `<link>.<step>`.
    pub name: String,
    /// `mm` or `deg`.
    pub unit: String,
    /// Nominal value.
    pub nominal: f64,
    /// Identified error δ.
    pub delta: f64,
    /// Standard error of δ: σ̂·√diag((JᵀJ)⁺) over the fitted parameters; `None` for a
    /// parameter that was not fitted because the data do not determine it.
    pub std_error: Option<f64>,
    /// Whether δ is separately identifiable from the data (it was fitted and lies outside the
    /// Jacobian's numerical null space).
    pub identifiable: bool,
    /// Whether δ ended on one of its bounds.
    pub at_bound: bool,
}

/// What a calibration produced.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// δ at the solution (internal units, the chain's error-parameter order).
    pub delta: Vec<f64>,
    /// δ of the reference model: nominal with the base registered (zeros if not seeded).
    pub reference_delta: Vec<f64>,
    /// The solver's answer.
    pub solution: robcal_sdk::Solution,
    /// Per-parameter results.
    pub parameters: Vec<ParameterResult>,
    /// Identifiability of the data at the solution.
    pub identifiability: robcal_sdk::kinematics::identifiability::Identifiability,
    /// Eq. 8 on the fitted data for the reference model.
    pub before: ErrorStats,
    /// Eq. 8 on the fitted data for the calibrated model.
    pub after: ErrorStats,
    /// σ̂ = √(‖r‖²/(m − rank)): the residual standard deviation (mm).
    pub sigma: f64,
}

/// Identifies the model's error parameters from `observations` with `solver`.
pub fn calibrate(
    model: &robcal_sdk::model::RobotModelFile,
    observations: &[Observation],
    solver: &mut dyn robcal_sdk::Solver,
    options: &CalibrationOptions,
) -> anyhow::Result<Calibration> {
    let chain = model.chain();
    let parameters = chain.error_parameters();
    let n = parameters.len();
    if n == 0 {
        anyhow::bail!(
            "model `{}` marks no error parameter to identify",
            model.name()
        );
    }
    if observations.is_empty() {
        anyhow::bail!("no observations to identify from");
    }
    let zeros = vec![0.0; n];
    let reference_delta = if options.seed_base {
        seed_base(chain, observations, &zeros).unwrap_or_else(|| zeros.clone())
    } else {
        zeros.clone()
    };
    let bounds = model.bounds();
    let names: Vec<String> = parameters.iter().map(|p| p.name.clone()).collect();
    let problem = IdentificationProblem::new(
        chain,
        observations,
        reference_delta.clone(),
        bounds.clone(),
        options.orientation_weight,
    );
    // Fit only the directions the data determine: a parameter that would add a direction
    // weaker than `IDENTIFIABLE_RATIO` keeps its start value (noise would swamp it).
    let start_eval = problem.evaluate_at(&reference_delta);
    let (free, dropped) =
        minimal_set_with_tolerance(&start_eval.jacobian, &names, IDENTIFIABLE_RATIO);
    if !dropped.is_empty() {
        tracing::info!(
            "not identifiable from these data, kept at their start values: {}",
            dropped.join(", ")
        );
    }
    let mut problem = problem.restrict(free.clone());
    let solution = solver
        .solve(&mut problem)
        .map_err(|e| anyhow::anyhow!("solver failed: {e}"))?;
    if solution.x.len() != free.len() || solution.x.iter().any(|v| !v.is_finite()) {
        anyhow::bail!(
            "the solver returned {} values (expected {} finite values): refusing its answer",
            solution.x.len(),
            free.len()
        );
    }
    let delta = problem.full_delta(&solution.x);
    let eval = problem.evaluate_at(&delta);
    // Identifiability as the fit saw it: at the start point, where the free set was chosen.
    let identifiability = robcal_sdk::kinematics::identifiability::analyze_with_tolerance(
        &start_eval.jacobian,
        &names,
        IDENTIFIABLE_RATIO,
    );
    let stats = robcal_sdk::solver::ParameterStatistics::new(
        &eval.jacobian.select_columns(&free),
        &eval.residuals,
    )
    .map_err(|e| anyhow::anyhow!("parameter statistics: {e}"))?;
    let mut std_errors = vec![None; n];
    let mut identifiable = vec![false; n];
    for (k, &i) in free.iter().enumerate() {
        std_errors[i] = Some(stats.standard_errors[k]);
        identifiable[i] = stats.identifiable[k];
    }
    let active: Vec<usize> = solution
        .active_bounds
        .iter()
        .filter_map(|&k| free.get(k).copied())
        .collect();
    let results = parameters
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let scale = if p.kind.is_rotation() {
                180.0 / std::f64::consts::PI
            } else {
                1.0
            };
            let (lo, hi) = bounds
                .get(i)
                .copied()
                .unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
            let tol = 1e-9 * (1.0 + delta[i].abs());
            ParameterResult {
                name: p.name.clone(),
                unit: if p.kind.is_rotation() {
                    "deg".into()
                } else {
                    "mm".into()
                },
                nominal: p.nominal * scale,
                delta: delta[i] * scale,
                std_error: std_errors[i].map(|e| e * scale),
                identifiable: identifiable[i],
                at_bound: active.contains(&i)
                    || (delta[i] - lo).abs() <= tol
                    || (hi - delta[i]).abs() <= tol,
            }
        })
        .collect();
    Ok(Calibration {
        before: ErrorStats::of(&position_errors(chain, &reference_delta, observations)),
        after: ErrorStats::of(&position_errors(chain, &delta, observations)),
        delta,
        reference_delta,
        solution,
        parameters: results,
        identifiability,
        sigma: stats.sigma,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_stats_follow_eq8() {
        let s = ErrorStats::of(&[1.0, 2.0, 3.0]);
        assert_eq!(s.n, 3);
        assert!((s.mean - 2.0).abs() < 1e-15);
        assert!((s.std_dev - (2.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(s.max, 3.0);
    }
}
