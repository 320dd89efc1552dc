//! `lm` against the `levenberg-marquardt` crate (a MINPACK port: QR of the m × n Jacobian) on
//! the same IRB2000 identifications: 25 error parameters, 27 and 10 000 poses of simulated
//! positions with 0.01 mm noise, both from the nominal model (δ = 0), default settings.
//! Before timing, both results are checked to agree: same cost, same fitted positions.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt as Reference};
use nalgebra_034 as na;
use robcal_sdk::Solver;

#[path = "../tests/support/irb2000.rs"]
mod irb2000;

use irb2000::{PositionFit, model, random_delta, random_joints};

/// The same problem for the reference crate, on its nalgebra version.
struct ReferenceFit {
    fit: PositionFit,
    x: na::DVector<f64>,
}

impl LeastSquaresProblem<f64, na::Dyn, na::Dyn> for ReferenceFit {
    type ResidualStorage = na::VecStorage<f64, na::Dyn, na::U1>;
    type JacobianStorage = na::VecStorage<f64, na::Dyn, na::Dyn>;
    type ParameterStorage = na::VecStorage<f64, na::Dyn, na::U1>;

    fn set_params(&mut self, x: &na::DVector<f64>) {
        self.x.copy_from(x);
    }
    fn params(&self) -> na::DVector<f64> {
        self.x.clone()
    }
    fn residuals(&self) -> Option<na::DVector<f64>> {
        let mut r = na::DVector::zeros(3 * self.fit.joints.len());
        self.fit.fill(self.x.as_slice(), r.as_mut_slice(), None);
        Some(r)
    }
    fn jacobian(&self) -> Option<na::DMatrix<f64>> {
        let m = 3 * self.fit.joints.len();
        let mut r = vec![0.0; m];
        let mut j = na::DMatrix::zeros(m, self.x.len());
        self.fit
            .fill(self.x.as_slice(), &mut r, Some(j.as_mut_slice()));
        Some(j)
    }
}

fn problem(poses: usize) -> PositionFit {
    let model = model();
    let chain = model.chain();
    let truth = random_delta(chain, 2.0, 0.5f64.to_radians(), 2);
    PositionFit::simulated(chain, &truth, random_joints(chain, poses, 1)).with_noise(0.01, 3)
}

fn reference_solve(fit: &PositionFit) -> (Vec<f64>, f64) {
    let start = ReferenceFit {
        x: na::DVector::from_column_slice(&fit.x0),
        fit: fit.clone(),
    };
    let (done, report) = Reference::new().minimize(start);
    assert!(
        report.termination.was_successful(),
        "{:?}",
        report.termination
    );
    (done.x.as_slice().to_vec(), report.objective_function)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("irb2000_identification_25_parameters");
    group.sample_size(10);
    for poses in [27usize, 10_000] {
        let mut fit = problem(poses);
        let mut solver = robcal_lm::LevenbergMarquardt::from_settings("").expect("defaults");
        let ours = solver.solve(&mut fit).expect("solve");
        let (theirs, their_cost) = reference_solve(&fit);
        // Same minimum: the costs agree and so do the fitted positions (the split of the
        // redundant B.Tz/1.Tz pair may differ, the positions cannot).
        let position_gap = fit
            .joints
            .iter()
            .map(|q| (fit.chain.position(q, &ours.x) - fit.chain.position(q, &theirs)).norm())
            .fold(0.0, f64::max);
        eprintln!(
            "{poses} poses: lm {} iterations, stop {}, cost {:.9e}; levenberg-marquardt cost \
             {their_cost:.9e}; largest fitted-position difference {position_gap:.1e} mm",
            ours.iterations,
            ours.stop.as_str(),
            ours.cost
        );
        assert!(ours.stop.is_converged());
        assert!((ours.cost - their_cost).abs() <= 1e-8 * their_cost);
        assert!(position_gap <= 1e-6, "{position_gap}");

        group.bench_with_input(BenchmarkId::new("lm", poses), &poses, |b, _| {
            b.iter(|| solver.solve(&mut fit).expect("solve"))
        });
        group.bench_with_input(
            BenchmarkId::new("levenberg-marquardt", poses),
            &poses,
            |b, _| b.iter(|| reference_solve(&fit)),
        );
    }
    group.finish();

    // One evaluation (residuals and Jacobian), to tell solver time from problem time.
    let mut group = c.benchmark_group("irb2000_evaluate_25_parameters");
    group.sample_size(10);
    for poses in [27usize, 10_000] {
        let mut fit = problem(poses);
        let x = fit.x0.clone();
        group.bench_with_input(BenchmarkId::from_parameter(poses), &poses, |b, _| {
            b.iter(|| robcal_sdk::Problem::evaluate(&mut fit, &x).expect("evaluate"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
