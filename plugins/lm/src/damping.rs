//! The damping μ and the laws that adapt it.

use serde::Deserialize;

/// Smallest μ a law will produce. Repeated accepted steps shrink μ; without a floor it would
/// underflow to 0 and a rank-deficient JᵀJ (parameters that enter only as a sum, like `B.Tz`
/// and `1.Tz`) would become singular.
pub const MU_MIN: f64 = 1e-20;

/// Largest μ a law will produce. A step rejected with this μ means the solve has stalled: with
/// the scaled damping the step is then 10⁻¹² of a gradient step in the scaled parameters.
pub const MU_MAX: f64 = 1e12;

/// How the damping changes after a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DampingLaw {
    /// Moré's trust region, as MINPACK's `lmder`: the step is the damped step whose scaled
    /// length ‖DΔx‖ fits a radius Δ; Δ shrinks when the linear model predicted the cost poorly
    /// (ρ ≤ ¼) and grows to 2‖DΔx‖ when it predicted it well (ρ ≥ ¾) or the step was the
    /// Gauss–Newton one; a step is kept when ρ ≥ 10⁻⁴. Since Δ only shrinks where the model
    /// fails, a small Δ means a minimum, and the step-size test compares Δ (not the step)
    /// with ‖Dx‖.
    #[default]
    #[serde(rename = "trust-region")]
    TrustRegion,
    /// Nielsen's gain-ratio law (H. B. Nielsen, "Damping parameter in Marquardt's method",
    /// IMM-REP-1999-05): with ρ = actual / predicted cost reduction, an accepted step sets
    /// μ ← μ·max(⅓, 1 − (2ρ − 1)³) and ν ← 2; a rejected one μ ← μ·ν, ν ← 2ν. μ follows how
    /// well the linear model predicted the step, so it falls fast where Gauss–Newton works.
    Nielsen,
    /// The formation law of the paper's Eq. 6: μ ← μ/λ after an accepted step, μ ← μ·λ after a
    /// rejected one, 2.5 < λ < 10.
    ///
    /// The paper writes μₖ₊₁ = 0.001·λ or 0.001/λ; read literally μ could never exceed
    /// 0.001·λ, so a run of rejected steps would never grow it. Like every LM implementation
    /// since Marquardt, this keeps the factor cumulative, starting from μ₀.
    Eq6,
}

/// The damping μ and its law's state, clamped to [[`MU_MIN`], [`MU_MAX`]].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Damping {
    mu: f64,
    law: DampingLaw,
    /// λ of Eq. 6.
    lambda: f64,
    /// Nielsen's growth factor ν.
    nu: f64,
}

impl Damping {
    /// Starts at `mu0` (clamped); `lambda` is used by [`DampingLaw::Eq6`] only.
    pub fn new(mu0: f64, law: DampingLaw, lambda: f64) -> Self {
        Damping {
            mu: mu0.clamp(MU_MIN, MU_MAX),
            law,
            lambda,
            nu: 2.0,
        }
    }

    /// The current μ (units of JᵀJ for identity scaling, dimensionless for the scaled forms).
    pub fn mu(&self) -> f64 {
        self.mu
    }

    /// Whether μ is at [`MU_MAX`] and cannot grow.
    pub fn at_max(&self) -> bool {
        self.mu >= MU_MAX
    }

    /// The step lowered the cost; `ratio` is actual / predicted reduction.
    pub fn accepted(&mut self, ratio: f64) {
        let factor = match self.law {
            // μ is fitted to the trust radius instead: no law.
            DampingLaw::TrustRegion => 1.0,
            DampingLaw::Eq6 => 1.0 / self.lambda,
            DampingLaw::Nielsen => {
                self.nu = 2.0;
                (1.0 - (2.0 * ratio - 1.0).powi(3)).max(1.0 / 3.0)
            }
        };
        self.mu = (self.mu * factor).clamp(MU_MIN, MU_MAX);
    }

    /// The step did not lower the cost.
    pub fn rejected(&mut self) {
        let factor = match self.law {
            DampingLaw::TrustRegion => 1.0,
            DampingLaw::Eq6 => self.lambda,
            DampingLaw::Nielsen => {
                let nu = self.nu;
                self.nu *= 2.0;
                nu
            }
        };
        self.mu = (self.mu * factor).clamp(MU_MIN, MU_MAX);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq6_law_and_clamp() {
        let mut d = Damping::new(0.001, DampingLaw::Eq6, 5.0);
        d.rejected();
        assert!((d.mu() - 0.005).abs() < 1e-18);
        d.accepted(0.5);
        d.accepted(1.0);
        assert!((d.mu() - 0.0002).abs() < 1e-18);
        for _ in 0..100 {
            d.accepted(1.0);
        }
        assert_eq!(d.mu(), MU_MIN);
        for _ in 0..100 {
            d.rejected();
        }
        assert_eq!(d.mu(), MU_MAX);
        assert!(d.at_max());
    }

    #[test]
    fn nielsen_law() {
        let mut d = Damping::new(1.0, DampingLaw::Nielsen, 5.0);
        // A perfect prediction (ρ = 1) divides by 3; ρ = ½ leaves μ unchanged.
        d.accepted(1.0);
        assert!((d.mu() - 1.0 / 3.0).abs() < 1e-15);
        d.accepted(0.5);
        assert!((d.mu() - 1.0 / 3.0).abs() < 1e-15);
        // Rejections grow μ by 2, 4, 8: ν doubles; an accepted step resets it.
        d.rejected();
        d.rejected();
        d.rejected();
        assert!((d.mu() - 64.0 / 3.0).abs() < 1e-12);
        d.accepted(0.0);
        assert!((d.mu() - 128.0 / 3.0).abs() < 1e-12);
        d.rejected();
        assert!((d.mu() - 256.0 / 3.0).abs() < 1e-12);
    }
}
