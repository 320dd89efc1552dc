//! A calibration: which directions to fit, the solve, and per-parameter results.

use anyhow::Context;
use robcal_sdk::kinematics::identifiability::minimal_set_with_tolerance;

use super::{ErrorStats, IdentificationProblem, Observation, position_errors, seed_base};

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
    // With no more residuals than free parameters the fit interpolates the noise: its
    // parameters and σ̂ mean nothing, so no model is made from it.
    let residuals = start_eval.residuals.len();
    if residuals <= free.len() {
        anyhow::bail!(
            "{} points give {residuals} residuals for {} identifiable parameters: no degrees of freedom left (measure more points)",
            observations.len(),
            free.len()
        );
    }
    let mut problem = problem.restrict(free.clone());
    let solution = solver.solve(&mut problem).context("solver failed")?;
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
    .context("parameter statistics")?;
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
