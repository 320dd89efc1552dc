//! Least-squares problems for the tests and the bench.
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robcal_sdk::{Evaluation, Problem, Result};

/// Residuals and Jacobian, as a closure returns them.
pub type Residuals = (Vec<f64>, DMatrix<f64>);

/// A problem given by a closure returning (residuals, Jacobian), counting its evaluations.
pub struct FnProblem<F> {
    pub x0: Vec<f64>,
    pub bounds: Vec<(f64, f64)>,
    pub f: F,
    pub evaluations: usize,
}

impl<F: FnMut(&[f64]) -> Residuals> FnProblem<F> {
    pub fn new(x0: Vec<f64>, f: F) -> Self {
        let bounds = vec![(f64::NEG_INFINITY, f64::INFINITY); x0.len()];
        FnProblem {
            x0,
            bounds,
            f,
            evaluations: 0,
        }
    }
}

impl<F: FnMut(&[f64]) -> Residuals> Problem for FnProblem<F> {
    fn parameter_names(&self) -> Vec<String> {
        (0..self.x0.len()).map(|i| format!("p{i}")).collect()
    }
    fn initial(&self) -> Vec<f64> {
        self.x0.clone()
    }
    fn bounds(&self) -> Vec<(f64, f64)> {
        self.bounds.clone()
    }
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation> {
        self.evaluations += 1;
        let (residuals, jacobian) = (self.f)(x);
        Ok(Evaluation {
            residuals,
            jacobian,
        })
    }
}

/// Linear least squares r(x) = A x − b.
pub fn linear(
    a: DMatrix<f64>,
    b: DVector<f64>,
    x0: Vec<f64>,
) -> FnProblem<impl FnMut(&[f64]) -> Residuals> {
    FnProblem::new(x0, move |x: &[f64]| {
        let r = &a * DVector::from_column_slice(x) - &b;
        (r.as_slice().to_vec(), a.clone())
    })
}

/// Rosenbrock as residuals: r = (10(x₂ − x₁²), 1 − x₁); minimum 0 at (1, 1).
pub fn rosenbrock(x0: Vec<f64>) -> FnProblem<impl FnMut(&[f64]) -> Residuals> {
    FnProblem::new(x0, |x: &[f64]| {
        let r = vec![10.0 * (x[1] - x[0] * x[0]), 1.0 - x[0]];
        let j = DMatrix::from_row_slice(2, 2, &[-20.0 * x[0], 10.0, -1.0, 0.0]);
        (r, j)
    })
}

/// r = (atan(x₁ − 1), atan(2(x₂ + ½))); minimum 0 at (1, −½). Gauss–Newton overshoots from
/// far away, so Levenberg–Marquardt has to reject steps there.
pub fn arctan(x0: Vec<f64>) -> FnProblem<impl FnMut(&[f64]) -> Residuals> {
    FnProblem::new(x0, |x: &[f64]| {
        let (u, v) = (x[0] - 1.0, 2.0 * (x[1] + 0.5));
        let r = vec![u.atan(), v.atan()];
        let j =
            DMatrix::from_row_slice(2, 2, &[1.0 / (1.0 + u * u), 0.0, 0.0, 2.0 / (1.0 + v * v)]);
        (r, j)
    })
}

/// A smooth random nonlinear model of the robot-calibration shape: `poses` × 3 residuals,
/// `n` parameters, r_i(x) = y_i − (a_iᵀx + ½ sin(b_iᵀx)) with data y from `truth` plus noise
/// of standard deviation `noise`. Returns the problem and the true parameters.
pub struct Synthetic {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub y: DVector<f64>,
    pub truth: DVector<f64>,
    pub x0: Vec<f64>,
}

impl Synthetic {
    pub fn new(poses: usize, n: usize, noise: f64, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let m = 3 * poses;
        let a = DMatrix::from_fn(m, n, |_, _| rng.random_range(-1.0..1.0));
        let b = DMatrix::from_fn(m, n, |_, _| rng.random_range(-1.0..1.0));
        let truth = DVector::from_fn(n, |_, _| rng.random_range(-0.5..0.5));
        let mut s = Synthetic {
            a,
            b,
            y: DVector::zeros(m),
            truth: truth.clone(),
            x0: vec![0.0; n],
        };
        let model = s.model(&truth);
        s.y = DVector::from_fn(m, |i, _| model[i] + noise * rng.random_range(-1.7..1.7));
        s
    }

    fn model(&self, x: &DVector<f64>) -> DVector<f64> {
        let bx = &self.b * x;
        &self.a * x + bx.map(|v| 0.5 * v.sin())
    }
}

impl Problem for Synthetic {
    fn parameter_names(&self) -> Vec<String> {
        (0..self.truth.len()).map(|i| format!("p{i}")).collect()
    }
    fn initial(&self) -> Vec<f64> {
        self.x0.clone()
    }
    fn bounds(&self) -> Vec<(f64, f64)> {
        vec![(f64::NEG_INFINITY, f64::INFINITY); self.truth.len()]
    }
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation> {
        let x = DVector::from_column_slice(x);
        let bx = &self.b * &x;
        let r = &self.y - (&self.a * &x + bx.map(|v| 0.5 * v.sin()));
        // ∂r/∂x = −(A + diag(½ cos(Bx)) B)
        let mut jacobian = self.b.clone();
        for (mut row, c) in jacobian.row_iter_mut().zip(bx.iter()) {
            row *= -0.5 * c.cos();
        }
        jacobian -= &self.a;
        Ok(Evaluation {
            residuals: r.as_slice().to_vec(),
            jacobian,
        })
    }
}
