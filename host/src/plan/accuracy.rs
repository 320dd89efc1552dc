//! Predicted accuracy before anything is measured: the calibrated model's position error at
//! evaluation poses from the plan's Jacobian and the device's noise (parameter covariance
//! σ²(JᵀJ)⁻¹ propagated to the TCP), and the error the directions the plan leaves unidentified
//! can still cause, for stated prior error magnitudes.

use nalgebra::{DMatrix, DVector};
use robcal_sdk::kinematics::Chain;

use super::design::position_jacobian;
use crate::identification::selection::fits_direction;

/// What a plan predicts for one region (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PredictedAccuracy {
    /// Directions the identification's rule fits (see [`fits_direction`]).
    pub rank: usize,
    /// Error parameters.
    pub parameters: usize,
    /// Mean over the evaluation poses of the RMS position error from measurement noise.
    pub noise_mean_mm: f64,
    /// Largest of those.
    pub noise_max_mm: f64,
    /// Mean over the evaluation poses of the RMS position error the unidentified directions
    /// can cause for the prior magnitudes.
    pub unidentified_mean_mm: f64,
    /// Largest of those.
    pub unidentified_max_mm: f64,
}

/// Predicts the accuracy of calibrating on model joints `calibration` and evaluating at
/// `evaluation`, for position noise `noise_mm` (3-D RMS) and prior error magnitudes `prior`
/// (per error parameter, mm / rad); `guard` is the identification's numerical guard.
pub fn predict(
    chain: &Chain,
    calibration: &[Vec<f64>],
    evaluation: &[Vec<f64>],
    noise_mm: f64,
    prior: &[f64],
    guard: f64,
) -> PredictedAccuracy {
    let n = chain.error_parameter_count();
    let mut j = DMatrix::zeros(3 * calibration.len(), n);
    for (i, q) in calibration.iter().enumerate() {
        j.view_mut((3 * i, 0), (3, n))
            .copy_from(&position_jacobian(chain, q));
    }
    // Unit-norm columns, as the identification's rank decision sees them.
    let norms: Vec<f64> = (0..n).map(|c| j.column(c).norm()).collect();
    let scale = DVector::from_iterator(
        n,
        norms.iter().map(|v| if *v > 0.0 { 1.0 / v } else { 0.0 }),
    );
    let js = &j * DMatrix::from_diagonal(&scale);
    let svd = js.svd(false, true);
    let v_t = svd.v_t.expect("V requested");
    let max = svd.singular_values.max();
    let sigma = noise_mm / 3f64.sqrt();
    let prior_scaled = DMatrix::from_diagonal(&DVector::from_iterator(
        n,
        prior
            .iter()
            .zip(&norms)
            .map(|(p, norm)| (p * norm) * (p * norm)),
    ));
    // The identification's rule: a direction is fitted when it clears the guard and the noise
    // determines it better than the prior error along it.
    let keep: Vec<usize> = (0..svd.singular_values.len())
        .filter(|&k| {
            let v = v_t.row(k).transpose();
            let along = (v.transpose() * &prior_scaled * &v)[(0, 0)];
            fits_direction(svd.singular_values[k], max, sigma * sigma, along, guard)
        })
        .collect();
    // Covariance of the scaled parameters and the projector on the unidentified directions.
    let mut covariance = DMatrix::zeros(n, n);
    let mut identified = DMatrix::zeros(n, n);
    for &k in &keep {
        let v = v_t.row(k).transpose();
        let s = svd.singular_values[k];
        covariance += &v * v.transpose() * (sigma * sigma / (s * s));
        identified += &v * v.transpose();
    }
    let null = DMatrix::identity(n, n) - identified;
    let leak = &null * prior_scaled * null.transpose();
    let (mut noise, mut unidentified) = (Vec::new(), Vec::new());
    for q in evaluation {
        let je = position_jacobian(chain, q) * DMatrix::from_diagonal(&scale);
        noise.push((&je * &covariance * je.transpose()).trace().max(0.0).sqrt());
        unidentified.push((&je * &leak * je.transpose()).trace().max(0.0).sqrt());
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let max_of = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max);
    PredictedAccuracy {
        rank: keep.len(),
        parameters: n,
        noise_mean_mm: mean(&noise),
        noise_max_mm: max_of(&noise),
        unidentified_mean_mm: mean(&unidentified),
        unidentified_max_mm: max_of(&unidentified),
    }
}

/// Prior magnitudes per error parameter of `chain` (mm / rad) from one length (mm) and one
/// angle (deg).
pub fn prior_magnitudes(chain: &Chain, length_mm: f64, angle_deg: f64) -> Vec<f64> {
    chain
        .error_parameters()
        .iter()
        .map(|p| {
            if p.kind.is_rotation() {
                angle_deg.to_radians()
            } else {
                length_mm
            }
        })
        .collect()
}
