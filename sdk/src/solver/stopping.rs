//! Stopping criteria shared by the least-squares solvers.
//!
//! All three tests are relative, so they do not depend on the units of the residuals (mm) or of
//! the parameters (mm and rad mixed):
//!
//! - **gradient**: the largest cosine between the residual vector r and a Jacobian column,
//!   `max_j |(Jᵀr)_j| / (‖J_j‖·‖r‖)` (MINPACK's `gtol` test), checked at the current point
//!   before a step; 0 when ‖r‖ = 0. Bounded solvers pass their projected gradient. With noisy
//!   data (‖r‖ ≠ 0 at the optimum) rounding in r limits the reachable cosine to about
//!   √(ε/‖r‖), so the default 1e-10 mostly fires on exact fits; cost change is the usual stop.
//! - **cost change**: on an accepted step, `reduction ≤ cost_tolerance · cost_before`, where
//!   reduction = cost_before − cost_after. Compute it as ½ Σ (r_old − r_new)(r_old + r_new)
//!   ([`cost_reduction`]): subtracting the two sums loses every digit below ulp(cost), so near
//!   the optimum a true decrease would look like none and the solver would stall at √ε accuracy.
//! - **step size**: on any computed step (accepted or not), `‖Δx‖ ≤ step_tolerance · (‖x‖ +
//!   step_tolerance)`; a step that small cannot change the result, whatever the damping.

use nalgebra::{DMatrix, DVector};
use serde::Deserialize;

use crate::solver::settings::require_positive;
use crate::{Error, Result, StopReason};

/// When a solver stops. Deserialises from the keys `max_iterations`, `cost_tolerance`,
/// `step_tolerance`, `gradient_tolerance` (all dimensionless, see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StoppingCriteria {
    /// Most iterations (computed steps, accepted or rejected) before giving up.
    pub max_iterations: usize,
    /// Relative cost decrease below which an accepted step ends the solve.
    pub cost_tolerance: f64,
    /// Step length, relative to ‖x‖, below which the solve ends.
    pub step_tolerance: f64,
    /// Largest residual/column cosine at which the point counts as stationary.
    pub gradient_tolerance: f64,
}

impl Default for StoppingCriteria {
    fn default() -> Self {
        StoppingCriteria {
            max_iterations: 100,
            cost_tolerance: 1e-12,
            step_tolerance: 1e-10,
            gradient_tolerance: 1e-10,
        }
    }
}

/// What one step did, for [`StoppingCriteria::after_step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepMeasures {
    /// Cost ½‖r‖² at the point the step was taken from.
    pub cost_before: f64,
    /// Cost decrease cost_before − cost_after at the trial point (see [`cost_reduction`]).
    pub reduction: f64,
    /// Whether the trial point was kept.
    pub accepted: bool,
    /// Euclidean norm of the step Δx (parameter units).
    pub step_norm: f64,
    /// Euclidean norm of the point the step was taken from (parameter units).
    pub x_norm: f64,
    /// Iterations done so far, this one included.
    pub iteration: usize,
}

impl StoppingCriteria {
    /// Checks that the tolerances are finite and non-negative and the iteration limit is ≥ 1;
    /// `component` names the solver in the error.
    pub fn validate(&self, component: &str) -> Result<()> {
        for (key, value) in [
            ("cost_tolerance", self.cost_tolerance),
            ("step_tolerance", self.step_tolerance),
            ("gradient_tolerance", self.gradient_tolerance),
        ] {
            // Zero is allowed: it switches that test off (useful to force another test).
            if value != 0.0 {
                require_positive(component, key, value)?;
            }
        }
        if self.max_iterations == 0 {
            return Err(Error::Config(format!(
                "settings of {component}: `max_iterations` must be at least 1"
            )));
        }
        Ok(())
    }

    /// `true` when the point is stationary by the gradient test (see the [module docs](self)).
    pub fn gradient_converged(&self, measure: f64) -> bool {
        measure <= self.gradient_tolerance
    }

    /// The reason to stop after a step, if any: step size, then cost change, then the
    /// iteration limit.
    pub fn after_step(&self, step: &StepMeasures) -> Option<StopReason> {
        if step.step_norm <= self.step_tolerance * (step.x_norm + self.step_tolerance) {
            return Some(StopReason::StepSize);
        }
        if step.accepted && step.reduction <= self.cost_tolerance * step.cost_before {
            return Some(StopReason::CostChange);
        }
        if step.iteration >= self.max_iterations {
            return Some(StopReason::IterationLimit);
        }
        None
    }
}

/// ½‖r_old‖² − ½‖r_new‖², computed as ½ Σ (r_old − r_new)(r_old + r_new) so that it keeps
/// its sign and leading digits when the two costs agree to the last bit. Panics if the lengths
/// differ.
pub fn cost_reduction(r_old: &DVector<f64>, r_new: &DVector<f64>) -> f64 {
    assert_eq!(
        r_old.len(),
        r_new.len(),
        "residual vectors of different lengths"
    );
    0.5 * r_old
        .iter()
        .zip(r_new.iter())
        .map(|(a, b)| (a - b) * (a + b))
        .sum::<f64>()
}

/// The scaled gradient measure `max_j |g_j| / (‖J_j‖·‖r‖)` of the [module docs](self), for a
/// gradient `g` (Jᵀr, or its projection for bounded problems). Columns of zero norm are skipped
/// (they carry no information); 0 when ‖r‖ = 0.
pub fn scaled_gradient(
    jacobian: &DMatrix<f64>,
    residuals: &DVector<f64>,
    gradient: &DVector<f64>,
) -> f64 {
    let r_norm = residuals.norm();
    if r_norm == 0.0 {
        return 0.0;
    }
    jacobian
        .column_iter()
        .zip(gradient.iter())
        .filter_map(|(column, g)| {
            let c = column.norm();
            (c > 0.0).then(|| g.abs() / (c * r_norm))
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(accepted: bool, cost_after: f64, step_norm: f64, iteration: usize) -> StepMeasures {
        StepMeasures {
            cost_before: 1.0,
            reduction: 1.0 - cost_after,
            accepted,
            step_norm,
            x_norm: 1.0,
            iteration,
        }
    }

    #[test]
    fn cost_reduction_resolves_below_ulp_of_the_cost() {
        // Costs equal in floating point, yet r_new is strictly shorter.
        let r_old = DVector::from_vec(vec![1e8, 1e-4]);
        let r_new = DVector::from_vec(vec![1e8, 0.0]);
        assert_eq!(0.5 * r_old.norm_squared(), 0.5 * r_new.norm_squared());
        assert!((cost_reduction(&r_old, &r_new) - 0.5e-8).abs() < 1e-22);
    }

    #[test]
    fn each_reason_fires() {
        let c = StoppingCriteria {
            max_iterations: 5,
            ..Default::default()
        };
        assert_eq!(
            c.after_step(&step(true, 0.5, 1e-12, 1)),
            Some(StopReason::StepSize)
        );
        assert_eq!(
            c.after_step(&step(true, 1.0 - 1e-14, 0.1, 1)),
            Some(StopReason::CostChange)
        );
        // A rejected step never stops on cost change.
        assert_eq!(c.after_step(&step(false, 1.0, 0.1, 1)), None);
        assert_eq!(
            c.after_step(&step(true, 0.5, 0.1, 5)),
            Some(StopReason::IterationLimit)
        );
        assert_eq!(c.after_step(&step(true, 0.5, 0.1, 4)), None);
    }

    #[test]
    fn scaled_gradient_is_a_cosine() {
        // r parallel to the first column: cosine 1 there, 0 on the orthogonal second one.
        let j = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 3.0]);
        let r = DVector::from_vec(vec![5.0, 0.0]);
        let g = j.tr_mul(&r);
        assert!((scaled_gradient(&j, &r, &g) - 1.0).abs() < 1e-15);
        assert_eq!(
            scaled_gradient(&j, &DVector::zeros(2), &DVector::zeros(2)),
            0.0
        );
    }

    #[test]
    fn bad_values_are_rejected_by_name() {
        let c = StoppingCriteria {
            step_tolerance: -1.0,
            ..Default::default()
        };
        assert!(
            c.validate("solver x")
                .unwrap_err()
                .to_string()
                .contains("step_tolerance")
        );
        let c = StoppingCriteria {
            max_iterations: 0,
            ..Default::default()
        };
        assert!(
            c.validate("solver x")
                .unwrap_err()
                .to_string()
                .contains("max_iterations")
        );
    }
}
