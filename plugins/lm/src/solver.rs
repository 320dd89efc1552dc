//! The Levenberg–Marquardt iteration.

use nalgebra::{DMatrix, DVector};
use robcal_sdk::solver::{
    NormalEquations, StepMeasures, cost_reduction, predicted_reduction, scaled_gradient_normal,
    scaled_norm, stalled,
};
use robcal_sdk::{Error, Iteration, Problem, Result, Solution, Solver, StopReason};

use crate::damping::{Damping, DampingLaw};
use crate::scale::Scale;
use crate::settings::{COMPONENT, LmSettings};
use crate::step::{LinearSolve, damped_step};
use crate::trust_region::{ACCEPT_RATIO, ScaledNormal, TrustRadius};

/// A callback that sees every iteration as it completes (for progress display or logs).
pub type IterationObserver = Box<dyn FnMut(&Iteration) + Send>;

/// Levenberg–Marquardt on a [`Problem`], Eq. 6 of the paper (see the [crate docs](crate)).
///
/// Bounds: the paper's method is unconstrained. Finite bounds of the problem are honoured by
/// projection: the start and every trial point are clamped into the box, and a parameter sitting
/// on a bound whose gradient pushes it outwards is held for that iteration. Such parameters are
/// reported in [`Solution::active_bounds`]; for real bounded fits use the Clarabel solver.
///
/// Every iteration (one computed step, accepted or rejected) is logged with `tracing::debug!`
/// and passed to the observer, if one is set. [`Iteration::damping`] is the μ the step was
/// computed with; [`Iteration::cost`] the cost at the point kept afterwards.
#[derive(Default)]
pub struct LevenbergMarquardt {
    settings: LmSettings,
    observer: Option<IterationObserver>,
}

impl std::fmt::Debug for LevenbergMarquardt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LevenbergMarquardt")
            .field("settings", &self.settings)
            .field("observer", &self.observer.is_some())
            .finish()
    }
}

impl LevenbergMarquardt {
    /// A solver with validated `settings`.
    pub fn new(settings: LmSettings) -> Result<Self> {
        settings.validate()?;
        Ok(LevenbergMarquardt {
            settings,
            observer: None,
        })
    }

    /// A solver from its TOML settings table (empty text = defaults); see [`LmSettings`].
    pub fn from_settings(settings: &str) -> Result<Self> {
        Self::new(LmSettings::parse(settings)?)
    }

    /// The settings in force.
    pub fn settings(&self) -> &LmSettings {
        &self.settings
    }

    /// Calls `observer` after every iteration.
    pub fn with_observer(mut self, observer: impl FnMut(&Iteration) + Send + 'static) -> Self {
        self.observer = Some(Box::new(observer));
        self
    }
}

/// The problem's state at one point: residuals r, JᵀJ and the gradient g = Jᵀr.
struct Point {
    x: DVector<f64>,
    r: DVector<f64>,
    jtj: DMatrix<f64>,
    g: DVector<f64>,
    cost: f64,
}

impl Point {
    fn new(x: DVector<f64>, eval: NormalEquations) -> Self {
        let r = DVector::from_vec(eval.residuals);
        let cost = 0.5 * r.norm_squared();
        Point {
            x,
            r,
            jtj: eval.normal,
            g: eval.gradient,
            cost,
        }
    }
}

/// The normal equations at `x`; `rows` is the residual count of the first point, which every
/// later point must have.
fn evaluate(
    problem: &mut dyn Problem,
    x: &DVector<f64>,
    rows: Option<usize>,
) -> Result<NormalEquations> {
    let n = x.len();
    let eval = problem.normal_equations(x.as_slice())?;
    let (nr, nc) = eval.normal.shape();
    let m = eval.residuals.len();
    if (nr, nc) != (n, n) || eval.gradient.len() != n || rows.is_some_and(|rows| rows != m) {
        // In the Jacobian's terms, which the problem's author wrote: JᵀJ is nc × nc for an
        // m × nc Jacobian.
        return Err(Error::Invalid(format!(
            "{COMPONENT}: the problem gave the normal equations of {m} residuals and a {m} × {nc} \
             Jacobian (JᵀJ {nr} × {nc}, gradient of {}) for {n} parameters (expected {} × {n})",
            eval.gradient.len(),
            rows.unwrap_or(m)
        )));
    }
    Ok(eval)
}

fn is_finite(eval: &NormalEquations) -> bool {
    eval.residuals
        .iter()
        .chain(eval.normal.iter())
        .chain(eval.gradient.iter())
        .all(|v| v.is_finite())
}

fn check_bounds(bounds: &[(f64, f64)], names: &[String]) -> Result<()> {
    for ((lo, hi), name) in bounds.iter().zip(names) {
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return Err(Error::Invalid(format!(
                "{COMPONENT}: parameter `{name}` has bounds [{lo}, {hi}]; expected lower ≤ upper"
            )));
        }
    }
    Ok(())
}

fn project(x: &mut DVector<f64>, bounds: &[(f64, f64)]) {
    for (v, &(lo, hi)) in x.iter_mut().zip(bounds) {
        *v = v.clamp(lo, hi);
    }
}

/// Parameters that may move this iteration: not on a bound the descent direction −g leaves.
fn free_parameters(x: &DVector<f64>, g: &DVector<f64>, bounds: &[(f64, f64)]) -> Vec<bool> {
    x.iter()
        .zip(g.iter())
        .zip(bounds)
        .map(|((&v, &gi), &(lo, hi))| !((v <= lo && gi > 0.0) || (v >= hi && gi < 0.0)))
        .collect()
}

impl Solver for LevenbergMarquardt {
    fn solve(&mut self, problem: &mut dyn Problem) -> Result<Solution> {
        let names = problem.parameter_names();
        let n = names.len();
        let x0 = problem.initial();
        let bounds = problem.bounds();
        if x0.len() != n || bounds.len() != n {
            return Err(Error::Invalid(format!(
                "{COMPONENT}: the problem names {n} parameters but gives {} initial values and \
                 {} bounds",
                x0.len(),
                bounds.len()
            )));
        }
        if n == 0 {
            return Err(Error::Invalid(format!(
                "{COMPONENT}: the problem has no parameters"
            )));
        }
        check_bounds(&bounds, &names)?;
        let stopping = self.settings.stopping();

        let mut x = DVector::from_vec(x0);
        project(&mut x, &bounds);
        let first = evaluate(problem, &x, None)?;
        if !is_finite(&first) {
            return Err(Error::Numerical(format!(
                "{COMPONENT}: residuals or Jacobian at the initial point hold NaN or infinity"
            )));
        }
        let rows = Some(first.residuals.len());
        let mut point = Point::new(x, first);
        let initial_cost = point.cost;
        let mut damping = Damping::new(
            self.settings.mu0,
            self.settings.damping,
            self.settings.lambda,
        );
        let trust_region = self.settings.damping == DampingLaw::TrustRegion;
        let mut history = Vec::new();
        let mut scale = Scale::new(self.settings.scaling, &point.jtj);
        let mut d = scale.diagonal();
        let mut radius = TrustRadius::new(
            self.settings.radius_factor,
            scaled_norm(&d, point.x.as_slice()),
        );
        // The trust region's decomposition of the current point's normal matrix.
        let mut normal: Option<ScaledNormal> = None;

        let stop = loop {
            let (jtj, g) = (&point.jtj, &point.g);
            let free = free_parameters(&point.x, g, &bounds);
            let g_free = DVector::from_fn(n, |i, _| if free[i] { g[i] } else { 0.0 });
            let gradient = scaled_gradient_normal(jtj, point.r.norm(), &g_free);
            if stopping.gradient_converged(gradient) {
                break StopReason::Gradient;
            }
            let (mu, step, method) = if trust_region {
                let normal = match normal.as_mut() {
                    Some(normal) => normal,
                    None => normal.insert(ScaledNormal::new(jtj, &g_free, &d, &free)?),
                };
                let mu = normal.parameter(radius.radius());
                (mu, normal.step(mu, n), LinearSolve::Eigen)
            } else {
                let mu = damping.mu();
                let (step, method) = damped_step(jtj, &g_free, mu, scale.squared(), &free)?;
                (mu, step, method)
            };
            let mut trial_x = &point.x + &step;
            project(&mut trial_x, &bounds);
            // The step actually taken (projection may shorten it) and what the model predicts.
            let step = &trial_x - &point.x;
            let predicted = predicted_reduction(jtj, g, &step);
            let scaled_step_norm = scaled_norm(&d, step.as_slice());
            let scaled_x_norm = scaled_norm(&d, point.x.as_slice());
            let trial = evaluate(problem, &trial_x, rows)?;
            // A trial point where the model breaks down (NaN) counts as "no decrease".
            let trial_finite = is_finite(&trial);
            let trial = trial_finite.then(|| Point::new(trial_x, trial));
            // Computed without cancellation, see `cost_reduction`.
            let reduction = trial
                .as_ref()
                .map_or(f64::NEG_INFINITY, |t| cost_reduction(&point.r, &t.r));
            // ρ = actual / predicted; a projected step may predict no decrease.
            let ratio = if predicted > 0.0 {
                reduction / predicted
            } else if trust_region {
                0.0
            } else {
                0.5
            };
            // The trust region keeps a step the model predicted (ρ ≥ 10⁻⁴); the μ laws keep
            // every step that lowers ‖r‖ (Eq. 6's test ‖r(x + Δx)‖ < ‖r(x)‖).
            let accepted = if trust_region {
                ratio >= ACCEPT_RATIO
            } else {
                reduction > 0.0
            };
            let cost_before = point.cost;
            let damping_limited = if trust_region {
                radius.update(
                    scaled_step_norm,
                    mu,
                    ratio,
                    reduction,
                    g.dot(&step),
                    trial
                        .as_ref()
                        .map_or(f64::INFINITY, |t| t.cost / cost_before),
                );
                // MINPACK tests every step against Δ (which bounds all later steps) and the
                // relative reductions, accepted or not: at a minimum the rejected steps shrink
                // Δ until Δ ≤ xtol·‖Dx‖, which is convergence, not a stall.
                false
            } else {
                let curvature = step.dot(&(jtj * &step));
                let damping_term: f64 = step
                    .iter()
                    .zip(scale.squared())
                    .map(|(s, d2)| mu * d2 * s * s)
                    .sum();
                damping_term > curvature
            };
            // No other point is left to try: a radius below the rounding of x, or the largest
            // damping. A stall unless the stopping tests below call it a minimum (an exact fit
            // at the rounding floor of its residuals ends on the step size, not here).
            let mut stuck = false;
            if accepted {
                point = trial.expect("accepted implies a finite trial point");
                scale.update(&point.jtj);
                d = scale.diagonal();
                normal = None;
                damping.accepted(ratio);
            } else if trust_region {
                stuck = radius.radius() <= f64::EPSILON * scaled_x_norm || radius.radius() == 0.0;
            } else if damping.at_max() {
                stuck = true;
            } else {
                damping.rejected();
            }
            let iteration = Iteration {
                index: history.len() + 1,
                cost: point.cost,
                damping: if trust_region { radius.radius() } else { mu },
                accepted,
            };
            tracing::debug!(
                index = iteration.index,
                cost = iteration.cost,
                mu,
                radius = radius.radius(),
                accepted,
                scaled_step_norm,
                ?method,
                "lm iteration"
            );
            if let Some(observer) = self.observer.as_mut() {
                observer(&iteration);
            }
            history.push(iteration);
            let measures = StepMeasures {
                cost_before,
                reduction,
                predicted,
                accepted,
                damping_limited,
                // MINPACK's test Δ ≤ xtol·‖Dx‖: Δ bounds every later step.
                scaled_step_norm: if trust_region {
                    radius.radius()
                } else {
                    scaled_step_norm
                },
                scaled_x_norm: if trust_region {
                    scaled_norm(&d, point.x.as_slice())
                } else {
                    scaled_x_norm
                },
                initial_cost,
                iteration: history.len(),
            };
            if let Some(reason) = stopping.after_step(&measures) {
                break reason;
            }
            if stuck {
                return Err(stalled(COMPONENT, history.len(), point.cost, trial_finite));
            }
        };

        let active_bounds = point
            .x
            .iter()
            .zip(&bounds)
            .enumerate()
            .filter(|(_, (v, (lo, hi)))| *v <= lo || *v >= hi)
            .map(|(i, _)| i)
            .collect();
        tracing::debug!(
            stop = stop.as_str(),
            cost = point.cost,
            iterations = history.len(),
            "lm done"
        );
        Ok(Solution {
            x: point.x.as_slice().to_vec(),
            cost: point.cost,
            iterations: history.len(),
            stop,
            active_bounds,
            history,
        })
    }
}
