//! What a fit says about its parameters: the posterior covariance from the triangular factor
//! of the rows at the solution (prior rows included), standard errors, correlations, how much
//! the data (not the prior) determined each parameter, and the points that stand out.

use nalgebra::DMatrix;
use robcal_sdk::kinematics::{ParameterClass, ParameterRole};

use super::covariance::unit_covariance_of;
use super::options::Loss;
use super::position_errors;
use super::result::{COMPLIANCE_UNIT, Correlation, CorrelationMatrix, Outlier, ParameterResult};
use super::setup::Setup;
use super::solve::Fit;

/// The posterior of a fit over its free parameters.
#[derive(Debug, Clone)]
pub struct Posterior {
    /// Covariance of the free parameters, σ_ref²·(JᵀJ)⁻¹ with the prior rows (internal units²).
    pub covariance: DMatrix<f64>,
    /// σ̂ = √(‖r_data‖²/(m − n_free)) of the weighted data rows (mm).
    pub sigma: f64,
    /// Pairs with |ρ| ≥ 0.9, largest first.
    pub correlations: Vec<Correlation>,
    /// Every free parameter's correlation with every other.
    pub correlation_matrix: CorrelationMatrix,
    /// Per free parameter, its largest |ρ| with another.
    max_rho: Vec<f64>,
}

impl Posterior {
    /// The posterior of `fit` over `free` (indices into δ).
    pub fn of(setup: &Setup<'_>, fit: &Fit, free: &[usize]) -> anyhow::Result<Posterior> {
        let problem = setup.full_problem(&fit.robust, &fit.scale, &fit.delta, free, true);
        let data_rows = problem.data_count();
        let factor = problem.start_factor()?;
        let prior_ss: f64 = setup
            .priors
            .iter()
            .zip(&fit.delta)
            .filter_map(|(p, d)| p.map(|p| (fit.scale.sigma_ref * d / p).powi(2)))
            .sum();
        let data_ss = (factor.residual_ss - prior_ss).max(0.0);
        let sigma = (data_ss / (data_rows as f64 - free.len() as f64).max(1.0)).sqrt();
        let covariance = unit_covariance_of(&factor)? * fit.scale.sigma_ref.powi(2);
        let k = free.len();
        let rho = DMatrix::from_fn(k, k, |a, b| {
            let d = (covariance[(a, a)] * covariance[(b, b)]).sqrt();
            match (a == b, d > 0.0) {
                (true, _) => 1.0,
                (false, true) => covariance[(a, b)] / d,
                (false, false) => 0.0,
            }
        });
        let mut correlations = Vec::new();
        let mut max_rho = vec![0.0f64; k];
        for a in 0..k {
            for b in a + 1..k {
                let r = rho[(a, b)];
                max_rho[a] = max_rho[a].max(r.abs());
                max_rho[b] = max_rho[b].max(r.abs());
                if r.abs() >= 0.9 {
                    correlations.push(Correlation {
                        parameters: [setup.names[free[a]].clone(), setup.names[free[b]].clone()],
                        rho: r,
                    });
                }
            }
        }
        correlations.sort_by(|x, y| y.rho.abs().total_cmp(&x.rho.abs()));
        Ok(Posterior {
            covariance,
            sigma,
            correlations,
            correlation_matrix: CorrelationMatrix {
                parameters: free.iter().map(|&i| setup.names[i].clone()).collect(),
                rho: (0..k)
                    .map(|a| (0..k).map(|b| rho[(a, b)]).collect())
                    .collect(),
            },
            max_rho,
        })
    }

    /// Per error parameter, in file units: δ of `fit`, its standard error when free, the
    /// prior, the data's share, and the flags.
    pub fn parameters(&self, setup: &Setup<'_>, fit: &Fit, free: &[usize]) -> Vec<ParameterResult> {
        let delta = &fit.delta;
        let active: Vec<usize> = fit
            .solution
            .active_bounds
            .iter()
            .filter_map(|&k| free.get(k).copied())
            .collect();
        let roles = ParameterRole::of(setup.chain);
        setup
            .chain
            .error_parameters()
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let compliance = p.class == ParameterClass::Compliance;
                let scale = if p.kind.is_rotation() && !compliance {
                    180.0 / std::f64::consts::PI
                } else {
                    1.0
                };
                let (lo, hi) = setup.bounds[i];
                let tol = 1e-9 * (1.0 + delta[i].abs());
                let k = free.iter().position(|&f| f == i);
                let std_error = k.map(|k| self.covariance[(k, k)].max(0.0).sqrt());
                let data_informed = match (std_error, setup.priors[i]) {
                    (Some(s), Some(prior)) => Some(1.0 - (s / prior).powi(2)),
                    _ => None,
                };
                ParameterResult {
                    name: p.name.clone(),
                    role: roles[i],
                    unit: if compliance {
                        COMPLIANCE_UNIT.into()
                    } else if p.kind.is_rotation() {
                        "deg".into()
                    } else {
                        "mm".into()
                    },
                    nominal: p.nominal * scale,
                    delta: delta[i] * scale,
                    std_error: std_error.map(|e| e * scale),
                    identifiable: k.is_some(),
                    at_bound: active.contains(&i)
                        || (delta[i] - lo).abs() <= tol
                        || (hi - delta[i]).abs() <= tol,
                    prior: setup.priors[i].map(|s| s * scale),
                    data_informed,
                    weak: k.is_some_and(|k| self.max_rho[k] >= 0.99)
                        || data_informed.is_some_and(|f| f < 0.5),
                }
            })
            .collect()
    }
}

/// The points of `fit` whose standardised residual exceeds the outlier threshold: left out of
/// the fit under the Huber loss (their weight is 0), kept in it under squared loss.
pub fn outliers(setup: &Setup<'_>, fit: &Fit) -> Vec<Outlier> {
    let obs = setup.observations;
    let t = fit.scale.standardised(setup.chain, &fit.delta, obs);
    let errors = position_errors(setup.chain, &fit.delta, obs);
    let left_out = matches!(setup.options.loss, Loss::Huber(_));
    t.iter()
        .enumerate()
        .filter(|(_, ti)| **ti > setup.options.outlier_threshold)
        .map(|(i, ti)| Outlier {
            index: i,
            line: obs[i].line,
            residual_mm: errors[i],
            standardised: *ti,
            left_out: left_out && fit.robust[i] == 0.0,
        })
        .collect()
}
