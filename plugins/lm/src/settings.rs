//! The solver's settings, parsed from its TOML table.

use robcal_sdk::solver::{
    StoppingCriteria, parse_settings, require_open_interval, require_positive,
};
use robcal_sdk::{Error, Result};

use crate::damping::{DampingLaw, MU_MAX, MU_MIN};
use serde::Deserialize;

/// Name used for this component in error messages.
pub(crate) const COMPONENT: &str = "solver lm";

/// The open interval λ must lie in (Eq. 6).
pub const LAMBDA_RANGE: (f64, f64) = (2.5, 10.0);

/// The damping matrix D² in JᵀJ + μD², which also scales the step-size test ‖DΔx‖ ≤ xtol·‖Dx‖.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scaling {
    /// D² = I, the paper's form. μ then carries the units of JᵀJ, and a step mixes mm and rad
    /// as they come: a step that is right for the lengths can be far too long for the angles.
    Identity,
    /// D² = diag(JᵀJ) at the current point (Marquardt): invariant to the parameters' units.
    Marquardt,
    /// D² = the running maximum of diag(JᵀJ) over the accepted points (Moré, as MINPACK's
    /// `lmder`): unit-invariant like Marquardt's, and a column that shrinks on the way keeps its
    /// damping, so the damping cannot collapse along it.
    #[default]
    More,
}

/// Settings of [`crate::LevenbergMarquardt`], the keys of its TOML table. Every key is optional.
///
/// ```toml
/// scaling = "more"           # D²: "more" (default), "marquardt" or "identity"
/// damping = "trust-region"   # "trust-region" (default), "nielsen" or "eq6"
/// radius_factor = 100.0      # trust region: Δ₀ = radius_factor·‖Dx₀‖ (radius_factor if x₀ = 0)
/// lambda = 5.0               # μ factor of the Eq. 6 law, 2.5 < λ < 10
/// mu0 = 0.001                # initial μ of the "nielsen" and "eq6" laws (units of D²)
/// max_iterations = 500
/// cost_tolerance = 1e-12     # ftol: relative actual and predicted cost decrease
/// step_tolerance = 1e-10     # xtol: Δ (or ‖DΔx‖ for the μ laws) relative to ‖Dx‖
/// gradient_tolerance = 1e-10 # gtol: largest cosine between r and a Jacobian column
/// ```
/// A tolerance of 0 switches its test off. See [`robcal_sdk::solver::stopping`].
///
/// With the default trust region the solve is MINPACK's `lmder` on the normal equations. The
/// μ laws ("nielsen", "eq6") test the step itself: along an ill-conditioned valley (Meyer's
/// problem) their steps can fall below `step_tolerance` far from the minimum, which the trust
/// region's test on Δ cannot.
///
/// The paper's method (Eq. 6: D = I, μ₀ = 0.001, μ multiplied or divided by λ) is
/// `scaling = "identity"` with `damping = "eq6"`. It is not the default because with mm and
/// rad in one parameter vector μ·I damps the angles far less than the lengths: a tool offset
/// 200 mm off nominal then takes more than 100 iterations, and the step-size test ends exact
/// fits early (10⁻⁴ mm instead of 10⁻⁹ mm).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LmSettings {
    /// Damping matrix D².
    pub scaling: Scaling,
    /// How the damping adapts to the steps.
    pub damping: DampingLaw,
    /// Initial trust radius Δ₀ relative to ‖Dx₀‖ (MINPACK's `factor`); used by
    /// [`DampingLaw::TrustRegion`] only.
    pub radius_factor: f64,
    /// Factor λ by which the Eq. 6 law grows μ after a rejected and shrinks it after an accepted
    /// step (unused by the Nielsen law).
    pub lambda: f64,
    /// Initial damping μ₀ (Eq. 6: 0.001), within [[`MU_MIN`], [`MU_MAX`]].
    pub mu0: f64,
    /// Iteration limit (each computed step counts, accepted or not).
    pub max_iterations: usize,
    /// Relative cost-change tolerance (`ftol`).
    pub cost_tolerance: f64,
    /// Relative scaled step-size tolerance (`xtol`).
    pub step_tolerance: f64,
    /// Scaled-gradient tolerance (`gtol`).
    pub gradient_tolerance: f64,
}

impl Default for LmSettings {
    fn default() -> Self {
        let stop = StoppingCriteria::default();
        LmSettings {
            scaling: Scaling::default(),
            damping: DampingLaw::default(),
            radius_factor: 100.0,
            lambda: 5.0,
            mu0: 0.001,
            max_iterations: stop.max_iterations,
            cost_tolerance: stop.cost_tolerance,
            step_tolerance: stop.step_tolerance,
            gradient_tolerance: stop.gradient_tolerance,
        }
    }
}

impl LmSettings {
    /// Parses the TOML table in `text` (empty = defaults) and validates it.
    pub fn parse(text: &str) -> Result<Self> {
        let settings: LmSettings = parse_settings(text, COMPONENT)?;
        settings.validate()?;
        Ok(settings)
    }

    /// Checks every value; the error names the key and the accepted range.
    pub fn validate(&self) -> Result<()> {
        require_open_interval(
            COMPONENT,
            "lambda",
            self.lambda,
            LAMBDA_RANGE.0,
            LAMBDA_RANGE.1,
        )?;
        if !(MU_MIN..=MU_MAX).contains(&self.mu0) {
            return Err(Error::Config(format!(
                "settings of {COMPONENT}: `mu0` = {} is outside [{MU_MIN:e}, {MU_MAX:e}]",
                self.mu0
            )));
        }
        require_positive(COMPONENT, "radius_factor", self.radius_factor)?;
        self.stopping().validate(COMPONENT)
    }

    /// The stopping criteria these settings describe.
    pub fn stopping(&self) -> StoppingCriteria {
        StoppingCriteria {
            max_iterations: self.max_iterations,
            cost_tolerance: self.cost_tolerance,
            step_tolerance: self.step_tolerance,
            gradient_tolerance: self.gradient_tolerance,
        }
    }
}
