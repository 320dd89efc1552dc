//! Which error parameters a calibration fits, by one rule:
//!
//! 1. **Numerical guard** ([`guard`]): walking the parameters in the order of preference
//!    (tool point, joint offsets, link parameters, base, or the robot TOML's
//!    `representatives`), a parameter is kept when it adds a direction whose relative singular
//!    value (unit-scaled columns of the triangular factor, prior rows included) is at least
//!    [`Selection::min_singular_ratio`]. Far below any direction real data determine, this
//!    only removes what no data could: parameters that always move the TCP together.
//! 2. **A parameter with a prior** stays in the MAP fit, its prior holding it where the data
//!    are weak, unless its posterior σ is not below [`Selection::max_prior_ratio`] × its prior
//!    σ ([`prior`]): the data then inform it no more than its prior did.
//! 3. **A parameter without a prior** is judged by k-fold cross-validation
//!    ([`cross_validation`]), the rows linearised at the start and again at the fit, each
//!    fold's rows taken out of the normal equations, a backward search. One the data determine
//!    to better than the error magnitude assumed for it ([`Selection::assumed_mm`],
//!    `assumed_deg`: what the planner and `analyze` assume) is fitted unless leaving it at its
//!    start value lowers the held-out error by more than one standard error — the base
//!    placement and the tool point (the registration) always; one they determine less well
//!    only when fitting it lowers the held-out error by that much. Noise-free data keep every direction; noisy data lose the ones whose
//!    noise would cost more than the error they remove, and near-degenerate data (one tool
//!    orientation, joints rounded) the ones whose fitted values would run off by metres where
//!    the held-out points cannot see them.
//!
//! [`candidates`] compares whole parameter sets by exact (nonlinear) k-fold held-out error.

pub mod candidates;
pub mod cross_validation;
pub mod guard;
pub mod preference;
pub mod prior;

use serde::Serialize;

pub use candidates::{Candidate, CandidateComparison, SelectMode};
pub use cross_validation::CrossValidation;
pub use guard::{DEFAULT_MIN_SINGULAR_RATIO, Guarded};

/// Default of [`Selection::max_prior_ratio`]: only a parameter the data do not inform at all
/// stays at nominal. A parameter the prior holds costs the fit nothing, while fixing one the
/// data inform a little moves its share of an observed combination onto parameters whose
/// priors then pull the wrong way (on a fixed-orientation IRB2000 set, 0.9 made the MAP fit's
/// held-out error worse than least squares').
pub const DEFAULT_MAX_PRIOR_RATIO: f64 = 1.0;
/// Default of [`Selection::folds`]: up to 100 points, every point is a fold of its own
/// (leave-one-out), so the test on the per-fold differences has a sample per point.
pub const DEFAULT_FOLDS: usize = 100;

/// Default of [`Selection::assumed_mm`] and of `[plan] prior_mm`: 1 mm, as the virtual cell
/// draws an IRB2000-class arm's length errors.
pub const DEFAULT_ASSUMED_MM: f64 = 1.0;
/// Default of [`Selection::assumed_deg`] and of `[plan] prior_deg`: 0.3°, as the virtual cell
/// draws its angle errors. On synthetic IRB2000 sets with such errors (8 seeds, model error at
/// poses tilted up to 30°) the rule fitted 12 noisy poses to 0.222 mm where 0.1° gave 0.250
/// (every parameter fitted: 0.240), and 27 poses to 0.0489 mm either way (all: 0.0494).
pub const DEFAULT_ASSUMED_DEG: f64 = 0.3;

/// Which directions a calibration fits (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Selection {
    /// The numerical guard: a parameter is left out when it adds a direction whose relative
    /// singular value (columns scaled to unit norm, prior rows included) is below this.
    pub min_singular_ratio: f64,
    /// A parameter with a prior is fitted only when its posterior standard error is below
    /// this fraction of its prior σ.
    pub max_prior_ratio: f64,
    /// Folds of the cross-validation that decides the parameters without a prior (fewer
    /// points: one fold each); 0 fits every parameter the guard keeps (a set named by the user:
    /// `--refit`, a candidate set).
    pub folds: usize,
    /// Error magnitude assumed for a length parameter without a prior (mm), as the planner and
    /// `analyze` assume it: one the data determine less well than this is fitted only when the
    /// cross-validation shows that it lowers the held-out error.
    pub assumed_mm: f64,
    /// The same for an angle parameter (deg).
    pub assumed_deg: f64,
}

impl Default for Selection {
    fn default() -> Self {
        Selection {
            min_singular_ratio: DEFAULT_MIN_SINGULAR_RATIO,
            max_prior_ratio: DEFAULT_MAX_PRIOR_RATIO,
            folds: DEFAULT_FOLDS,
            assumed_mm: DEFAULT_ASSUMED_MM,
            assumed_deg: DEFAULT_ASSUMED_DEG,
        }
    }
}

impl Selection {
    /// The rule in words, with its figures, for the output of every command.
    pub fn statement(&self) -> String {
        let data = if self.folds > 0 {
            format!(
                "without a prior: when the data determine it to better than {} mm / {}° (standard error), unless {}-fold cross-validation (one point a fold up to {2} points) shows that leaving it out lowers the held-out error by more than one standard error; determined less well, only when it shows that fitting it lowers the held-out error by that much",
                self.assumed_mm, self.assumed_deg, self.folds
            )
        } else {
            "without a prior: whenever the guard keeps it (a named set)".to_string()
        };
        format!(
            "selection: a parameter is fitted {data}; with a prior: when its posterior σ < {} × prior σ; numerical guard: relative singular value ≥ {:e} (min_singular_ratio)",
            self.max_prior_ratio, self.min_singular_ratio
        )
    }

    /// The error magnitude assumed for a parameter of `kind` without a prior (internal units:
    /// mm or rad).
    pub fn assumed(&self, kind: robcal_sdk::kinematics::StepKind) -> f64 {
        if kind.is_rotation() {
            self.assumed_deg.to_radians()
        } else {
            self.assumed_mm
        }
    }
}

/// The rule for one direction of a pose set before anything is measured (unit-scaled columns):
/// the direction of singular value `s` (the largest `s_max`) is fitted when it clears the
/// numerical guard and the noise would determine it better than the error assumed along it,
/// σ²/s² < `prior_variance` (σ² = `noise_variance` per row).
pub fn fits_direction(
    s: f64,
    s_max: f64,
    noise_variance: f64,
    prior_variance: f64,
    guard: f64,
) -> bool {
    s >= guard * s_max && noise_variance < prior_variance * s * s
}

/// A parameter the selection left at its start value, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DroppedParameter {
    /// `<link>.<step>`.
    pub name: String,
    /// The criterion it failed, with the figures.
    pub reason: String,
}
