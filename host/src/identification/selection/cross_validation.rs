//! k-fold cross-validation of the parameters without a prior, on the normal equations.
//!
//! At the fit δ̂ of every parameter the guard keeps (set F), the weighted rows of each fold k
//! are folded into their normal equations A_k = J_kᵀJ_k, b_k = J_kᵀr_k, c_k = ‖r_k‖²; the
//! training rows of fold k are then A − A_k (plus the prior rows), b − b_k: no refit, no
//! m × n Jacobian. A set S ⊆ F fits the change D_S from δ̂ that the linearised training rows
//! ask for, the parameters of F∖S held at their start values (D_j = start_j − δ̂_j), and its
//! held-out error on fold k is E_k(S) = ‖r_k + J_k D‖² = c_k + 2b_kᵀD + DᵀA_kD.
//!
//! The search is backward: each step takes out, of the candidates the rule lets go, the one
//! whose leaving out gives the lowest held-out error (of those within a standard error of it,
//! the least preferred); it ends when the rule lets none go. A
//! candidate the current set determines to better than its assumed error magnitude (standard
//! error from every row) may go when leaving it out lowers the held-out error by more than
//! [`LEAVE_OUT_FACTOR`] standard errors of the mean per-fold difference; one it determines
//! less well may go unless leaving it out raises the held-out error by that much. Noise-free
//! data keep every direction; noisy data lose the ones whose noise costs more than the error
//! they remove; and where the held-out points cannot see a direction (one tool orientation
//! throughout, its nulls blurred by rounded joints) its parameters go instead of running off.
//! Candidates are the parameters without a prior. The registration's — base placement and
//! tool point, which every calibration states — go only when weakly determined; at one tool
//! orientation (`preference.rs`) a weak one goes before anything else, the least
//! preferred first, whatever the folds say: a base translation and a tool point the tool's
//! turns do not tell apart are one direction, which folds of that one orientation cannot
//! place (left to them, the tool point of the fixed-orientation job took the base
//! registration's error, millimetres, and turned it into 13–51 mm corrections at other
//! orientations). The robot's own (joint offsets, link parameters, the tool's orientation) go
//! either way.
//!
//! Measured on synthetic IRB2000 sets (Table 1 errors of 1 mm / 0.3°, 8 seeds, model error at
//! 100 held-out poses tilted up to 30°; `cargo test -p robcal-tests --test selection select_cv
//! -- --nocapture` prints them), against fitting every parameter: 12 edge-midpoint poses
//! tilted 20° with 0.1 mm noise 0.2109 mm against 0.2397 mm; 27 grid poses tilted 20° with
//! 0.05 mm noise 0.0467 against 0.0494 mm. Before the robust start, leaving a parameter out on
//! any lowering of the held-out error (factor 0) gave 0.219 and 0.0527 mm, and with a
//! two-standard-error margin the other way (a parameter kept only when fitting it is shown to
//! help) 0.25 and 0.067 mm: the folds' noise then decides.

use nalgebra::{DMatrix, DVector};
use robcal_sdk::Problem;
use robcal_sdk::kinematics::ParameterRole;

use crate::identification::Observation;
use crate::identification::kfold::folds;
use crate::identification::options::Selection;
use crate::identification::result::{CrossValidation, DroppedParameter};
use crate::identification::scale::Scale;
use crate::identification::setup::Setup;
use crate::identification::solve::Fit;

/// A parameter is left out when leaving it out lowers the held-out error by more than this
/// many standard errors of the mean per-fold difference (see the module docs for the figures).
pub const LEAVE_OUT_FACTOR: f64 = 1.0;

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
    /// Every row's matrix, prior rows included (for the standard errors).
    total: DMatrix<f64>,
    /// σ_ref (mm): the standard error of parameter j is σ_ref·√(total⁻¹)_jj.
    sigma_ref: f64,
    /// Training matrix and gradient of each fold, prior rows included.
    train: Vec<(DMatrix<f64>, DVector<f64>)>,
    /// Per parameter of F, start − δ̂.
    offset: DVector<f64>,
    points: usize,
}

impl Folds {
    fn new(
        setup: &Setup<'_>,
        at: &Linearisation<'_>,
        free: &[usize],
        start: &[f64],
        k: usize,
    ) -> anyhow::Result<Folds> {
        let x: Vec<f64> = free.iter().map(|&i| at.delta[i]).collect();
        let mut held = Vec::new();
        for test in folds(setup.observations.len(), k) {
            let obs: Vec<Observation> = test
                .iter()
                .map(|&i| setup.observations[i].clone())
                .collect();
            let robust: Vec<f64> = test.iter().map(|&i| at.robust[i]).collect();
            let mut p = setup.problem(&obs, &robust, &at.scale, at.delta, free, false);
            held.push(Quadratic::of(&mut p, &x)?);
        }
        let mut p = setup.problem(&[], &[], &at.scale, at.delta, free, true);
        let prior = Quadratic::of(&mut p, &x)?;
        let (mut a, mut b) = (prior.a.clone(), prior.b.clone());
        for h in &held {
            a += &h.a;
            b += &h.b;
        }
        let train = held.iter().map(|h| (&a - &h.a, &b - &h.b)).collect();
        Ok(Folds {
            held,
            total: a.clone(),
            sigma_ref: at.scale.sigma_ref,
            train,
            offset: DVector::from_iterator(
                free.len(),
                free.iter().map(|&i| start[i] - at.delta[i]),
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

    /// Per parameter of F, whether the set `keep` determines it less well than `assumed`
    /// (standard error from every row, internal units).
    fn weak(&self, keep: &[bool], assumed: &[f64]) -> Vec<bool> {
        let s: Vec<usize> = (0..keep.len()).filter(|&j| keep[j]).collect();
        let a = self.total.select_rows(&s).select_columns(&s);
        let inverse = a
            .clone()
            .cholesky()
            .map(|c| c.inverse())
            .unwrap_or_else(|| pseudo_inverse(a));
        let mut weak = vec![false; keep.len()];
        for (k, &j) in s.iter().enumerate() {
            weak[j] = self.sigma_ref * inverse[(k, k)].max(0.0).sqrt() > assumed[j];
        }
        weak
    }

    /// The per-fold errors as an RMS of the weighted point residuals (mm).
    fn rms(&self, per_fold: &[f64]) -> f64 {
        (per_fold.iter().sum::<f64>() / self.points.max(1) as f64).sqrt()
    }
}

/// The mean per-fold difference `current − trial` in units of its standard error: above
/// [`LEAVE_OUT_FACTOR`], `trial` predicts the held-out points better; below its negative, worse.
fn gain(trial: &[f64], current: &[f64]) -> f64 {
    let d: Vec<f64> = trial.iter().zip(current).map(|(t, c)| c - t).collect();
    let k = d.len() as f64;
    let mean = d.iter().sum::<f64>() / k;
    let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (k - 1.0).max(1.0);
    let se = (var / k).sqrt();
    if se > 0.0 {
        mean / se
    } else if mean == 0.0 {
        0.0
    } else {
        mean.signum() * f64::INFINITY
    }
}

/// The pseudo-inverse of a symmetric matrix, eigenvalues below 1e-14 of the largest taken as 0.
fn pseudo_inverse(a: DMatrix<f64>) -> DMatrix<f64> {
    let eigen = a.symmetric_eigen();
    let largest = eigen.eigenvalues.iter().copied().fold(0.0, f64::max);
    let inv = DVector::from_iterator(
        eigen.eigenvalues.len(),
        eigen
            .eigenvalues
            .iter()
            .map(|&l| if l > 1e-14 * largest { 1.0 / l } else { 0.0 }),
    );
    &eigen.eigenvectors * DMatrix::from_diagonal(&inv) * eigen.eigenvectors.transpose()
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

/// The assumed error magnitude of a parameter of `kind`, in words.
fn assumed_text(kind: robcal_sdk::kinematics::StepKind, selection: &Selection) -> String {
    if kind.is_rotation() {
        format!("{}°", selection.assumed_deg)
    } else {
        format!("{} mm", selection.assumed_mm)
    }
}

/// Where the rows are linearised: δ, the points' robust weights, the scale.
#[derive(Debug, Clone, Copy)]
pub struct Linearisation<'a> {
    /// δ (internal units, every error parameter).
    pub delta: &'a [f64],
    /// Per point, its robust weight.
    pub robust: &'a [f64],
    /// The rows' scale.
    pub scale: Scale,
}

impl<'a> From<&'a Fit> for Linearisation<'a> {
    fn from(fit: &'a Fit) -> Self {
        Linearisation {
            delta: &fit.delta,
            robust: &fit.robust,
            scale: fit.scale,
        }
    }
}

/// Cross-validates the parameters of `free` without a prior, the rows linearised `at` a point
/// (the start, or a fit of `free`), in `k` folds; `start` holds the values a parameter left out
/// keeps. With `weak_only` only the parameters determined less well than assumed may go (at
/// the start, before any robust weight: the directions that would make the fit ill-posed).
/// Returns the parameters kept (indices into δ, ascending), the summary and the ones left out.
pub fn cross_validate(
    setup: &Setup<'_>,
    at: Linearisation<'_>,
    free: &[usize],
    start: &[f64],
    k: usize,
    weak_only: bool,
) -> anyhow::Result<(Vec<usize>, CrossValidation, Vec<DroppedParameter>)> {
    let k = k.min(setup.observations.len());
    let folds = Folds::new(setup, &at, free, start, k)?;
    let roles = ParameterRole::of(setup.chain);
    // The parameters the search may leave out, least preferred first (ties go against them).
    let candidates: Vec<usize> = setup
        .order
        .iter()
        .rev()
        .filter_map(|i| free.iter().position(|f| f == i))
        .filter(|&j| setup.priors[free[j]].is_none() && roles[free[j]] != ParameterRole::Compliance)
        .collect();
    let parameters = setup.chain.error_parameters();
    let assumed: Vec<f64> = free
        .iter()
        .map(|&i| setup.options.selection.assumed(parameters[i].kind))
        .collect();
    let mut keep = vec![true; free.len()];
    let all = folds.held_out(&keep);
    let mut current = all.clone();
    let mut left_out = Vec::new();
    let mut dropped = Vec::new();
    loop {
        let weak = folds.weak(&keep, &assumed);
        // The registration (base, tool point) goes only when the data cannot determine it.
        let robot = |j: usize| {
            !matches!(
                roles[free[j]],
                ParameterRole::Base | ParameterRole::ToolPoint
            )
        };
        // The last parameter stays: a fit of nothing is no calibration.
        let open: Vec<usize> = if keep.iter().filter(|&&k| k).count() > 1 {
            candidates.iter().copied().filter(|&j| keep[j]).collect()
        } else {
            Vec::new()
        };
        // A weak one of the registration goes, the least preferred first: a base translation
        // and a tool point the tool's turns hardly tell apart are one direction, which the
        // folds (at the calibration orientations) cannot place; the order of preference names
        // it. Left to the folds, the tool point took the base registration's error.
        let registration = open
            .iter()
            .copied()
            .find(|&j| setup.one_orientation && weak[j] && !robot(j));
        // Else those the rule lets go: a weak one unless the folds show it helps, a determined
        // one of the robot's own when leaving it out predicts better, each by a standard error.
        let mut allowed: Vec<(usize, Vec<f64>)> = Vec::new();
        for j in open {
            if registration.is_some_and(|r| r != j) {
                continue;
            }
            keep[j] = false;
            let e = folds.held_out(&keep);
            keep[j] = true;
            let g = gain(&e, &current);
            let go = if registration.is_some() {
                true
            } else if weak[j] {
                g >= -LEAVE_OUT_FACTOR
            } else {
                !weak_only && robot(j) && g > LEAVE_OUT_FACTOR
            };
            if go {
                allowed.push((j, e));
            }
        }
        // The one whose leaving out predicts best; of those within a standard error of it, the
        // least preferred (`allowed` is in that order).
        let best = allowed
            .iter()
            .min_by(|a, b| a.1.iter().sum::<f64>().total_cmp(&b.1.iter().sum::<f64>()));
        let next = best.and_then(|(_, b)| {
            allowed
                .iter()
                .find(|(_, e)| gain(e, b) >= -LEAVE_OUT_FACTOR)
                .cloned()
        });
        let Some((j, e)) = next else {
            break;
        };
        keep[j] = false;
        let name = setup.names[free[j]].clone();
        let why = if weak[j] {
            format!(
                "no prior, the data determine it less well than the {} assumed, and fitting it does not lower the {}-fold held-out error (linearised) by more than {LEAVE_OUT_FACTOR} standard error",
                assumed_text(parameters[free[j]].kind, &setup.options.selection),
                folds.held.len()
            )
        } else {
            format!(
                "no prior, and leaving it at its start value lowers the {}-fold held-out error (linearised) by more than {LEAVE_OUT_FACTOR} standard error",
                folds.held.len()
            )
        };
        dropped.push(DroppedParameter {
            reason: format!(
                "{why}: {:.4} mm RMS without it, {:.4} mm with it",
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

/// Of `extra` (parameters held at their start values, indices into δ), those that fitting
/// with `free` lowers the held-out error of, each by more than [`LEAVE_OUT_FACTOR`] standard
/// errors, the rows linearised `at` a fit of `free`: a forward search, the one that lowers it
/// most taken each step. A direction the start saw as null has the burden of proof.
pub fn worth_adding(
    setup: &Setup<'_>,
    at: Linearisation<'_>,
    free: &[usize],
    extra: &[usize],
    k: usize,
) -> anyhow::Result<Vec<usize>> {
    let mut all: Vec<usize> = free.iter().chain(extra).copied().collect();
    all.sort_unstable();
    let folds = Folds::new(setup, &at, &all, at.delta, k.min(setup.observations.len()))?;
    let mut keep: Vec<bool> = all.iter().map(|i| free.contains(i)).collect();
    let mut current = folds.held_out(&keep);
    loop {
        let mut next: Option<(usize, Vec<f64>)> = None;
        for j in 0..all.len() {
            if keep[j] {
                continue;
            }
            keep[j] = true;
            let e = folds.held_out(&keep);
            keep[j] = false;
            // `gain(current, e)`: how much lower `e` is than `current`, in standard errors.
            let total: f64 = e.iter().sum();
            if gain(&e, &current) > LEAVE_OUT_FACTOR
                && next
                    .as_ref()
                    .is_none_or(|(_, b)| total < b.iter().sum::<f64>())
            {
                next = Some((j, e));
            }
        }
        let Some((j, e)) = next else {
            break;
        };
        keep[j] = true;
        current = e;
    }
    Ok((0..all.len())
        .filter(|&j| keep[j] && !free.contains(&all[j]))
        .map(|j| all[j])
        .collect())
}
