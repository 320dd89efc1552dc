//! A calibration, stage by stage: the registration that starts it ([`super::registration`]),
//! the weights and scale of its rows ([`super::weighting`]), the parameters it fits
//! ([`super::selection`]), the robust MAP solve ([`super::solve`]) and what the fit says about
//! each parameter ([`super::posterior`]).
//!
//! The fit minimises ½‖r‖² over data rows scaled to a common measurement σ (σ_ref: the
//! device's stated σ, else the scale estimated from the data) and one prior row
//! σ_ref·δ/σ_prior per parameter with a prior (the robot TOML's `prior`/`[priors]`), so a
//! weakly determined direction stays near nominal. The robust loss (Huber, by iteratively
//! reweighted least squares) bounds the pull of a point whose standardised residual is large.
//! A solver stop that is not a convergence (iteration limit) or a solver error fails the
//! calibration unless `accept_unconverged` is set.

use robcal_sdk::solver::unit_covariance;

use super::covariance::unit_covariance_of;
use super::options::CalibrationOptions;
use super::posterior::{Posterior, outliers};
use super::registration::start_delta;
use super::result::{Calibration, CrossValidation, DroppedParameter};
use super::scale::Scale;
use super::selection::cross_validation::{Linearisation, cross_validate, worth_adding};
use super::selection::guard::{self, Guarded, guard};
use super::selection::prior::prior_rule;
use super::setup::Setup;
use super::solve::{self, Fit, Start};
use super::weighting::linear_start;
use super::{ErrorStats, Observation, position_errors};

/// Identifies the model's error parameters from `observations` with `solver`.
pub fn calibrate(
    model: &robcal_sdk::model::RobotModelFile,
    observations: &[Observation],
    solver: &mut dyn robcal_sdk::Solver,
    options: &CalibrationOptions,
) -> anyhow::Result<Calibration> {
    let setup = Setup::new(model, observations, options)?;
    let reference = start_delta(
        setup.chain,
        observations,
        options.seed_base,
        options.seed_tool,
    );
    let scale = Scale::initial(observations, options.measurement_sigma);
    let ones = vec![1.0; observations.len()];
    let all: Vec<usize> = (0..setup.parameter_count()).collect();
    let ratio = options.selection.min_singular_ratio;
    // What the data alone determine at the start, and what data and priors do.
    let data = setup.full_problem(&ones, &scale, &reference, &all, false);
    let data_rows = data.data_count();
    let data_factor = data.start_factor()?;
    let data_guard = guard(&data_factor, &setup.names, &setup.order, ratio);
    // With no more residuals than identifiable parameters the fit interpolates the noise: its
    // parameters and σ̂ mean nothing, so no model is made from it.
    if data_rows <= data_guard.free.len() {
        anyhow::bail!(
            "{} points give {data_rows} residuals for {} identifiable parameters: no degrees of freedom left (measure more points)",
            observations.len(),
            data_guard.free.len()
        );
    }
    let identifiability =
        guard::identifiability(&data_factor, data_rows, &setup.names, &setup.order, ratio);
    let (scale, robust) = linear_start(scale, &setup, &data_guard.free, &reference)?;
    let augmented = setup
        .full_problem(&ones, &scale, &reference, &all, true)
        .start_factor()?;
    let guarded = guard(&augmented, &setup.names, &setup.order, ratio);
    let start = Start::at(reference.clone(), scale);
    let chosen = fit_selected(
        &setup, solver, guarded, &augmented, start, robust, &reference,
    )?;
    let posterior = Posterior::of(&setup, &chosen.fit, &chosen.free)?;
    let fit = &chosen.fit;
    Ok(Calibration {
        before: ErrorStats::of(&position_errors(setup.chain, &reference, observations)),
        after: ErrorStats::of(&position_errors(setup.chain, &fit.delta, observations)),
        parameters: posterior.parameters(&setup, fit, &chosen.free),
        outliers: outliers(&setup, fit),
        converged: fit.converged,
        delta: fit.delta.clone(),
        reference_delta: reference,
        solution: fit.solution.clone(),
        dropped: chosen.dropped,
        selection: options.selection,
        identifiability,
        cross_validation: chosen.cross_validation,
        candidates: None,
        sigma: posterior.sigma,
        scale: fit.scale.sigma_ref,
        scale_estimated: fit.scale.estimated,
        stated_sigma: fit.scale.stated_points,
        loss: options.loss,
        rounds: fit.rounds,
        correlations: posterior.correlations,
        correlation_matrix: posterior.correlation_matrix,
        gate: None,
    })
}

/// The fit of the parameters the selection keeps, and what it left out.
struct Selected {
    fit: Fit,
    free: Vec<usize>,
    dropped: Vec<DroppedParameter>,
    cross_validation: Option<CrossValidation>,
}

/// From the guard's set: parameters with a prior the data would not inform stay at nominal;
/// a fit; the cross-validation of the parameters without a prior and a refit without those it
/// leaves out; the prior rule again at the solution (the Jacobian has moved).
fn fit_selected(
    setup: &Setup<'_>,
    solver: &mut dyn robcal_sdk::Solver,
    guarded: Guarded,
    augmented: &robcal_sdk::solver::TriangularFactor,
    start: Start,
    robust: Vec<f64>,
    reference: &[f64],
) -> anyhow::Result<Selected> {
    let sel = &setup.options.selection;
    let mut dropped = guarded.dropped;
    let unit = unit_covariance(&augmented.r.select_columns(&guarded.free), 1e-10)?.matrix;
    let sigma_ref = start.scale.sigma_ref;
    let (mut free, more) = prior_rule(
        &unit,
        &guarded.free,
        &setup.priors,
        &setup.names,
        sigma_ref,
        sel,
    );
    dropped.extend(more);
    let cv = sel.folds >= 2 && setup.observations.len() >= 2;
    // First at the start (weights from the linear step), for the weakly determined only:
    // directions the held-out points cannot see leave before any solve (near a fixed
    // orientation they make the fit ill-posed); then every candidate at the fit.
    let mut cross_validation = None;
    if cv {
        let at = Linearisation {
            delta: reference,
            robust: &robust,
            scale: start.scale,
        };
        let (kept, summary, more) = cross_validate(setup, at, &free, reference, sel.folds, true)?;
        dropped.extend(more);
        free = kept;
        cross_validation = Some(summary);
    }
    if free.is_empty() {
        anyhow::bail!("no parameter left to fit: the selection left every parameter out");
    }
    let mut fit = solve::fit(setup, solver, &free, start, robust)?;
    // The guard again at the fit (with the cross-validation, which judges what it regains): a
    // direction null at the start may be the truth's (the tool turns a little where the
    // nominal model holds it still); it is fitted when the folds show that it helps.
    // Linearised away from the truth the folds see a weak direction blurred: again after each
    // refit, a few times.
    for _ in 0..REGAIN_ROUNDS {
        let candidates = if cv {
            regained(setup, &fit, &guarded.free, &free)?
        } else {
            Vec::new()
        };
        if candidates.is_empty() {
            break;
        }
        let added = worth_adding(setup, (&fit).into(), &free, &candidates, sel.folds)?;
        if added.is_empty() {
            break;
        }
        dropped.retain(|d| !added.iter().any(|&i| setup.names[i] == d.name));
        let mut more: Vec<usize> = free.iter().chain(&added).copied().collect();
        more.sort_unstable();
        fit = refit(setup, solver, fit, &more, reference)?;
        free = more;
    }
    if let Some(first) = cross_validation.as_mut() {
        let (kept, summary, more) =
            cross_validate(setup, (&fit).into(), &free, reference, sel.folds, false)?;
        dropped.extend(more);
        first.left_out.extend(summary.left_out);
        first.held_out_kept_mm = summary.held_out_kept_mm;
        if kept != free {
            fit = refit(setup, solver, fit, &kept, reference)?;
            free = kept;
        }
    }
    let factor = setup
        .full_problem(&fit.robust, &fit.scale, &fit.delta, &free, true)
        .start_factor()?;
    let unit = unit_covariance_of(&factor)?;
    let (keep, more) = prior_rule(
        &unit,
        &free,
        &setup.priors,
        &setup.names,
        fit.scale.sigma_ref,
        sel,
    );
    dropped.extend(more);
    if keep.len() != free.len() {
        fit = refit(setup, solver, fit, &keep, reference)?;
        free = keep;
    }
    Ok(Selected {
        fit,
        free,
        dropped,
        cross_validation,
    })
}

/// Most rounds of taking back what the guard left out at the start.
const REGAIN_ROUNDS: usize = 4;

/// The parameters the guard left out at the start (not in `kept_at_start`) that it keeps at
/// `fit` (the rows linearised there, every parameter free) and that are not in `free`.
fn regained(
    setup: &Setup<'_>,
    fit: &Fit,
    kept_at_start: &[usize],
    free: &[usize],
) -> anyhow::Result<Vec<usize>> {
    let all: Vec<usize> = (0..setup.parameter_count()).collect();
    let factor = setup
        .full_problem(&fit.robust, &fit.scale, &fit.delta, &all, true)
        .start_factor()?;
    let ratio = setup.options.selection.min_singular_ratio;
    let at_fit = guard(&factor, &setup.names, &setup.order, ratio);
    Ok(at_fit
        .free
        .into_iter()
        .filter(|i| !kept_at_start.contains(i) && !free.contains(i))
        .collect())
}

/// `fit` again over `free` only: the parameters left out back at their start values.
fn refit(
    setup: &Setup<'_>,
    solver: &mut dyn robcal_sdk::Solver,
    fit: Fit,
    free: &[usize],
    reference: &[f64],
) -> anyhow::Result<Fit> {
    if free.is_empty() {
        anyhow::bail!("no parameter left to fit: the selection left every parameter out");
    }
    let mut delta = fit.delta.clone();
    for (i, d) in delta.iter_mut().enumerate() {
        if !free.contains(&i) {
            *d = reference[i];
        }
    }
    let start = Start {
        delta,
        scale: fit.scale,
        iterations: fit.solution.iterations,
        converged: fit.converged,
    };
    let mut again = solve::fit(setup, solver, free, start, fit.robust)?;
    again.rounds += fit.rounds;
    Ok(again)
}
