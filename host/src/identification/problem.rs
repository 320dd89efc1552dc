//! The least-squares problem of Eqs. 4–5 handed to a solver plugin.

use nalgebra::DMatrix;
use robcal_sdk::kinematics::{Chain, ErrorParameter, so3_right_jacobian_inverse};
use robcal_sdk::{Evaluation, Problem};

use super::Observation;

/// The identification problem: residuals ΔP = M − P(q; δ) (Eq. 4) over all observations, and
/// the Jacobian of Eq. 5 from the analytic kinematics. The solver's x holds the *free* error
/// parameters; the others stay at their starting values (see [`IdentificationProblem::restrict`]).
///
/// Each point's rows are multiplied by its weight ([`IdentificationProblem::with_weights`]:
/// σ_ref/σ per axis times the robust-loss factor), and each error parameter with a prior σ_p
/// adds a Tikhonov row σ_ref·δ/σ_p after the data rows ([`IdentificationProblem::with_priors`]),
/// so the cost is the MAP objective in the residual units (mm) whichever solver minimises it.
pub struct IdentificationProblem<'a> {
    chain: &'a Chain,
    observations: &'a [Observation],
    parameters: Vec<ErrorParameter>,
    /// Full δ (internal units); the free entries are overwritten by the solver's x.
    start: Vec<f64>,
    bounds: Vec<(f64, f64)>,
    /// Indices into δ of the parameters the solver moves.
    free: Vec<usize>,
    /// Weight of orientation residuals (mm per rad).
    orientation_weight: f64,
    /// Per observation, the factor of its position rows (x, y, z) and of its orientation rows.
    weights: Vec<([f64; 3], f64)>,
    /// Per error parameter, σ_ref/σ_prior (1/internal unit) or `None` for no prior row.
    prior_rows: Vec<Option<f64>>,
}

impl<'a> IdentificationProblem<'a> {
    /// A problem over `observations` for every identified parameter of `chain`, starting at
    /// `start` (δ, internal units), with per-parameter `bounds` (empty = unbounded).
    pub fn new(
        chain: &'a Chain,
        observations: &'a [Observation],
        start: Vec<f64>,
        bounds: Vec<(f64, f64)>,
        orientation_weight: f64,
    ) -> Self {
        let parameters = chain.error_parameters();
        let n = parameters.len();
        let bounds = if bounds.len() == n {
            bounds
        } else {
            vec![(f64::NEG_INFINITY, f64::INFINITY); n]
        };
        IdentificationProblem {
            chain,
            observations,
            parameters,
            start,
            bounds,
            free: (0..n).collect(),
            orientation_weight,
            weights: vec![([1.0; 3], 1.0); observations.len()],
            prior_rows: vec![None; n],
        }
    }

    /// Per observation, the factors of its x, y, z rows and of its orientation rows.
    ///
    /// # Panics
    /// When `weights` is not one entry per observation.
    pub fn with_weights(mut self, weights: Vec<([f64; 3], f64)>) -> Self {
        assert_eq!(
            weights.len(),
            self.observations.len(),
            "one weight per point"
        );
        self.weights = weights;
        self
    }

    /// Adds a prior row σ_ref·δᵢ/σᵢ for each parameter with a prior σᵢ (internal units);
    /// `sigma_ref` (mm) is the measurement σ the data rows are scaled to.
    pub fn with_priors(mut self, priors: &[Option<f64>], sigma_ref: f64) -> Self {
        self.prior_rows = (0..self.parameters.len())
            .map(|i| priors.get(i).copied().flatten().map(|p| sigma_ref / p))
            .collect();
        self
    }

    /// Number of prior rows (after the data rows).
    pub fn prior_count(&self) -> usize {
        self.prior_rows.iter().flatten().count()
    }

    /// Lets the solver move only the parameters at `free` (indices into δ).
    pub fn restrict(mut self, free: Vec<usize>) -> Self {
        self.free = free;
        self
    }

    /// The full δ for the free values `x`.
    pub fn full_delta(&self, x: &[f64]) -> Vec<f64> {
        let mut delta = self.start.clone();
        for (&i, v) in self.free.iter().zip(x) {
            delta[i] = *v;
        }
        delta
    }

    /// Number of data rows (3 per point, 6 with orientation).
    pub fn data_count(&self) -> usize {
        self.observations
            .iter()
            .map(|o| if o.orientation.is_some() { 6 } else { 3 })
            .sum()
    }

    /// Number of residual rows the problem produces: data rows, then prior rows.
    pub fn residual_count(&self) -> usize {
        self.data_count() + self.prior_count()
    }

    /// Residuals and the Jacobian with respect to every error parameter, at the full δ.
    pub fn evaluate_at(&self, delta: &[f64]) -> Evaluation {
        let m = self.residual_count();
        let n = self.parameters.len();
        let mut residuals = Vec::with_capacity(m);
        let mut jacobian = DMatrix::zeros(m, n);
        let mut row = 0;
        for (obs, (w, w_rot)) in self.observations.iter().zip(&self.weights) {
            let (pose, jac) = self.chain.parameter_jacobian(&obs.joints, delta);
            let p = pose.translation.vector;
            for axis in 0..3 {
                residuals.push(w[axis] * (obs.position[axis] - p[axis]));
                for j in 0..n {
                    jacobian[(row + axis, j)] = -w[axis] * jac[(axis, j)];
                }
            }
            row += 3;
            if let Some(measured) = obs.orientation {
                let err = (measured * pose.rotation.inverse()).scaled_axis();
                let k = self.orientation_weight * w_rot;
                // Exact to first order at any residual size, so the solver's predicted
                // reduction matches the real one near the optimum.
                let turn = so3_right_jacobian_inverse(&err) * jac.fixed_rows::<3>(3);
                for axis in 0..3 {
                    residuals.push(k * err[axis]);
                    for j in 0..n {
                        jacobian[(row + axis, j)] = -k * turn[(axis, j)];
                    }
                }
                row += 3;
            }
        }
        for (i, p) in self.prior_rows.iter().enumerate() {
            if let Some(scale) = p {
                residuals.push(scale * delta[i]);
                jacobian[(row, i)] = *scale;
                row += 1;
            }
        }
        Evaluation {
            residuals,
            jacobian,
        }
    }
}

impl Problem for IdentificationProblem<'_> {
    fn parameter_names(&self) -> Vec<String> {
        self.free
            .iter()
            .map(|&i| self.parameters[i].name.clone())
            .collect()
    }

    fn initial(&self) -> Vec<f64> {
        self.free.iter().map(|&i| self.start[i]).collect()
    }

    fn bounds(&self) -> Vec<(f64, f64)> {
        self.free.iter().map(|&i| self.bounds[i]).collect()
    }

    fn evaluate(&mut self, x: &[f64]) -> robcal_sdk::Result<Evaluation> {
        if x.len() != self.free.len() || x.iter().any(|v| !v.is_finite()) {
            return Err(robcal_sdk::Error::Invalid(format!(
                "solver asked for the residuals at a vector of {} values (expected {} finite values)",
                x.len(),
                self.free.len()
            )));
        }
        let full = self.evaluate_at(&self.full_delta(x));
        Ok(Evaluation {
            residuals: full.residuals,
            jacobian: full.jacobian.select_columns(&self.free),
        })
    }
}
