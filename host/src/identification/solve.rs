//! The solve loop: the solver plugin on the MAP problem of one free set, then — with the Huber
//! loss — reweighting rounds until the robust weights settle, the scale re-estimated each
//! round when it is not stated.

use robcal_sdk::Solution;

use super::IdentificationProblem;
use super::covariance::{effective_parameters, unit_covariance_of};
use super::options::Loss;
use super::scale::Scale;
use super::setup::Setup;
use super::weighting::robust_weight;

/// What to try when a fit fails.
const HINT: &str = "try more iterations (solver setting `max_iterations`), another solver \
    (`clarabel` or `lm`), or fewer parameters (identify flags, `--refit`); \
    `--accept-unconverged` (job: `[identification] accept_unconverged = true`) keeps the result anyway";

/// Most reweighting rounds of the robust loss.
const MAX_ROUNDS: usize = 20;
/// Reweighting stops when no point's weight changes by more than this: the fixed point of the
/// weights and the scale to 1e-4, so that where a fit starts does not show in its result.
const WEIGHT_CHANGE: f64 = 1e-4;

/// A fit of one free set.
#[derive(Debug, Clone)]
pub struct Fit {
    /// δ at the solution (internal units, every error parameter).
    pub delta: Vec<f64>,
    /// The last solve's answer, `iterations` summed over every solve of the fit.
    pub solution: Solution,
    /// Every solve stopped on a convergence test.
    pub converged: bool,
    /// Per point, its robust weight after the last round (0 = left out).
    pub robust: Vec<f64>,
    /// The scale the fit ended with.
    pub scale: Scale,
    /// Solves run (the first and the reweighting rounds).
    pub rounds: usize,
}

/// One solve of `problem`, failing on an unconverged stop unless accepted.
pub fn solve(
    problem: &mut IdentificationProblem<'_>,
    solver: &mut dyn robcal_sdk::Solver,
    accept_unconverged: bool,
) -> anyhow::Result<Solution> {
    let free = problem.free().len();
    let solution = solver.solve(problem).map_err(|e| {
        anyhow::anyhow!("identification failed: the solver stopped with an error: {e}; {HINT}")
    })?;
    if solution.x.len() != free || solution.x.iter().any(|v| !v.is_finite()) {
        anyhow::bail!(
            "the solver returned {} values (expected {free} finite values): refusing its answer",
            solution.x.len(),
        );
    }
    if !solution.stop.is_converged() && !accept_unconverged {
        anyhow::bail!(
            "identification did not converge: the solver stopped on {} after {} iterations, last cost {:e} mm²; {HINT}",
            solution.stop.as_str(),
            solution.iterations,
            solution.cost
        );
    }
    Ok(solution)
}

/// Where a fit starts: δ, the scale, and the solves that led there.
#[derive(Debug, Clone)]
pub struct Start {
    /// δ to start from (internal units).
    pub delta: Vec<f64>,
    /// The scale to start with.
    pub scale: Scale,
    /// Solver iterations spent so far.
    pub iterations: usize,
    /// Every solve so far converged.
    pub converged: bool,
}

impl Start {
    /// δ and a scale that needs no fit.
    pub fn at(delta: Vec<f64>, scale: Scale) -> Start {
        Start {
            delta,
            scale,
            iterations: 0,
            converged: true,
        }
    }
}

/// Fits the parameters `free` from `start` with robust weights `robust`.
pub fn fit(
    setup: &Setup<'_>,
    solver: &mut dyn robcal_sdk::Solver,
    free: &[usize],
    start: Start,
    mut robust: Vec<f64>,
) -> anyhow::Result<Fit> {
    let accept = setup.options.accept_unconverged;
    let Start {
        mut delta,
        mut scale,
        mut iterations,
        mut converged,
    } = start;
    let mut rounds = 0;
    // The previous round's answer: a reweighting round starts at it, and a solver that finds
    // no lower cost from there leaves it as the answer.
    let mut last: Option<Solution> = None;
    loop {
        let mut problem = setup.full_problem(&robust, &scale, &delta, free, true);
        let solution = match (solve(&mut problem, solver, accept), last.take()) {
            (Ok(s), _) => s,
            (Err(e), Some(previous)) => {
                tracing::warn!("reweighting round {rounds} kept the previous round's fit: {e}");
                rounds += 1;
                last = Some(previous);
                break;
            }
            (Err(e), None) => return Err(e),
        };
        iterations += solution.iterations;
        converged &= solution.stop.is_converged();
        delta = problem.full_delta(&solution.x);
        rounds += 1;
        last = Some(solution);
        let Loss::Huber(_) = setup.options.loss else {
            break;
        };
        let t = scale.standardised(setup.chain, &delta, setup.observations);
        let mut changed = 0.0f64;
        for (w, ti) in robust.iter_mut().zip(&t) {
            let new = robust_weight(*ti, setup.options.loss, setup.options.outlier_threshold);
            changed = changed.max((new - *w).abs());
            *w = new;
        }
        if scale.estimated {
            let p = setup.full_problem(&robust, &scale, &delta, free, true);
            let unit = unit_covariance_of(&p.start_factor()?)?;
            let fitted = effective_parameters(&unit, free, &setup.priors, scale.sigma_ref);
            scale = scale.estimated(setup.chain, &delta, setup.observations, fitted);
        }
        if changed <= WEIGHT_CHANGE || rounds >= MAX_ROUNDS {
            break;
        }
    }
    let mut solution = last.expect("at least one solve");
    solution.iterations = iterations;
    Ok(Fit {
        delta,
        solution,
        converged,
        robust,
        scale,
        rounds,
    })
}
