//! The bounds of a model's numbers: the largest length and angle accepted, and a prior σ's
//! check.

use toml::Spanned;

use super::ModelError;
use super::error::Source;

/// Largest magnitude accepted for a length in a model (mm): 100 m, beyond any robot.
pub const MAX_LENGTH_MM: f64 = 1e5;
/// Largest magnitude accepted for an angle in a model (deg).
pub const MAX_ANGLE_DEG: f64 = 1e4;

/// The largest magnitude accepted for a value in `unit` ("mm" or "deg").
pub(super) fn max_magnitude(unit: &str) -> f64 {
    if unit == "deg" {
        MAX_ANGLE_DEG
    } else {
        MAX_LENGTH_MM
    }
}

/// A prior standard deviation: finite and positive (mm or deg).
pub(super) fn prior_sigma(
    src: &Source<'_>,
    v: &Spanned<f64>,
    unit: &str,
) -> Result<f64, ModelError> {
    let x = *v.get_ref();
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(src.error(
            v.span(),
            format!("prior σ is {x}, expected a positive number ({unit})"),
        ))
    }
}
