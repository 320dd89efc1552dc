//! The least-squares problem of Eqs. 4–5 handed to a solver plugin.

use nalgebra::DMatrix;
use robcal_sdk::kinematics::{Chain, ErrorParameter};
use robcal_sdk::{Evaluation, Problem};

use super::Observation;

/// The identification problem: residuals ΔP = M − P(q; δ) (Eq. 4) over all observations, and
/// the Jacobian of Eq. 5 from the analytic kinematics. The solver's x holds the *free* error
/// parameters; the others stay at their starting values (see [`IdentificationProblem::restrict`]).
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
        }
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

    /// Number of residual rows the problem produces.
    pub fn residual_count(&self) -> usize {
        self.observations
            .iter()
            .map(|o| if o.orientation.is_some() { 6 } else { 3 })
            .sum()
    }

    /// Residuals and the Jacobian with respect to every error parameter, at the full δ.
    pub fn evaluate_at(&self, delta: &[f64]) -> Evaluation {
        let m = self.residual_count();
        let n = self.parameters.len();
        let mut residuals = Vec::with_capacity(m);
        let mut jacobian = DMatrix::zeros(m, n);
        let mut row = 0;
        for obs in self.observations {
            let (pose, jac) = self.chain.parameter_jacobian(&obs.joints, delta);
            let p = pose.translation.vector;
            for axis in 0..3 {
                residuals.push(obs.position[axis] - p[axis]);
                for j in 0..n {
                    jacobian[(row + axis, j)] = -jac[(axis, j)];
                }
            }
            row += 3;
            if let Some(measured) = obs.orientation {
                let err = (measured * pose.rotation.inverse()).scaled_axis();
                for axis in 0..3 {
                    residuals.push(self.orientation_weight * err[axis]);
                    for j in 0..n {
                        jacobian[(row + axis, j)] = -self.orientation_weight * jac[(3 + axis, j)];
                    }
                }
                row += 3;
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
