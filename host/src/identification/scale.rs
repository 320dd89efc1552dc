//! The scale of a calibration's residual rows: the points' stated σ weight their rows against
//! each other (base/σ), and one σ_ref (stated, or estimated from the data) says what a unit of
//! the weighted rows is in mm.

use nalgebra::Vector3;
use robcal_sdk::kinematics::Chain;

use super::Observation;
use super::options::CalibrationOptions;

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

    /// A point's σ per axis (mm) relative to which its rows are weighted.
    pub fn axis_sigma(&self, o: &Observation) -> Vector3<f64> {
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
    pub fn fitted_to(self, obs: &[Observation], residuals: &[Vector3<f64>], fitted: f64) -> Scale {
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
