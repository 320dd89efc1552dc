//! The least-squares problem of Eqs. 4–5 handed to a solver plugin.

use nalgebra::{DMatrix, Matrix6xX};
use robcal_sdk::kinematics::{Chain, ErrorParameter, so3_right_jacobian_inverse};
use robcal_sdk::solver::{NormalEquations, RowBlock, RowSink, TriangularFactor, accumulate_rows};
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
        let chain = self.chain.prepare(delta);
        for (obs, (w, w_rot)) in self.observations.iter().zip(&self.weights) {
            let (pose, jac) = chain.parameter_jacobian(&obs.joints);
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
        self.check(x)?;
        let full = self.evaluate_at(&self.full_delta(x));
        Ok(Evaluation {
            residuals: full.residuals,
            jacobian: full.jacobian.select_columns(&self.free),
        })
    }

    /// The rows of [`Problem::evaluate`] folded into JᵀJ and Jᵀr block by block, over chunks of
    /// points in parallel: memory O(n² + m) instead of the m × n Jacobian.
    fn normal_equations(&mut self, x: &[f64]) -> robcal_sdk::Result<NormalEquations> {
        self.fold(x)
    }
}

impl IdentificationProblem<'_> {
    /// The rows of [`Problem::evaluate`] at the free values `x` folded into their triangular
    /// factor (R, Qᵀr, ‖r‖²) as [`Problem::normal_equations`] folds them into JᵀJ: ranks and
    /// covariances at J's own precision, memory O(n² + m).
    pub fn triangular_factor(&self, x: &[f64]) -> robcal_sdk::Result<TriangularFactor> {
        self.fold(x)
    }

    /// The free parameters (indices into δ).
    pub fn free(&self) -> &[usize] {
        &self.free
    }

    /// [`IdentificationProblem::triangular_factor`] at the start values.
    pub fn start_factor(&self) -> robcal_sdk::Result<TriangularFactor> {
        self.fold(&self.initial())
    }

    /// Every row at the free values `x`, data rows in point order then prior rows, folded into
    /// `S` chunk by chunk.
    fn fold<S: RowSink>(&self, x: &[f64]) -> robcal_sdk::Result<S> {
        self.check(x)?;
        let delta = self.full_delta(x);
        let free = &self.free;
        // δ is fixed for the evaluation: every chunk walks the one prepared chain.
        let chain = self.chain.prepare(&delta);
        let mut out: S = accumulate_rows(free.len(), self.observations.len(), |points, block| {
            let mut jac = Matrix6xX::zeros(self.parameters.len());
            for (obs, (w, w_rot)) in self.observations[points.clone()]
                .iter()
                .zip(&self.weights[points])
            {
                let pose = chain.parameter_jacobian_into(&obs.joints, &mut jac);
                let p = pose.translation.vector;
                for axis in 0..3 {
                    let w = w[axis];
                    block.push(w * (obs.position[axis] - p[axis]), |j| {
                        -w * jac[(axis, free[j])]
                    });
                }
                if let Some(measured) = obs.orientation {
                    let err = (measured * pose.rotation.inverse()).scaled_axis();
                    let k = self.orientation_weight * w_rot;
                    let turn = so3_right_jacobian_inverse(&err);
                    for axis in 0..3 {
                        block.push(k * err[axis], |j| {
                            let c = free[j];
                            -k * (turn[(axis, 0)] * jac[(3, c)]
                                + turn[(axis, 1)] * jac[(4, c)]
                                + turn[(axis, 2)] * jac[(5, c)])
                        });
                    }
                }
            }
            Ok(())
        })?;
        if self.prior_count() > 0 {
            let mut block = RowBlock::<S>::new(free.len());
            for (i, p) in self.prior_rows.iter().enumerate() {
                if let Some(scale) = p {
                    let at = free.iter().position(|&f| f == i);
                    block.push(
                        scale * delta[i],
                        |j| if Some(j) == at { *scale } else { 0.0 },
                    );
                }
            }
            out.append(block.finish());
        }
        Ok(out)
    }
}

impl IdentificationProblem<'_> {
    /// `x` holds one finite value per free parameter.
    fn check(&self, x: &[f64]) -> robcal_sdk::Result<()> {
        if x.len() != self.free.len() || x.iter().any(|v| !v.is_finite()) {
            return Err(robcal_sdk::Error::Invalid(format!(
                "solver asked for the residuals at a vector of {} values (expected {} finite values)",
                x.len(),
                self.free.len()
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Point3, UnitQuaternion};
    use robcal_sdk::model::RobotModelFile;

    use super::*;

    /// Points with and without orientation, weights, priors on some parameters and a restricted
    /// set of free ones: every row kind of the problem.
    #[test]
    fn normal_equations_are_the_dense_jacobian_s() {
        let model = RobotModelFile::from_toml(
            include_str!("../../../configs/robots/irb2000.toml"),
            "configs/robots/irb2000.toml",
        )
        .unwrap();
        let chain = model.chain();
        let n = chain.error_parameter_count();
        let truth: Vec<f64> = (0..n).map(|i| 1e-3 * (i as f64 - 7.0)).collect();
        // Enough points for two chunks.
        let observations: Vec<Observation> = (0..700)
            .map(|i| {
                let joints: Vec<f64> = (0..6)
                    .map(|j| 0.6 * ((i * (j + 1)) as f64 * 0.37).sin())
                    .collect();
                let pose = chain.forward(&joints, &truth);
                let wobble = UnitQuaternion::from_euler_angles(1e-3, -2e-3, 5e-4);
                Observation {
                    position: Point3::from(pose.translation.vector)
                        + nalgebra::Vector3::new(0.01, -0.02, 0.005 * (i % 3) as f64),
                    orientation: (i % 2 == 0).then(|| wobble * pose.rotation),
                    joints,
                    sigma: None,
                    rotation_sigma: None,
                    line: 0,
                }
            })
            .collect();
        let weights = (0..observations.len())
            .map(|i| ([1.0, 0.5 + (i % 4) as f64, 2.0], 0.7))
            .collect();
        let priors: Vec<Option<f64>> = (0..n).map(|i| (i % 3 == 0).then_some(0.5)).collect();
        let free: Vec<usize> = (0..n).filter(|i| i % 5 != 1).collect();
        let mut problem =
            IdentificationProblem::new(chain, &observations, vec![0.0; n], Vec::new(), 100.0)
                .with_weights(weights)
                .with_priors(&priors, 0.05)
                .restrict(free.clone());
        let x: Vec<f64> = free.iter().map(|&i| 0.5 * truth[i]).collect();
        let blocked = problem.normal_equations(&x).unwrap();
        let dense = NormalEquations::from_evaluation(&problem.evaluate(&x).unwrap()).unwrap();
        assert_eq!(blocked.residuals.len(), problem.residual_count());
        let gap = blocked
            .residuals
            .iter()
            .zip(&dense.residuals)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(gap <= 1e-12, "residuals differ by {gap:e}");
        let gap = (&blocked.normal - &dense.normal).amax();
        assert!(gap <= 1e-11 * dense.normal.amax(), "JᵀJ differs by {gap:e}");
        let gap = (&blocked.gradient - &dense.gradient).amax();
        assert!(
            gap <= 1e-11 * dense.gradient.amax(),
            "Jᵀr differs by {gap:e}"
        );
        // The triangular factor of the same rows: RᵀR = JᵀJ, Rᵀ·Qᵀr = Jᵀr, ‖r‖².
        let factor = problem.triangular_factor(&x).unwrap();
        assert_eq!(factor.rows, problem.residual_count());
        let gap = (factor.normal() - &dense.normal).amax();
        assert!(gap <= 1e-11 * dense.normal.amax(), "RᵀR differs by {gap:e}");
        let gap = (factor.gradient() - &dense.gradient).amax();
        assert!(
            gap <= 1e-11 * dense.gradient.amax(),
            "Rᵀqtr differs by {gap:e}"
        );
        let ss: f64 = dense.residuals.iter().map(|r| r * r).sum();
        assert!((factor.residual_ss - ss).abs() <= 1e-12 * ss);
        assert!(problem.normal_equations(&x[1..]).is_err());
    }
}
