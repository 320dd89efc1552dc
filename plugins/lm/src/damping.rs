//! The μ formation law of Eq. 6.

/// Smallest μ the law will produce. Repeated accepted steps divide μ by λ every time; without a
/// floor it would underflow to 0 and a rank-deficient JᵀJ (parameters that enter only as a sum,
/// like `B.Tz` and `1.Tz`) would become singular.
pub const MU_MIN: f64 = 1e-12;

/// Largest μ the law will produce. Beyond it the steps are so short that the step-size test
/// stops the solve anyway; the cap keeps μ·D finite.
pub const MU_MAX: f64 = 1e12;

/// The damping μ and its update factor λ.
///
/// The paper writes the law as μₖ₊₁ = 0.001·λ or 0.001/λ; read literally μ could never exceed
/// 0.001·λ, so a run of rejected steps would never grow it. Like every LM implementation since
/// Marquardt, this keeps the factor cumulative: μ is multiplied or divided by λ at each step,
/// starting from μ₀, and clamped to [[`MU_MIN`], [`MU_MAX`]].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Damping {
    mu: f64,
    lambda: f64,
}

impl Damping {
    /// Starts at `mu0` (clamped) with factor `lambda`.
    pub fn new(mu0: f64, lambda: f64) -> Self {
        Damping {
            mu: mu0.clamp(MU_MIN, MU_MAX),
            lambda,
        }
    }

    /// The current μ (units of JᵀJ for identity scaling, dimensionless for Marquardt scaling).
    pub fn mu(&self) -> f64 {
        self.mu
    }

    /// The step lowered ‖r‖: μ ← μ/λ.
    pub fn accepted(&mut self) {
        self.mu = (self.mu / self.lambda).clamp(MU_MIN, MU_MAX);
    }

    /// The step did not lower ‖r‖: μ ← μ·λ.
    pub fn rejected(&mut self) {
        self.mu = (self.mu * self.lambda).clamp(MU_MIN, MU_MAX);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn law_and_clamp() {
        let mut d = Damping::new(0.001, 5.0);
        d.rejected();
        assert!((d.mu() - 0.005).abs() < 1e-18);
        d.accepted();
        d.accepted();
        assert!((d.mu() - 0.0002).abs() < 1e-18);
        for _ in 0..100 {
            d.accepted();
        }
        assert_eq!(d.mu(), MU_MIN);
        for _ in 0..100 {
            d.rejected();
        }
        assert_eq!(d.mu(), MU_MAX);
    }
}
