//! The Levenberg–Marquardt solver on problems with known answers.

mod support;

use std::sync::{Arc, Mutex};

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robcal_lm::{LevenbergMarquardt, MU_MAX, MU_MIN};
use robcal_sdk::solver::ParameterStatistics;
use robcal_sdk::{Iteration, Problem, Solver, StopReason};
use support::{FnProblem, Synthetic, arctan, linear, rosenbrock};

fn lm(settings: &str) -> LevenbergMarquardt {
    LevenbergMarquardt::from_settings(settings).unwrap()
}

fn random_matrix(rng: &mut ChaCha8Rng, m: usize, n: usize) -> DMatrix<f64> {
    DMatrix::from_fn(m, n, |_, _| rng.random_range(-1.0..1.0))
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| (x - y).abs() <= tol * (1.0 + y.abs()))
}

#[test]
fn linear_least_squares_matches_the_closed_form() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let a = random_matrix(&mut rng, 40, 6)
        * DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, 10.0, 100.0, 0.1, 1.0, 1000.0]));
    let b = DVector::from_fn(40, |_, _| rng.random_range(-5.0..5.0));
    let expected = a.clone().svd(true, true).solve(&b, 1e-14).unwrap();
    let r = &a * &expected - &b;
    for scaling in ["identity", "marquardt"] {
        // Defaults: the cost-change test stops once further steps no longer lower the cost
        // measurably; x is then right to the square root of that tolerance, or better.
        let mut problem = linear(a.clone(), b.clone(), vec![3.0; 6]);
        let solution = lm(&format!("scaling = \"{scaling}\""))
            .solve(&mut problem)
            .unwrap();
        assert!(
            close(&solution.x, expected.as_slice(), 1e-7),
            "{scaling}: {:?} vs {expected}",
            solution.x
        );
        assert!((solution.cost - 0.5 * r.norm_squared()).abs() <= 1e-12 * solution.cost);
        assert_eq!(solution.iterations, solution.history.len());
    }
}

/// With only the gradient test on, iterating to stationarity gives the closed form. (Comparing
/// costs resolves x only to about √(ε‖r‖)/σ, so the cosine test is set at 1e-8 here.)
#[test]
fn linear_least_squares_to_stationarity() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let a = random_matrix(&mut rng, 40, 6);
    let b = DVector::from_fn(40, |_, _| rng.random_range(-5.0..5.0));
    let expected = a.clone().svd(true, true).solve(&b, 1e-14).unwrap();
    for scaling in ["identity", "marquardt"] {
        let mut problem = linear(a.clone(), b.clone(), vec![3.0; 6]);
        let settings = format!(
            "scaling = \"{scaling}\"\ngradient_tolerance = 1e-8\ncost_tolerance = 0.0\nstep_tolerance = 0.0"
        );
        let solution = lm(&settings).solve(&mut problem).unwrap();
        assert_eq!(solution.stop, StopReason::Gradient, "{scaling}");
        // |δx| ≤ cosine·‖Jⱼ‖‖r‖/σ²_min ≈ 1e-8 · 6 · 12 / 25 here.
        assert!(
            close(&solution.x, expected.as_slice(), 3e-8),
            "{scaling}: {:?} vs {expected}",
            solution.x
        );
    }
}

#[test]
fn rosenbrock_converges_from_the_classic_poor_start() {
    for scaling in ["identity", "marquardt"] {
        let mut problem = rosenbrock(vec![-1.2, 1.0]);
        let solution = lm(&format!("scaling = \"{scaling}\""))
            .solve(&mut problem)
            .unwrap();
        assert!(
            close(&solution.x, &[1.0, 1.0], 1e-8),
            "{scaling}: {:?}",
            solution.x
        );
        assert!(solution.cost < 1e-20, "{scaling}: {}", solution.cost);
    }
}

/// y = A·exp(−k t) + c with noise; the start is an order of magnitude off in A and k.
#[test]
fn exponential_decay_fit_converges_from_a_poor_start() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.2).collect();
    let truth = [10.0, 0.7, 2.0];
    let y: Vec<f64> = t
        .iter()
        .map(|&t| truth[0] * (-truth[1] * t).exp() + truth[2] + rng.random_range(-0.05..0.05))
        .collect();
    let residuals = move |x: &[f64]| {
        let m = t.len();
        let mut r = vec![0.0; m];
        let mut j = DMatrix::zeros(m, 3);
        for i in 0..m {
            let e = (-x[1] * t[i]).exp();
            r[i] = y[i] - (x[0] * e + x[2]);
            j[(i, 0)] = -e;
            j[(i, 1)] = x[0] * t[i] * e;
            j[(i, 2)] = -1.0;
        }
        (r, j)
    };
    let mut problem = FnProblem::new(vec![1.0, 5.0, 0.0], residuals);
    let solution = lm("").solve(&mut problem).unwrap();
    assert!(close(&solution.x, &truth, 0.05), "{:?}", solution.x);
    // It is a minimum: the cost is below the cost at the truth and the gradient vanishes.
    let at_truth = problem.evaluate(&truth).unwrap();
    let truth_cost = 0.5 * at_truth.residuals.iter().map(|v| v * v).sum::<f64>();
    assert!(solution.cost < truth_cost);
    let end = problem.evaluate(&solution.x).unwrap();
    let g = end.jacobian.tr_mul(&DVector::from_vec(end.residuals));
    assert!(g.amax() < 1e-7, "gradient {g}");
    assert!(matches!(
        solution.stop,
        StopReason::Gradient | StopReason::CostChange | StopReason::StepSize
    ));
}

#[test]
fn synthetic_calibration_sized_problem_recovers_the_truth() {
    let mut problem = Synthetic::new(27, 25, 0.0, 11);
    let solution = lm("").solve(&mut problem).unwrap();
    assert!(
        close(&solution.x, problem.truth.as_slice(), 1e-8),
        "{:?}",
        solution.stop
    );
}

/// Eq. 6: μ₀ = 0.001; a rejected step multiplies μ by λ, an accepted one divides it; a rejected
/// step keeps x (the cost does not change), an accepted one lowers the cost.
#[test]
fn damping_follows_the_formation_law() {
    for lambda in [3.0, 5.0, 9.5] {
        let seen = Arc::new(Mutex::new(Vec::<Iteration>::new()));
        let sink = Arc::clone(&seen);
        let mut solver = lm(&format!(
            "damping = \"eq6\"\nscaling = \"identity\"\nlambda = {lambda}\nmax_iterations = 500"
        ))
        .with_observer(move |it| sink.lock().unwrap().push(it.clone()));
        // Beyond |x| ≈ 1.39 the Gauss–Newton step on atan overshoots: steps are rejected
        // until μ has grown enough, then accepted.
        let mut problem = arctan(vec![4.0, 2.5]);
        let solution = solver.solve(&mut problem).unwrap();
        let h = &solution.history;
        assert_eq!(
            *seen.lock().unwrap(),
            *h,
            "the observer sees every iteration"
        );
        assert!(
            h.iter().any(|i| !i.accepted) && h.iter().any(|i| i.accepted),
            "{h:?}"
        );
        assert_eq!(h[0].damping, 0.001);
        let initial_cost = {
            let e = arctan(vec![0.0; 2]).evaluate(&[4.0, 2.5]).unwrap();
            0.5 * e.residuals.iter().map(|v| v * v).sum::<f64>()
        };
        let mut previous_cost = initial_cost;
        for (k, it) in h.iter().enumerate() {
            assert_eq!(it.index, k + 1);
            if it.accepted {
                // Strictly lower in exact arithmetic; the rounded costs may tie at the end.
                assert!(it.cost <= previous_cost);
            } else {
                assert_eq!(it.cost, previous_cost);
            }
            previous_cost = it.cost;
            if let Some(next) = h.get(k + 1) {
                let expected = if it.accepted {
                    it.damping / lambda
                } else {
                    it.damping * lambda
                };
                let expected = expected.clamp(MU_MIN, MU_MAX);
                assert!(
                    (next.damping - expected).abs() <= 1e-12 * expected,
                    "step {k}: {it:?} → {next:?}"
                );
            }
        }
        assert!(
            close(&solution.x, &[1.0, -0.5], 1e-6),
            "λ = {lambda}: {:?}",
            solution.x
        );
    }
}

/// Two identical columns (like `B.Tz` and `1.Tz`): the sum is determined, the split is not.
#[test]
fn dependent_parameters_converge_with_a_bounded_split() {
    let t: Vec<f64> = (0..30).map(|i| i as f64 / 10.0).collect();
    // r = y − (exp(−(p0 + p1) t)·p2 + p3 t), data from p0 + p1 = 0.8, p2 = 5, p3 = −1.
    let y: Vec<f64> = t
        .iter()
        .map(|&t| (-0.8 * t).exp() * 5.0 - t + 0.01 * (7.0 * t).sin())
        .collect();
    let model = move |x: &[f64]| {
        let m = t.len();
        let mut r = vec![0.0; m];
        let mut j = DMatrix::zeros(m, 4);
        for i in 0..m {
            let e = (-(x[0] + x[1]) * t[i]).exp();
            r[i] = y[i] - (e * x[2] + x[3] * t[i]);
            j[(i, 0)] = t[i] * e * x[2];
            j[(i, 1)] = t[i] * e * x[2];
            j[(i, 2)] = -e;
            j[(i, 3)] = -t[i];
        }
        (r, j)
    };
    for scaling in ["identity", "marquardt"] {
        let mut problem = FnProblem::new(vec![2.0, -1.5, 1.0, 0.0], model.clone());
        let solution = lm(&format!("scaling = \"{scaling}\"\nmax_iterations = 300"))
            .solve(&mut problem)
            .unwrap();
        let x = &solution.x;
        assert!(x.iter().all(|v| v.is_finite()));
        assert!(
            (x[0] + x[1] - 0.8).abs() < 0.01,
            "{scaling}: sum {}",
            x[0] + x[1]
        );
        // The split stays where the damping leaves it, near the start's, not drifting off.
        assert!(
            x[0].abs() < 10.0 && x[1].abs() < 10.0,
            "{scaling}: split {x:?}"
        );
        assert!(
            solution.stop != StopReason::IterationLimit,
            "{scaling}: {:?}",
            solution.stop
        );

        let at = problem.evaluate(x).unwrap();
        let stats = ParameterStatistics::new(&at.jacobian, &at.residuals).unwrap();
        assert_eq!(stats.rank, 3);
        assert_eq!(
            stats.identifiable,
            vec![false, false, true, true],
            "{scaling}"
        );
        assert!(stats.standard_errors.iter().all(|s| s.is_finite()));
    }
}

/// Each stop reason can be reached, and holds when reported.
#[test]
fn every_stop_reason_is_reachable() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let a = random_matrix(&mut rng, 20, 3);
    let b = DVector::from_fn(20, |_, _| rng.random_range(-1.0..1.0));

    let solution = lm("gradient_tolerance = 1e-8\ncost_tolerance = 0.0\nstep_tolerance = 0.0")
        .solve(&mut linear(a.clone(), b.clone(), vec![0.0; 3]))
        .unwrap();
    assert_eq!(solution.stop, StopReason::Gradient);

    let noisy = |x0: Vec<f64>| {
        let a = a.clone();
        let b = b.clone();
        // A nonlinear residual with a nonzero minimum, so every test but the chosen one is off.
        FnProblem::new(x0, move |x: &[f64]| {
            let xv = DVector::from_column_slice(x);
            let r = (&a * &xv).map(|v| v + 0.3 * v.sin()) - &b;
            let d = (&a * &xv).map(|v| 1.0 + 0.3 * v.cos());
            let mut j = a.clone();
            for (mut row, s) in j.row_iter_mut().zip(d.iter()) {
                row *= *s;
            }
            (r.as_slice().to_vec(), j)
        })
    };
    let solution = lm("gradient_tolerance = 0.0\nstep_tolerance = 0.0\ncost_tolerance = 1e-6")
        .solve(&mut noisy(vec![2.0; 3]))
        .unwrap();
    assert_eq!(solution.stop, StopReason::CostChange);
    let last = solution.history.len() - 1;
    let before = solution.history[..last]
        .iter()
        .rev()
        .find(|i| i.accepted)
        .map_or(f64::INFINITY, |i| i.cost);
    assert!(before - solution.cost <= 1e-6 * before || before.is_infinite());

    let solution = lm("gradient_tolerance = 0.0\ncost_tolerance = 0.0\nstep_tolerance = 1e-6")
        .solve(&mut noisy(vec![2.0; 3]))
        .unwrap();
    assert_eq!(solution.stop, StopReason::StepSize);

    let solution = lm("max_iterations = 3")
        .solve(&mut rosenbrock(vec![-30.0, 40.0]))
        .unwrap();
    assert_eq!(solution.stop, StopReason::IterationLimit);
    assert_eq!(solution.iterations, 3);
}

/// With a bound the unconstrained optimum violates, the parameter ends on it and the others
/// re-fit as in the closed-form problem with that parameter fixed.
#[test]
fn bounds_are_honoured_by_projection() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let a = random_matrix(&mut rng, 30, 3);
    let free = DVector::from_vec(vec![2.0, -1.0, 0.5]);
    let b = &a * &free;
    let mut problem = linear(a.clone(), b.clone(), vec![0.0; 3]);
    problem.bounds[0] = (-1.0, 1.0);
    let solution = lm("").solve(&mut problem).unwrap();
    assert_eq!(solution.x[0], 1.0);
    assert_eq!(solution.active_bounds, vec![0]);
    // Closed form with x0 = 1: fit columns 1, 2 to b − a₀.
    let rest = a.columns(1, 2).into_owned();
    let rhs = &b - a.column(0) * 1.0;
    let expected = rest.svd(true, true).solve(&rhs, 1e-14).unwrap();
    assert!(
        close(&solution.x[1..], expected.as_slice(), 1e-8),
        "{:?} vs {expected}",
        solution.x
    );
}

#[test]
fn malformed_problems_are_errors_not_panics() {
    // Jacobian with the wrong number of columns.
    let mut p = FnProblem::new(vec![0.0, 0.0], |_x: &[f64]| {
        (vec![1.0, 2.0], DMatrix::zeros(2, 3))
    });
    let err = lm("").solve(&mut p).unwrap_err().to_string();
    assert!(
        err.contains("2 × 3") && err.contains("2 parameters"),
        "{err}"
    );
    // NaN at the start.
    let mut p = FnProblem::new(vec![0.0], |_x: &[f64]| {
        (vec![f64::NAN], DMatrix::zeros(1, 1))
    });
    assert!(
        lm("")
            .solve(&mut p)
            .unwrap_err()
            .to_string()
            .contains("initial point")
    );
    // Inverted bounds name the parameter.
    let mut p = linear(DMatrix::identity(2, 2), DVector::zeros(2), vec![0.0; 2]);
    p.bounds[1] = (1.0, -1.0);
    assert!(
        lm("")
            .solve(&mut p)
            .unwrap_err()
            .to_string()
            .contains("`p1`")
    );
}
