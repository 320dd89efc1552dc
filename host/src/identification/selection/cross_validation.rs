//! k-fold cross-validation of the parameters without a prior, on the normal equations.
//!
//! At the fit δ̂ of every parameter the guard keeps (set F), the weighted rows of each fold k
//! are folded into their normal equations A_k = J_kᵀJ_k, b_k = J_kᵀr_k, c_k = ‖r_k‖²; the
//! training rows of fold k are then A − A_k (plus the prior rows), b − b_k: no refit, no
//! m × n Jacobian. A set S ⊆ F fits the change D_S from δ̂ that the linearised training rows
//! ask for, the parameters of F∖S held at their start values (D_j = start_j − δ̂_j), and its
//! held-out error on fold k is E_k(S) = ‖r_k + J_k D‖² = c_k + 2b_kᵀD + DᵀA_kD.
//!
//! The search is backward: each step takes out the candidate whose leaving out gives the
//! lowest held-out error, if that error is lower than the current set's by more than
//! [`LEAVE_OUT_FACTOR`] standard errors of the mean per-fold difference; otherwise the search
//! ends. A parameter is thus fitted unless the folds show that leaving it at its start value
//! predicts unseen points better: noise-free data keep every direction, noisy data lose the
//! ones whose noise costs more than the error they remove. Candidates are the parameters
//! without a prior other than the registration's (the base placement and the tool point, which
//! every model fits): joint offsets, link parameters, the tool's orientation.
//!
//! Measured on synthetic IRB2000 sets (Table 1 errors of 1 mm / 0.3°, 8 seeds, model error at
//! 100 held-out poses tilted up to 30°), against fitting every parameter: 12 edge-midpoint poses
//! tilted 20° with 0.1 mm noise 0.202 mm against 0.240 mm; 27 grid poses tilted 20° with
//! 0.05 mm noise 0.0507 against 0.0494 mm; 27 at one orientation 0.0259 against 0.0262 mm.
//! Leaving a parameter out on any lowering of the held-out error (factor 0) gave 0.219 and
//! 0.0527 mm, and with a two-standard-error margin the other way (a parameter kept only when
//! fitting it is shown to help) 0.25 and 0.067 mm: the folds' noise then decides.

use nalgebra::{DMatrix, DVector};
use robcal_sdk::Problem;
use robcal_sdk::kinematics::ParameterRole;
use serde::Serialize;

use super::DroppedParameter;
use crate::identification::Observation;
use crate::identification::kfold::folds;
use crate::identification::posterior::free_values;
use crate::identification::setup::Setup;
use crate::identification::solve::Fit;

/// A parameter is left out when leaving it out lowers the held-out error by more than this
/// many standard errors of the mean per-fold difference (see the module docs for the figures).
pub const LEAVE_OUT_FACTOR: f64 = 1.0;

/// What the cross-validation of the parameters without a prior decided.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CrossValidation {
    /// Folds (point i in fold i mod k).
    pub folds: usize,
    /// Points, each held out once.
    pub points: usize,
    /// Held-out RMS of the weighted point residuals (mm) with every parameter the guard keeps.
    pub held_out_all_mm: f64,
    /// The same with the parameters kept.
    pub held_out_kept_mm: f64,
    /// The parameters without a prior left out, in the order the search left them out.
    pub left_out: Vec<String>,
}

/// The squared norm ‖r + JD‖² of some rows as a quadratic form in D: c + 2bᵀD + DᵀAD.
#[derive(Debug, Clone)]
struct Quadratic {
    a: DMatrix<f64>,
    b: DVector<f64>,
    c: f64,
}

impl Quadratic {
    fn of(problem: &mut dyn Problem, x: &[f64]) -> anyhow::Result<Quadratic> {
        let ne = problem.normal_equations(x)?;
        Ok(Quadratic {
            c: ne.residuals.iter().map(|r| r * r).sum(),
            a: ne.normal,
            b: ne.gradient,
        })
    }

    fn at(&self, d: &DVector<f64>) -> f64 {
        (self.c + 2.0 * self.b.dot(d) + d.dot(&(&self.a * d))).max(0.0)
    }
}

/// The folds' held-out and training systems over F.
struct Folds {
    held: Vec<Quadratic>,
    /// Training matrix and gradient of each fold, prior rows included.
    train: Vec<(DMatrix<f64>, DVector<f64>)>,
    /// Per parameter of F, start − δ̂.
    offset: DVector<f64>,
    points: usize,
}

impl Folds {
    fn new(
        setup: &Setup<'_>,
        fit: &Fit,
        free: &[usize],
        start: &[f64],
        k: usize,
    ) -> anyhow::Result<Folds> {
        let x = free_values(&fit.delta, free);
        let mut held = Vec::new();
        for test in folds(setup.observations.len(), k) {
            let obs: Vec<Observation> = test
                .iter()
                .map(|&i| setup.observations[i].clone())
                .collect();
            let robust: Vec<f64> = test.iter().map(|&i| fit.robust[i]).collect();
            let mut p = setup.problem(&obs, &robust, &fit.scale, &fit.delta, free, false);
            held.push(Quadratic::of(&mut p, &x)?);
        }
        let mut p = setup.problem(&[], &[], &fit.scale, &fit.delta, free, true);
        let prior = Quadratic::of(&mut p, &x)?;
        let (mut a, mut b) = (prior.a.clone(), prior.b.clone());
        for h in &held {
            a += &h.a;
            b += &h.b;
        }
        let train = held.iter().map(|h| (&a - &h.a, &b - &h.b)).collect();
        Ok(Folds {
            held,
            train,
            offset: DVector::from_iterator(
                free.len(),
                free.iter().map(|&i| start[i] - fit.delta[i]),
            ),
            points: setup.observations.len(),
        })
    }

    /// Per fold, the held-out ‖r_k + J_kD‖² (weighted, mm²) of the set `keep` (over F).
    fn held_out(&self, keep: &[bool]) -> Vec<f64> {
        let s: Vec<usize> = (0..keep.len()).filter(|&j| keep[j]).collect();
        self.held
            .iter()
            .zip(&self.train)
            .map(|(held, (a, b))| {
                let mut d =
                    DVector::from_fn(
                        keep.len(),
                        |j, _| {
                            if keep[j] { 0.0 } else { self.offset[j] }
                        },
                    );
                let pull = b + a * &d;
                let a_ss = a.select_rows(&s).select_columns(&s);
                let rhs = -DVector::from_iterator(s.len(), s.iter().map(|&j| pull[j]));
                let step = match a_ss.clone().cholesky() {
                    Some(c) => c.solve(&rhs),
                    None => pseudo_solve(a_ss, &rhs),
                };
                for (k, &j) in s.iter().enumerate() {
                    d[j] = step[k];
                }
                held.at(&d)
            })
            .collect()
    }

    /// The per-fold errors as an RMS of the weighted point residuals (mm).
    fn rms(&self, per_fold: &[f64]) -> f64 {
        (per_fold.iter().sum::<f64>() / self.points.max(1) as f64).sqrt()
    }
}

/// Whether `trial`'s per-fold errors are lower than `current`'s by more than
/// [`LEAVE_OUT_FACTOR`] standard errors of the mean difference.
fn better(trial: &[f64], current: &[f64]) -> bool {
    let d: Vec<f64> = trial.iter().zip(current).map(|(t, c)| c - t).collect();
    let k = d.len() as f64;
    let mean = d.iter().sum::<f64>() / k;
    let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (k - 1.0).max(1.0);
    mean > LEAVE_OUT_FACTOR * (var / k).sqrt()
}

/// A least-squares solution of a singular training system (a fold without the rows that
/// determine some direction): that direction is not moved.
fn pseudo_solve(a: DMatrix<f64>, rhs: &DVector<f64>) -> DVector<f64> {
    let eigen = a.symmetric_eigen();
    let largest = eigen.eigenvalues.iter().copied().fold(0.0, f64::max);
    let c = eigen.eigenvectors.tr_mul(rhs);
    let scaled = DVector::from_fn(c.len(), |i, _| {
        let l = eigen.eigenvalues[i];
        if l > 1e-14 * largest { c[i] / l } else { 0.0 }
    });
    &eigen.eigenvectors * scaled
}

/// Cross-validates the parameters of `free` without a prior at `fit` (δ̂ of every parameter
/// in `free`) in `k` folds; `start` holds the values a parameter left out keeps. Returns the
/// parameters kept (indices into δ, ascending), the summary and the ones left out.
pub fn cross_validate(
    setup: &Setup<'_>,
    fit: &Fit,
    free: &[usize],
    start: &[f64],
    k: usize,
) -> anyhow::Result<(Vec<usize>, CrossValidation, Vec<DroppedParameter>)> {
    let k = k.min(setup.observations.len());
    let folds = Folds::new(setup, fit, free, start, k)?;
    let roles = ParameterRole::of(setup.chain);
    // The parameters the search may leave out, least preferred first (ties go against them).
    let candidates: Vec<usize> = setup
        .order
        .iter()
        .rev()
        .filter_map(|i| free.iter().position(|f| f == i))
        .filter(|&j| {
            let i = free[j];
            setup.priors[i].is_none()
                && !matches!(
                    roles[i],
                    ParameterRole::Base | ParameterRole::ToolPoint | ParameterRole::Compliance
                )
        })
        .collect();
    let mut keep = vec![true; free.len()];
    let all = folds.held_out(&keep);
    let mut current = all.clone();
    let mut left_out = Vec::new();
    let mut dropped = Vec::new();
    loop {
        let mut next: Option<(usize, Vec<f64>)> = None;
        for &j in &candidates {
            if !keep[j] {
                continue;
            }
            keep[j] = false;
            let e = folds.held_out(&keep);
            keep[j] = true;
            let total: f64 = e.iter().sum();
            if next
                .as_ref()
                .is_none_or(|(_, b)| total < b.iter().sum::<f64>() * (1.0 - 1e-12))
            {
                next = Some((j, e));
            }
        }
        let Some((j, e)) = next.filter(|(_, e)| better(e, &current)) else {
            break;
        };
        keep[j] = false;
        let name = setup.names[free[j]].clone();
        dropped.push(DroppedParameter {
            reason: format!(
                "no prior, and leaving it at its start value lowers the {}-fold held-out error (linearised at the fit) by more than {LEAVE_OUT_FACTOR} standard error: {:.4} mm RMS without it, {:.4} mm with it",
                folds.held.len(),
                folds.rms(&e),
                folds.rms(&current)
            ),
            name: name.clone(),
        });
        left_out.push(name);
        current = e;
    }
    let (all, error) = (folds.rms(&all), folds.rms(&current));
    let kept = (0..free.len())
        .filter(|&j| keep[j])
        .map(|j| free[j])
        .collect();
    Ok((
        kept,
        CrossValidation {
            folds: folds.held.len(),
            points: folds.points,
            held_out_all_mm: all,
            held_out_kept_mm: error,
            left_out,
        },
        dropped,
    ))
}
