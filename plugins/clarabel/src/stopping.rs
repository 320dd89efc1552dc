//! When a least-squares iteration stops.
//!
//! Written here because no shared helper exists yet in `robcal_sdk`; the tests follow the
//! usual conventions (those of Ceres and MINPACK) so they can move there unchanged.

use crate::settings::Settings;

/// The tolerances of the stopping tests, each disabled by 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StoppingCriteria {
    /// Relative cost change |c₀ − c₁| / c₀.
    pub cost_tolerance: f64,
    /// Relative step ‖Δx‖ ≤ tol · (‖x‖ + tol).
    pub step_tolerance: f64,
    /// Max-norm of the (projected) gradient.
    pub gradient_tolerance: f64,
}

impl From<&Settings> for StoppingCriteria {
    fn from(s: &Settings) -> Self {
        StoppingCriteria {
            cost_tolerance: s.cost_tolerance,
            step_tolerance: s.step_tolerance,
            gradient_tolerance: s.gradient_tolerance,
        }
    }
}

impl StoppingCriteria {
    /// Whether an accepted step from cost `before` to `after` changed the cost too little.
    pub fn cost_change_small(&self, before: f64, after: f64) -> bool {
        (before - after).abs() <= self.cost_tolerance * before
    }

    /// Whether a step of norm `step` taken from a point of norm `x` is too small.
    pub fn step_small(&self, step: f64, x: f64) -> bool {
        step <= self.step_tolerance * (x + self.step_tolerance)
    }

    /// Whether a gradient of max-norm `gradient` means a stationary point.
    pub fn gradient_small(&self, gradient: f64) -> bool {
        gradient <= self.gradient_tolerance
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thresholds_are_relative_where_documented() {
        let c = StoppingCriteria {
            cost_tolerance: 1e-3,
            step_tolerance: 1e-3,
            gradient_tolerance: 1e-3,
        };
        assert!(c.cost_change_small(1000.0, 999.5));
        assert!(!c.cost_change_small(1000.0, 998.0));
        assert!(c.step_small(0.5, 1000.0));
        assert!(!c.step_small(2.0, 1000.0));
        assert!(c.gradient_small(1e-3));
        assert!(!c.gradient_small(2e-3));
    }
}
