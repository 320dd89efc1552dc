//! The solver on problems whose answer is known in closed form or from a plain Gauss–Newton.

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use robcal_clarabel::BoundedGaussNewton;
use robcal_sdk::{Error, Evaluation, Problem, Result, Solver, StopReason};

/// r(x) = A x − b.
struct Linear {
    a: DMatrix<f64>,
    b: DVector<f64>,
    x0: Vec<f64>,
    bounds: Vec<(f64, f64)>,
}

impl Linear {
    fn random(m: usize, n: usize, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let a = DMatrix::from_fn(m, n, |_, _| rng.random_range(-1.0..1.0));
        let b = DVector::from_fn(m, |_, _| rng.random_range(-10.0..10.0));
        Linear {
            a,
            b,
            x0: vec![0.0; n],
            bounds: vec![(f64::NEG_INFINITY, f64::INFINITY); n],
        }
    }

    /// Least-squares optimum without bounds (minimum-norm one when rank-deficient).
    fn closed_form(&self) -> DVector<f64> {
        self.a
            .clone()
            .svd(true, true)
            .solve(&self.b, 1e-12)
            .unwrap()
    }

    /// Optimum with parameter `k` fixed at `value`: the other columns re-fit.
    fn closed_form_fixed(&self, k: usize, value: f64) -> DVector<f64> {
        let rest = self.a.clone().remove_column(k);
        let rhs = &self.b - self.a.column(k) * value;
        let y = rest.svd(true, true).solve(&rhs, 1e-12).unwrap();
        let mut x = y.as_slice().to_vec();
        x.insert(k, value);
        DVector::from_vec(x)
    }

    fn cost(&self, x: &DVector<f64>) -> f64 {
        0.5 * (&self.a * x - &self.b).norm_squared()
    }
}

impl Problem for Linear {
    fn parameter_names(&self) -> Vec<String> {
        (0..self.a.ncols()).map(|i| format!("p{i}")).collect()
    }
    fn initial(&self) -> Vec<f64> {
        self.x0.clone()
    }
    fn bounds(&self) -> Vec<(f64, f64)> {
        self.bounds.clone()
    }
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation> {
        let x = DVector::from_column_slice(x);
        Ok(Evaluation {
            residuals: (&self.a * x - &self.b).as_slice().to_vec(),
            jacobian: self.a.clone(),
        })
    }
}

/// Curve fit y = p0 · exp(−p1 t) + p2 · sin(p3 t), r = model − y.
struct CurveFit {
    t: Vec<f64>,
    y: Vec<f64>,
    x0: Vec<f64>,
    bounds: Vec<(f64, f64)>,
}

impl CurveFit {
    fn new() -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let truth = [5.0, 0.8, 1.5, 2.0];
        let t: Vec<f64> = (0..60).map(|i| i as f64 * 0.1).collect();
        let y = t
            .iter()
            .map(|&t| model(&truth, t) + rng.random_range(-0.05..0.05))
            .collect();
        CurveFit {
            t,
            y,
            x0: vec![3.0, 0.5, 1.0, 1.8],
            bounds: vec![(f64::NEG_INFINITY, f64::INFINITY); 4],
        }
    }

    fn residuals_jacobian(&self, p: &[f64]) -> (DVector<f64>, DMatrix<f64>) {
        let m = self.t.len();
        let r = DVector::from_fn(m, |i, _| model(p, self.t[i]) - self.y[i]);
        let j = DMatrix::from_fn(m, 4, |i, k| {
            let t = self.t[i];
            match k {
                0 => (-p[1] * t).exp(),
                1 => -p[0] * t * (-p[1] * t).exp(),
                2 => (p[3] * t).sin(),
                _ => p[2] * t * (p[3] * t).cos(),
            }
        });
        (r, j)
    }

    /// Plain undamped Gauss–Newton from the start point, as the unconstrained reference.
    fn gauss_newton(&self, fixed: Option<(usize, f64)>) -> (Vec<f64>, f64) {
        let mut p = self.x0.clone();
        if let Some((k, v)) = fixed {
            p[k] = v;
        }
        for _ in 0..100 {
            let (r, mut j) = self.residuals_jacobian(&p);
            if let Some((k, _)) = fixed {
                j.column_mut(k).fill(0.0);
            }
            let step = j.svd(true, true).solve(&r, 1e-14).unwrap();
            for (pi, s) in p.iter_mut().zip(step.iter()) {
                *pi -= s;
            }
        }
        let (r, _) = self.residuals_jacobian(&p);
        (p, 0.5 * r.norm_squared())
    }
}

fn model(p: &[f64], t: f64) -> f64 {
    p[0] * (-p[1] * t).exp() + p[2] * (p[3] * t).sin()
}

impl Problem for CurveFit {
    fn parameter_names(&self) -> Vec<String> {
        ["amplitude", "decay", "sine", "frequency"]
            .map(String::from)
            .to_vec()
    }
    fn initial(&self) -> Vec<f64> {
        self.x0.clone()
    }
    fn bounds(&self) -> Vec<(f64, f64)> {
        self.bounds.clone()
    }
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation> {
        let (r, j) = self.residuals_jacobian(x);
        Ok(Evaluation {
            residuals: r.as_slice().to_vec(),
            jacobian: j,
        })
    }
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

fn assert_close(x: &[f64], expected: &DVector<f64>, tol: f64) {
    for (i, (a, b)) in x.iter().zip(expected.iter()).enumerate() {
        assert!(
            (a - b).abs() <= tol * b.abs().max(1.0),
            "x[{i}] = {a}, expected {b}"
        );
    }
}

#[test]
fn linear_unbounded_matches_closed_form() {
    let mut problem = Linear::random(40, 6, 1);
    let expected = problem.closed_form();
    let solution = BoundedGaussNewton::default().solve(&mut problem).unwrap();
    assert!(
        relative(solution.cost, problem.cost(&expected)) <= 1e-8,
        "cost {} vs closed form {}",
        solution.cost,
        problem.cost(&expected)
    );
    assert_close(&solution.x, &expected, 1e-6);
    assert!(solution.active_bounds.is_empty());
    assert_ne!(solution.stop, StopReason::IterationLimit);
}

#[test]
fn linear_with_loose_bounds_matches_closed_form() {
    let mut problem = Linear::random(40, 6, 2);
    let expected = problem.closed_form();
    // Bounds well away from the optimum must not change it.
    problem.bounds = expected.iter().map(|v| (v - 10.0, v + 10.0)).collect();
    let solution = BoundedGaussNewton::default().solve(&mut problem).unwrap();
    assert!(relative(solution.cost, problem.cost(&expected)) <= 1e-8);
    assert_close(&solution.x, &expected, 1e-6);
    assert!(
        solution.active_bounds.is_empty(),
        "{:?}",
        solution.active_bounds
    );
}

#[test]
fn curve_fit_unbounded_matches_gauss_newton() {
    let mut problem = CurveFit::new();
    let (expected, expected_cost) = problem.gauss_newton(None);
    let solution = BoundedGaussNewton::default().solve(&mut problem).unwrap();
    assert!(
        relative(solution.cost, expected_cost) <= 1e-8,
        "cost {} vs Gauss–Newton {expected_cost}",
        solution.cost
    );
    assert_close(&solution.x, &DVector::from_vec(expected), 1e-5);
    assert!(solution.history.iter().any(|it| it.accepted));
}

#[test]
fn active_bound_holds_parameter_and_others_refit() {
    let mut problem = Linear::random(40, 6, 3);
    let free = problem.closed_form();
    let k = 2;
    let bound = free[k] - 1.0; // the unconstrained optimum violates this upper bound
    problem.bounds[k] = (f64::NEG_INFINITY, bound);
    let expected = problem.closed_form_fixed(k, bound);
    let solution = BoundedGaussNewton::default().solve(&mut problem).unwrap();
    assert!(
        (solution.x[k] - bound).abs() <= 1e-9,
        "x[k] = {}",
        solution.x[k]
    );
    assert_close(&solution.x, &expected, 1e-6);
    assert!(relative(solution.cost, problem.cost(&expected)) <= 1e-8);
    assert_eq!(solution.active_bounds, vec![k]);
}

#[test]
fn settings_bound_override_acts_like_problem_bound() {
    let mut problem = Linear::random(40, 6, 3);
    let free = problem.closed_form();
    let k = 4;
    let lower = free[k] + 0.5; // the unconstrained optimum violates this lower bound
    let expected = problem.closed_form_fixed(k, lower);
    let mut solver =
        BoundedGaussNewton::from_settings(&format!("[bounds]\n\"p{k}\" = [{lower:?}, inf]\n"))
            .unwrap();
    let solution = solver.solve(&mut problem).unwrap();
    assert_close(&solution.x, &expected, 1e-6);
    assert_eq!(solution.active_bounds, vec![k]);
}

#[test]
fn curve_fit_with_active_bound_matches_fixed_gauss_newton() {
    let mut problem = CurveFit::new();
    let (free, _) = problem.gauss_newton(None);
    let bound = free[1] + 0.2; // decay held above its free optimum
    problem.bounds[1] = (bound, f64::INFINITY);
    let (expected, expected_cost) = problem.gauss_newton(Some((1, bound)));
    let solution = BoundedGaussNewton::default().solve(&mut problem).unwrap();
    assert!(
        relative(solution.cost, expected_cost) <= 1e-8,
        "{} vs {expected_cost}",
        solution.cost
    );
    assert_close(&solution.x, &DVector::from_vec(expected), 1e-5);
    assert_eq!(solution.active_bounds, vec![1]);
}

#[test]
fn start_outside_bounds_is_projected() {
    let mut problem = Linear::random(20, 3, 4);
    problem.bounds = vec![(-1.0, 1.0); 3];
    problem.x0 = vec![50.0, -50.0, 0.0];
    let solution = BoundedGaussNewton::default().solve(&mut problem).unwrap();
    assert!(
        solution.x.iter().all(|v| (-1.0..=1.0).contains(v)),
        "{:?}",
        solution.x
    );
    // And it is optimal for the box: compare with a brute-force check of the projected gradient.
    let g = problem
        .a
        .tr_mul(&(&problem.a * DVector::from_column_slice(&solution.x) - &problem.b));
    for (i, (&x, &gi)) in solution.x.iter().zip(g.iter()).enumerate() {
        let pg = x - (x - gi).clamp(-1.0, 1.0);
        assert!(pg.abs() < 1e-6, "projected gradient {pg} at parameter {i}");
    }
}

#[test]
fn fixed_parameter_stays_fixed() {
    let mut problem = Linear::random(30, 4, 5);
    problem.bounds[0] = (0.25, 0.25);
    let expected = problem.closed_form_fixed(0, 0.25);
    let solution = BoundedGaussNewton::default().solve(&mut problem).unwrap();
    assert_eq!(solution.x[0], 0.25);
    assert_close(&solution.x, &expected, 1e-6);
    assert_eq!(solution.active_bounds, vec![0]);
}

#[test]
fn rank_deficient_problem_converges() {
    let mut problem = Linear::random(30, 4, 6);
    let column = problem.a.column(1).clone_owned();
    problem.a.set_column(2, &column); // two identical columns
    let expected = problem.closed_form();
    let solution = BoundedGaussNewton::default().solve(&mut problem).unwrap();
    assert!(relative(solution.cost, problem.cost(&expected)) <= 1e-8);
    // Only the sum of the twin parameters is identifiable.
    assert!((solution.x[1] + solution.x[2] - expected[1] - expected[2]).abs() < 1e-6);
    assert_ne!(solution.stop, StopReason::IterationLimit);
}

#[test]
fn iteration_limit_is_reported() {
    let mut problem = CurveFit::new();
    let mut solver = BoundedGaussNewton::from_settings("max_iterations = 1").unwrap();
    let solution = solver.solve(&mut problem).unwrap();
    assert_eq!(solution.stop, StopReason::IterationLimit);
    assert_eq!(solution.iterations, 1);
    assert_eq!(solution.history.len(), 1);
}

fn config_message(text: &str) -> String {
    match BoundedGaussNewton::from_settings(text) {
        Err(Error::Config(message)) => message,
        other => panic!("expected a configuration error for {text:?}, got {other:?}"),
    }
}

#[test]
fn bad_settings_are_named() {
    assert!(config_message("max_iteration = 5").contains("max_iteration"));
    assert!(config_message("max_iterations = \"many\"").contains("max_iterations"));
    assert!(config_message("initial_radius = -1.0").contains("initial_radius"));
    assert!(config_message("mu = -1e-3").contains("mu"));
    assert!(config_message("[bounds]\n\"2.Tx\" = [5.0, -5.0]").contains("2.Tx"));
    let short = config_message("[bounds]\n\"2.Tx\" = [1.0]");
    assert!(short.contains("2.Tx"), "{short}");
    assert!(BoundedGaussNewton::from_settings("").is_ok());
}

#[test]
fn infeasible_problem_bounds_are_an_error() {
    let mut problem = Linear::random(10, 3, 8);
    problem.bounds[1] = (2.0, 1.0);
    let err = BoundedGaussNewton::default()
        .solve(&mut problem)
        .unwrap_err();
    let message = err.to_string();
    assert!(
        message.contains("p1") && message.contains("infeasible"),
        "{message}"
    );
}

#[test]
fn override_naming_no_parameter_is_an_error() {
    let mut problem = Linear::random(10, 3, 9);
    let mut solver = BoundedGaussNewton::from_settings("[bounds]\n\"2.Tx\" = [0.0, 1.0]").unwrap();
    let message = solver.solve(&mut problem).unwrap_err().to_string();
    assert!(message.contains("2.Tx"), "{message}");
}

/// Rosenbrock as least squares, r = (10 (x₁ − x₀²), 1 − x₀): a curved valley where long
/// Gauss–Newton steps overshoot.
struct Rosenbrock {
    x0: Vec<f64>,
    bounds: Vec<(f64, f64)>,
}

impl Problem for Rosenbrock {
    fn parameter_names(&self) -> Vec<String> {
        vec!["x0".into(), "x1".into()]
    }
    fn initial(&self) -> Vec<f64> {
        self.x0.clone()
    }
    fn bounds(&self) -> Vec<(f64, f64)> {
        self.bounds.clone()
    }
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation> {
        Ok(Evaluation {
            residuals: vec![10.0 * (x[1] - x[0] * x[0]), 1.0 - x[0]],
            jacobian: DMatrix::from_row_slice(2, 2, &[-20.0 * x[0], 10.0, -1.0, 0.0]),
        })
    }
}

#[test]
fn small_radius_limits_steps_and_grows() {
    let mut problem = CurveFit::new();
    let (expected, expected_cost) = problem.gauss_newton(None);
    let radius = 1e-2;
    let mut solver =
        BoundedGaussNewton::from_settings(&format!("initial_radius = {radius:?}")).unwrap();
    let solution = solver.solve(&mut problem).unwrap();
    assert!(relative(solution.cost, expected_cost) <= 1e-8);
    assert_close(&solution.x, &DVector::from_vec(expected), 1e-5);
    let first = &solution.history[0];
    assert_eq!(first.damping, radius);
    // The radius had to grow from 1e-2 to reach the optimum in the iterations allowed.
    assert!(solution.history.iter().any(|it| it.damping > 10.0 * radius));
}

#[test]
fn rosenbrock_valley_is_followed_to_the_minimum() {
    let mut problem = Rosenbrock {
        x0: vec![-1.2, 1.0],
        bounds: vec![(f64::NEG_INFINITY, f64::INFINITY); 2],
    };
    let mut solver = BoundedGaussNewton::from_settings("initial_radius = 1.0").unwrap();
    let solution = solver.solve(&mut problem).unwrap();
    assert!(solution.cost < 1e-16, "cost {}", solution.cost);
    assert_close(&solution.x, &DVector::from_vec(vec![1.0, 1.0]), 1e-7);
    // An exact fit: the gradient test or the zero-residual cost test (cost ≤ ε²·cost₀).
    assert!(
        matches!(solution.stop, StopReason::Gradient | StopReason::CostChange),
        "{:?}",
        solution.stop
    );
}

#[test]
fn rosenbrock_with_upper_bound_stops_on_it() {
    // With x₀ ≤ 0.5 the bounded minimum is x = (0.5, 0.25): on the bound, r₀ = 0.
    let mut problem = Rosenbrock {
        x0: vec![-1.2, 1.0],
        bounds: vec![(f64::NEG_INFINITY, 0.5), (f64::NEG_INFINITY, f64::INFINITY)],
    };
    let solution = BoundedGaussNewton::default().solve(&mut problem).unwrap();
    assert_close(&solution.x, &DVector::from_vec(vec![0.5, 0.25]), 1e-7);
    assert!(
        relative(solution.cost, 0.125) <= 1e-8,
        "cost {}",
        solution.cost
    );
    assert_eq!(solution.active_bounds, vec![0]);
    // From the default radius the first full step overshoots: the rejection path ran, and a
    // rejected step keeps the old point, so the cost never rises.
    assert!(solution.history.iter().any(|it| !it.accepted));
    for pair in solution.history.windows(2) {
        assert!(pair[1].cost <= pair[0].cost);
    }
}

/// A problem whose Jacobian has the wrong shape.
struct WrongJacobian;

impl Problem for WrongJacobian {
    fn parameter_names(&self) -> Vec<String> {
        vec!["a".into(), "b".into()]
    }
    fn initial(&self) -> Vec<f64> {
        vec![0.0, 0.0]
    }
    fn bounds(&self) -> Vec<(f64, f64)> {
        vec![(f64::NEG_INFINITY, f64::INFINITY); 2]
    }
    fn evaluate(&mut self, _x: &[f64]) -> Result<Evaluation> {
        Ok(Evaluation {
            residuals: vec![1.0, 2.0, 3.0],
            jacobian: DMatrix::zeros(3, 1),
        })
    }
}

#[test]
fn wrong_jacobian_shape_is_an_error() {
    let message = BoundedGaussNewton::default()
        .solve(&mut WrongJacobian)
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("3×1") && message.contains("3×2"),
        "{message}"
    );
}
