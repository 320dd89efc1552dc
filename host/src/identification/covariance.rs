//! The covariance of a fit's free parameters from the triangular factor of its rows (prior
//! rows included), and how many of them the data (not the priors) determine.

use nalgebra::DMatrix;
use robcal_sdk::solver::{DEFAULT_RANK_TOLERANCE, TriangularFactor, unit_covariance};

/// (JᵀJ)⁺ of the free parameters (unit σ) from their rows' triangular factor.
pub fn unit_covariance_of(factor: &TriangularFactor) -> anyhow::Result<DMatrix<f64>> {
    Ok(unit_covariance(&factor.r, DEFAULT_RANK_TOLERANCE)?.matrix)
}

/// The number of parameters the data (not the priors) determine, Σ 1 − σ_post²/σ_prior² over
/// the `free` parameters with a prior plus one per parameter without, from their unit
/// covariance. A parameter held by its prior costs the residuals no degree of freedom.
pub fn effective_parameters(
    unit: &DMatrix<f64>,
    free: &[usize],
    priors: &[Option<f64>],
    sigma_ref: f64,
) -> f64 {
    free.iter()
        .enumerate()
        .map(|(k, &i)| match priors[i] {
            Some(p) => (1.0 - sigma_ref * sigma_ref * unit[(k, k)] / (p * p)).clamp(0.0, 1.0),
            None => 1.0,
        })
        .sum()
}
