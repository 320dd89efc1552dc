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
//! [`super::candidates`] compares whole parameter sets by exact (nonlinear) k-fold held-out
//! error.
//!
//! [`Selection::min_singular_ratio`]: super::Selection::min_singular_ratio
//! [`Selection::max_prior_ratio`]: super::Selection::max_prior_ratio
//! [`Selection::assumed_mm`]: super::Selection::assumed_mm

pub mod cross_validation;
pub mod guard;
pub mod prior;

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
