//! `lm` on the Moré–Garbow–Hillstrom least-squares problems, through the plugin ABI, from the
//! standard starting points with default settings.

#[path = "support/mgh.rs"]
mod mgh;

use robcal_lm::RobcalPlugin;
use robcal_sdk::testing::InProcess;

/// Agreement with a published minimum f* = ‖r‖²: relative 1e-6, or f ≤ 1e-20 where f* = 0.
fn matches(f: f64, published: f64) -> bool {
    if published == 0.0 {
        f <= 1e-20
    } else {
        (f - published).abs() <= 1e-6 * published
    }
}

#[test]
fn analytic_jacobians_match_finite_differences() {
    for p in mgh::all() {
        let nudged: Vec<f64> = p.x0.iter().map(|v| v * 0.97 + 0.013).collect();
        for x in [&p.x0, &nudged] {
            let err = mgh::jacobian_error(&p, x);
            assert!(err < 1e-6, "{}: Jacobian error {err:e} at {x:?}", p.name);
        }
    }
}

#[test]
fn every_problem_reaches_a_published_minimum() {
    let plugin = InProcess::<RobcalPlugin>::new().unwrap();
    let mut failures = Vec::new();
    eprintln!(
        "{:<20} {:>3} {:>3} {:>22} {:>22} {:>5}  stop",
        "problem", "n", "m", "published f", "reached f", "iter"
    );
    for mut p in mgh::all() {
        let mut solver = plugin.create::<dyn robcal_sdk::Solver>("lm", "").unwrap();
        let solution = match solver.solve(&mut p) {
            Ok(s) => s,
            Err(e) => {
                failures.push(format!("{}: {e}", p.name));
                eprintln!("{}: {e}", p.name);
                continue;
            }
        };
        let f = 2.0 * solution.cost;
        assert!(
            (p.f(&solution.x) - f).abs() <= 1e-12 * f.max(1e-300),
            "{}",
            p.name
        );
        let hit = p.minima.iter().find(|&&m| matches(f, m));
        eprintln!(
            "{:<20} {:>3} {:>3} {:>22} {:>22.15e} {:>5}  {}",
            p.name,
            p.x0.len(),
            p.m,
            hit.map_or("none".into(), |m| format!("{m:.15e}")),
            f,
            solution.iterations,
            solution.stop.as_str()
        );
        // A converged stop away from every published minimum would be a false convergence.
        if hit.is_none() || !solution.stop.is_converged() {
            failures.push(format!(
                "{}: f = {f:e} (published {:?}), stop {}",
                p.name,
                p.minima,
                solution.stop.as_str()
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
