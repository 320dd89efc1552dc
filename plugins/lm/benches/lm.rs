//! Levenberg–Marquardt on a synthetic smooth nonlinear problem of the robot-calibration shape:
//! 3 residuals per pose, 25 parameters, 27 and 10 000 poses.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use robcal_lm::LevenbergMarquardt;
use robcal_sdk::{Problem, Solver};

#[path = "../tests/support/mod.rs"]
mod support;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("lm_solve_25_parameters");
    group.sample_size(10);
    for poses in [27usize, 10_000] {
        let mut problem = support::Synthetic::new(poses, 25, 0.01, 7);
        let mut solver = LevenbergMarquardt::from_settings("").expect("default settings");
        // Check once outside the timing that the bench measures a converging solve.
        let solution = solver.solve(&mut problem).expect("solve");
        eprintln!(
            "{poses} poses: {} iterations, stop {}, cost {:.4e}",
            solution.iterations,
            solution.stop.as_str(),
            solution.cost
        );
        group.bench_with_input(BenchmarkId::from_parameter(poses), &poses, |b, _| {
            b.iter(|| solver.solve(&mut problem).expect("solve"))
        });
    }
    group.finish();

    // The problem's own cost, to tell solver overhead from evaluation time.
    let mut group = c.benchmark_group("synthetic_evaluate_25_parameters");
    group.sample_size(10);
    for poses in [27usize, 10_000] {
        let mut problem = support::Synthetic::new(poses, 25, 0.01, 7);
        let x = problem.truth.as_slice().to_vec();
        group.bench_with_input(BenchmarkId::from_parameter(poses), &poses, |b, _| {
            b.iter(|| problem.evaluate(&x).expect("evaluate"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
