//! The solver's settings, parsed from its TOML table.

use robcal_sdk::solver::{StoppingCriteria, parse_settings, require_open_interval};
use robcal_sdk::{Error, Result};

use crate::damping::{MU_MAX, MU_MIN};
use serde::Deserialize;

/// Name used for this component in error messages.
pub(crate) const COMPONENT: &str = "solver lm";

/// The open interval λ must lie in (Eq. 6).
pub const LAMBDA_RANGE: (f64, f64) = (2.5, 10.0);

/// The damping matrix D in JᵀJ + μD.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scaling {
    /// D = I, the paper's form. μ then carries the units of JᵀJ.
    #[default]
    Identity,
    /// D = diag(JᵀJ) (Marquardt): invariant to the parameters' units (mm vs rad). Diagonal
    /// entries below 10⁻¹² of the largest are raised to it so that D stays positive.
    Marquardt,
}

/// Settings of [`crate::LevenbergMarquardt`], the keys of its TOML table. Every key is optional.
///
/// ```toml
/// lambda = 5.0              # μ factor, 2.5 < λ < 10
/// mu0 = 0.001               # initial μ
/// scaling = "identity"      # or "marquardt"
/// max_iterations = 100
/// cost_tolerance = 1e-12    # relative cost decrease on an accepted step
/// step_tolerance = 1e-10    # ‖Δx‖ relative to ‖x‖
/// gradient_tolerance = 1e-10 # largest cosine between r and a Jacobian column
/// ```
/// A tolerance of 0 switches its test off. See [`robcal_sdk::solver::stopping`].
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LmSettings {
    /// Factor λ by which μ grows after a rejected and shrinks after an accepted step.
    pub lambda: f64,
    /// Initial damping μ₀ (Eq. 6: 0.001), within [[`MU_MIN`], [`MU_MAX`]].
    pub mu0: f64,
    /// Damping matrix D.
    pub scaling: Scaling,
    /// Iteration limit (each computed step counts, accepted or not).
    pub max_iterations: usize,
    /// Relative cost-change tolerance.
    pub cost_tolerance: f64,
    /// Relative step-size tolerance.
    pub step_tolerance: f64,
    /// Scaled-gradient tolerance.
    pub gradient_tolerance: f64,
}

impl Default for LmSettings {
    fn default() -> Self {
        let stop = StoppingCriteria::default();
        LmSettings {
            lambda: 5.0,
            mu0: 0.001,
            scaling: Scaling::Identity,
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
