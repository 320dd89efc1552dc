//! The solver's settings, read from the TOML table of a job file.

use std::collections::BTreeMap;

use serde::Deserialize;

use robcal_sdk::{Error, Result};

/// Settings of [`crate::BoundedGaussNewton`].
///
/// Every key is optional; an empty text gives [`Settings::default`]. Unknown keys are rejected.
///
/// ```toml
/// max_iterations = 100
/// initial_radius = 100.0      # trust radius Δ₀, in residual units (see below)
/// max_radius = 1e10
/// mu = 1e-8                   # proximal damping μ, residual units² per parameter unit²
/// cost_tolerance = 1e-10      # stop when |Δcost| / cost ≤ this
/// step_tolerance = 1e-10      # stop when ‖Δx‖ ≤ this · (‖x‖ + this)
/// gradient_tolerance = 1e-10  # stop when ‖x − P(x − g)‖∞ ≤ this (projected gradient)
/// bound_tolerance = 1e-6      # this close to a bound = on it (snapped, reported active)
///
/// [bounds]                    # per parameter name, in the problem's internal units
/// "2.Tx" = [-5.0, 5.0]        # mm for lengths, rad for angles
/// "3.Rz" = [-0.01, 0.01]
/// ```
///
/// The trust region is ‖DΔx‖ ≤ Δ with D the column norms of the Jacobian, so ‖DΔx‖ is about
/// the change in the residuals a step may cause and Δ is in residual units (mm for position
/// residuals).
///
/// Bounds under `[bounds]` are in the problem's internal units (mm, rad — not the degrees of
/// the files) and combine with the problem's own bounds: the tighter one wins on each side.
/// `-inf`/`inf` (TOML `-inf`, `inf`) leave a side free.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// Largest number of iterations (accepted or rejected steps).
    pub max_iterations: usize,
    /// Initial trust radius Δ₀ (residual units, e.g. mm).
    pub initial_radius: f64,
    /// Largest trust radius (residual units).
    pub max_radius: f64,
    /// Proximal damping μ of the subproblem ½‖JΔx + r‖² + ½μ‖Δx‖²; keeps it strictly convex
    /// when J is rank-deficient. It vanishes at a fixed point, so it does not bias the optimum.
    pub mu: f64,
    /// Relative cost change |cost_k − cost_{k+1}| / cost_k below which the solver stops.
    pub cost_tolerance: f64,
    /// Relative step size ‖Δx‖ / (‖x‖ + tol) below which the solver stops.
    pub step_tolerance: f64,
    /// Max-norm of the projected gradient x − P(x − Jᵀr) below which the solver stops.
    pub gradient_tolerance: f64,
    /// Distance to a bound (parameter units, relative above 1) within which a step's end
    /// point is moved onto the bound (an interior-point step stops just short of it) and a
    /// parameter is reported in `Solution::active_bounds`.
    pub bound_tolerance: f64,
    /// Per-parameter bound overrides `[lo, hi]` by parameter name (internal units).
    pub bounds: BTreeMap<String, [f64; 2]>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            max_iterations: 100,
            initial_radius: 100.0,
            max_radius: 1e10,
            mu: 1e-8,
            cost_tolerance: 1e-10,
            step_tolerance: 1e-10,
            gradient_tolerance: 1e-10,
            bound_tolerance: 1e-6,
            bounds: BTreeMap::new(),
        }
    }
}

impl Settings {
    /// Parses and checks the settings from TOML text (empty text = defaults).
    pub fn from_toml(text: &str) -> Result<Self> {
        let settings: Settings = toml::from_str(text)
            .map_err(|e| Error::Config(format!("clarabel solver settings: {e}")))?;
        settings.validate()?;
        Ok(settings)
    }

    /// Checks that every value is in its range.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("initial_radius", self.initial_radius),
            ("max_radius", self.max_radius),
        ];
        for (key, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::Config(format!(
                    "clarabel solver settings: `{key}` = {value}, expected a finite number > 0"
                )));
            }
        }
        let nonnegative = [
            ("mu", self.mu),
            ("cost_tolerance", self.cost_tolerance),
            ("step_tolerance", self.step_tolerance),
            ("gradient_tolerance", self.gradient_tolerance),
            ("bound_tolerance", self.bound_tolerance),
        ];
        for (key, value) in nonnegative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Error::Config(format!(
                    "clarabel solver settings: `{key}` = {value}, expected a finite number ≥ 0"
                )));
            }
        }
        if self.max_iterations == 0 {
            return Err(Error::Config(
                "clarabel solver settings: `max_iterations` = 0, expected at least 1".into(),
            ));
        }
        if self.initial_radius > self.max_radius {
            return Err(Error::Config(format!(
                "clarabel solver settings: `initial_radius` = {} exceeds `max_radius` = {}",
                self.initial_radius, self.max_radius
            )));
        }
        for (name, [lo, hi]) in &self.bounds {
            if lo.is_nan() || hi.is_nan() || lo > hi {
                return Err(Error::Config(format!(
                    "clarabel solver settings: `bounds.\"{name}\"` = [{lo}, {hi}], expected \
                     [lower, upper] with lower ≤ upper"
                )));
            }
        }
        Ok(())
    }
}
