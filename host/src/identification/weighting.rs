//! How much each residual row counts: the points' stated σ weight their rows against each
//! other, and one scale σ_ref (stated, or estimated from the data) says what a unit of the
//! weighted rows is in mm — for the robust loss, the prior rows and the standard errors.
//!
//! A point's σ (file columns `sx,sy,sz`, or the device's stated uncertainty in the journal)
//! sets its rows' relative weight base/σ, base being the measurement σ of a point that states
//! none. Whether the stated σ are right in absolute terms is a question for the data: unless
//! `measurement_sigma` is given, σ_ref = f·base with the factor f estimated from the median
//! standardised residual (a device's stated σ rarely includes the robot's own repeatability).

use nalgebra::Vector3;
use robcal_sdk::kinematics::Chain;
use robcal_sdk::solver::TriangularFactor;

use super::Observation;
use super::options::{CalibrationOptions, Loss};
use super::setup::Setup;

/// Smallest scale σ_ref the data may give (mm per axis): no device resolves a nanometre, and
/// below it the residuals of an exact fit are the arithmetic's rounding, not noise.
pub const SCALE_FLOOR_MM: f64 = 1e-6;
/// Median of the χ distribution with 3 degrees of freedom: the median |z| of a 3-D standard
/// normal vector, to turn the median point residual into a per-axis σ.
const CHI3_MEDIAN: f64 = 1.538_172;

/// The scale of a calibration's residual rows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scale {
    /// σ_ref: the measurement σ per axis the weighted rows are expressed in (mm).
    pub sigma_ref: f64,
    /// The σ per axis of a point that states none, and the unit of the rows' relative weights
    /// base/σ (mm): the stated `measurement_sigma`, else the median σ the points state, else
    /// σ_ref itself.
    pub base: f64,
    /// σ_ref comes from the data (not from `measurement_sigma`).
    pub estimated: bool,
    /// Median σ per axis the points state (mm), when any does.
    pub stated_points: Option<f64>,
    /// σ_ref is to come from the data and no fit has estimated it yet (a 1 mm placeholder, or
    /// the points' stated median).
    pub provisional: bool,
}

impl Scale {
    /// The scale before any fit: `measurement_sigma` when stated; else the median of the points'
    /// own σ, to be multiplied by the factor the data give; else a 1 mm placeholder.
    pub fn initial(observations: &[Observation], measurement_sigma: Option<f64>) -> Scale {
        let mut own: Vec<f64> = observations
            .iter()
            .filter_map(|o| o.sigma.map(|s| s.norm() / 3f64.sqrt()))
            .collect();
        own.sort_by(f64::total_cmp);
        let stated_points = own.get(own.len() / 2).copied();
        let base = measurement_sigma.or(stated_points).unwrap_or(1.0);
        Scale {
            sigma_ref: base,
            base,
            estimated: measurement_sigma.is_none(),
            stated_points,
            provisional: measurement_sigma.is_none(),
        }
    }

    /// The scale and the robust weights a fit starts with, from linear least-squares steps of
    /// the rows at δ = `delta` over `free` (the parameters the data determine), reweighted by
    /// the loss a few times: each step D = −R⁺·Qᵀr from the weighted rows' triangular factor,
    /// every point's position residual (M − P) − J·D, the scale from their median as
    /// [`Scale::estimated`] takes it (a stated scale stays), each point's weight by the loss.
    /// No solve is needed: at the registration the errors are millimetres and the model nearly
    /// linear in them.
    pub fn linear_start(
        self,
        setup: &Setup<'_>,
        free: &[usize],
        delta: &[f64],
    ) -> anyhow::Result<(Scale, Vec<f64>)> {
        let observations = setup.observations;
        let mut scale = self;
        let mut weights = vec![1.0; observations.len()];
        for _ in 0..LINEAR_ROUNDS {
            let factor = setup
                .full_problem(&weights, &scale, delta, free, false)
                .start_factor()?;
            let residuals = linear_residuals(setup.chain, observations, &factor, free, delta);
            if scale.estimated {
                scale = Scale {
                    base: self.base,
                    ..self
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

    /// A point's σ per axis (mm) relative to which its rows are weighted.
    fn axis_sigma(&self, o: &Observation) -> Vector3<f64> {
        o.sigma.unwrap_or(Vector3::repeat(self.base))
    }

    /// The weight of orientation rows (mm per rad) in the problem: σ_base/σ_orientation when
    /// the orientation σ is stated, else the fixed `orientation_weight`.
    pub fn orientation_weight(&self, options: &CalibrationOptions) -> f64 {
        options
            .orientation_sigma
            .map_or(options.orientation_weight, |s| self.base / s)
    }

    /// Per point, the factors of its x, y, z rows (base/σ times √w, w its robust weight) and of
    /// its orientation rows (√w, times base/srot relative to [`Scale::orientation_weight`] for
    /// a point with its own orientation σ).
    pub fn row_weights(
        &self,
        observations: &[Observation],
        options: &CalibrationOptions,
        robust: &[f64],
    ) -> Vec<([f64; 3], f64)> {
        let orientation = self.orientation_weight(options);
        observations
            .iter()
            .zip(robust)
            .map(|(o, w)| {
                let s = self.axis_sigma(o);
                let r = w.sqrt();
                let rot = o
                    .rotation_sigma
                    .map_or(1.0, |s| self.base / s / orientation);
                ([0, 1, 2].map(|i| r * self.base / s[i]), r * rot)
            })
            .collect()
    }

    /// Per point, t = ‖(M − P)/σ‖/√3 at δ, σ the point's σ per axis times σ_ref/base.
    pub fn standardised(&self, chain: &Chain, delta: &[f64], obs: &[Observation]) -> Vec<f64> {
        let factor = self.sigma_ref / self.base;
        obs.iter()
            .map(|o| {
                let e = o.position.coords - chain.position(&o.joints, delta);
                e.component_div(&(self.axis_sigma(o) * factor)).norm() / 3f64.sqrt()
            })
            .collect()
    }

    /// The scale re-estimated from the residuals at δ (unchanged when stated): the median of
    /// ‖(M − P)/σ‖ over the points, as a per-axis factor on σ, its degrees of freedom reduced by
    /// `fitted` effective parameters. Without stated σ anywhere the rows' unit follows it.
    pub fn estimated(
        self,
        chain: &Chain,
        delta: &[f64],
        obs: &[Observation],
        fitted: f64,
    ) -> Scale {
        if !self.estimated {
            return self;
        }
        let residuals: Vec<Vector3<f64>> = obs
            .iter()
            .map(|o| o.position.coords - chain.position(&o.joints, delta))
            .collect();
        self.fitted_to(obs, &residuals, fitted)
    }

    /// The scale from the points' position residuals (mm): the median of ‖e/σ‖ as a per-axis
    /// factor on σ, its degrees of freedom reduced by `fitted` effective parameters.
    fn fitted_to(self, obs: &[Observation], residuals: &[Vector3<f64>], fitted: f64) -> Scale {
        let mut u: Vec<f64> = obs
            .iter()
            .zip(residuals)
            .map(|(o, e)| e.component_div(&self.axis_sigma(o)).norm() * self.base)
            .collect();
        u.sort_by(f64::total_cmp);
        let n = u.len();
        let median = if n % 2 == 1 {
            u[n / 2]
        } else {
            0.5 * (u[n / 2 - 1] + u[n / 2])
        };
        let m = 3.0 * n as f64;
        let dof = (m - fitted).max(1.0);
        let sigma_ref = (median / CHI3_MEDIAN * (m / dof).sqrt()).max(SCALE_FLOOR_MM);
        let base = if self.stated_points.is_some() {
            self.base
        } else {
            sigma_ref
        };
        Scale {
            sigma_ref,
            base,
            provisional: false,
            ..self
        }
    }
}

/// Most reweighted linear steps of [`Scale::linear_start`].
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
