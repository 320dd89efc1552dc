//! How much each residual row counts: the points' stated σ weight their rows against each
//! other, and one scale σ_ref (stated, or estimated from the data) says what a unit of the
//! weighted rows is in mm — for the robust loss, the prior rows and the standard errors.
//!
//! A point's σ (file columns `sx,sy,sz`, or the device's stated uncertainty in the journal)
//! sets its rows' relative weight base/σ, base being the measurement σ of a point that states
//! none. Whether the stated σ are right in absolute terms is a question for the data: unless
//! `measurement_sigma` is given, σ_ref = f·base with the factor f estimated from the median
//! standardised residual (a device's stated σ rarely includes the robot's own repeatability).
//!
//! The scale itself is [`super::scale`]; here, the linear steps that start a fit with a scale
//! and robust weights, and the robust weight of a point.

use nalgebra::Vector3;
use robcal_sdk::kinematics::Chain;
use robcal_sdk::solver::TriangularFactor;

use super::Observation;
use super::options::Loss;
use super::scale::Scale;
use super::setup::Setup;

/// The scale and the robust weights a fit starts with, from linear least-squares steps of
/// the rows at δ = `delta` over `free` (the parameters the data determine), reweighted by
/// the loss a few times: each step D = −R⁺·Qᵀr from the weighted rows' triangular factor,
/// every point's position residual (M − P) − J·D, the scale from their median as
/// [`Scale::estimated`] takes it (a stated scale stays), each point's weight by the loss.
/// No solve is needed: at the registration the errors are millimetres and the model nearly
/// linear in them.
pub fn linear_start(
    start: Scale,
    setup: &Setup<'_>,
    free: &[usize],
    delta: &[f64],
) -> anyhow::Result<(Scale, Vec<f64>)> {
    let observations = setup.observations;
    let mut scale = start;
    let mut weights = vec![1.0; observations.len()];
    for _ in 0..LINEAR_ROUNDS {
        let factor = setup
            .full_problem(&weights, &scale, delta, free, false)
            .start_factor()?;
        let residuals = linear_residuals(setup.chain, observations, &factor, free, delta);
        if scale.estimated {
            scale = Scale {
                base: start.base,
                ..start
            }
            .fitted_to(observations, &residuals, free.len() as f64);
        }
        let ratio = scale.sigma_ref / scale.base;
        let mut changed = 0.0f64;
        for ((w, o), e) in weights.iter_mut().zip(observations).zip(&residuals) {
            let t = e.component_div(&(scale.axis_sigma(o) * ratio)).norm() / 3f64.sqrt();
            let new = robust_weight(t, setup.options.loss, setup.options.outlier_threshold);
            changed = changed.max((new - *w).abs());
            *w = new;
        }
        if changed <= 1e-2 {
            break;
        }
    }
    Ok((scale, weights))
}

/// Most reweighted linear steps of [`linear_start`].
const LINEAR_ROUNDS: usize = 5;

/// Per point, the position residual (M − P) − J·D (mm) after the linear least-squares step D of
/// the rows in `factor` over `free`, at δ = `delta`.
fn linear_residuals(
    chain: &Chain,
    observations: &[Observation],
    factor: &TriangularFactor,
    free: &[usize],
    delta: &[f64],
) -> Vec<Vector3<f64>> {
    let d = factor
        .r
        .clone()
        .svd(true, true)
        .solve(&(-&factor.qtr), 1e-12)
        .unwrap_or_else(|_| nalgebra::DVector::zeros(free.len()));
    let mut step = nalgebra::DVector::zeros(delta.len());
    for (k, &i) in free.iter().enumerate() {
        step[i] = d[k];
    }
    observations
        .iter()
        .map(|o| {
            let (pose, jac) = chain.parameter_jacobian(&o.joints, delta);
            o.position.coords - pose.translation.vector - jac.rows(0, 3) * &step
        })
        .collect()
}

/// The robust weight of a point with standardised residual `t`: 1 for squared loss; for Huber
/// 1 up to k, k/t beyond, and 0 (left out of the fit) above `outlier_threshold`.
pub fn robust_weight(t: f64, loss: Loss, outlier_threshold: f64) -> f64 {
    match loss {
        Loss::Squared => 1.0,
        Loss::Huber(_) if t > outlier_threshold => 0.0,
        Loss::Huber(k) if t <= k => 1.0,
        Loss::Huber(k) => k / t,
    }
}
