//! The solver on a synthetic problem of the calibration's size: 27 poses × 3 position
//! residuals, 25 parameters (4 errors on each of links 1–5 — Hayati–Mirmirani for the
//! parallel axes 2–3, DH elsewhere — 3 tool offset and 2 base offset errors). The chain is
//! IRB2000-like; the residual is smooth and nonlinear in the angle errors, and every parameter
//! is identifiable (smallest singular value of the column-normalised Jacobian ≈ 0.03).
//! The Jacobian is by central differences; the `evaluate` bench gives that share of the time,
//! the subproblem bench the share of one Clarabel solve.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{DMatrix, DVector, Isometry3, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use robcal_clarabel::subproblem::TrustRegionSubproblem;
use robcal_clarabel::{BoundedGaussNewton, BoxBounds};
use robcal_sdk::{Evaluation, Problem, Result, Solver};

const POSES: usize = 27;
const LINKS: usize = 6;
const PARAMETERS: usize = 4 * (LINKS - 1) + 5;

/// Nominal DH (θ offset rad, d mm, a mm, α rad) per link, IRB2000-like.
const NOMINAL: [[f64; 4]; LINKS] = [
    [0.0, 750.0, 0.0, -std::f64::consts::FRAC_PI_2],
    [-std::f64::consts::FRAC_PI_2, 0.0, 710.0, 0.0],
    [
        std::f64::consts::PI,
        0.0,
        -125.0,
        std::f64::consts::FRAC_PI_2,
    ],
    [0.0, 850.0, 0.0, -std::f64::consts::FRAC_PI_2],
    [0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2],
    [0.0, 100.0, 0.0, 0.0],
];

struct SyntheticCalibration {
    joints: Vec<[f64; LINKS]>,
    measured: Vec<Point3<f64>>,
    bounds: Vec<(f64, f64)>,
}

/// Nominal tool offset in the last link's frame (mm).
const TOOL: [f64; 3] = [80.0, 40.0, 150.0];
/// Links whose four errors are identified (the sixth link's errors repeat the tool offset's).
const ERROR_LINKS: usize = LINKS - 1;

/// Parameters: 4 errors on each of links 1–5 (HM δθ δβ δl δα for link 2, DH δθ δd δa δα
/// elsewhere), tool offset errors δx δy δz (mm), base offset errors δx δy (mm).
fn tcp(x: &[f64], q: &[f64; LINKS]) -> Point3<f64> {
    let base = &x[4 * ERROR_LINKS + 3..];
    let mut pose = Isometry3::translation(base[0], base[1], 0.0);
    for (l, nominal) in NOMINAL.iter().enumerate() {
        let e = if l < ERROR_LINKS {
            &x[4 * l..4 * l + 4]
        } else {
            &[0.0; 4][..]
        };
        let theta = q[l] + nominal[0] + e[0];
        pose *= if l == 1 {
            // Hayati–Mirmirani link for the parallel axes 2–3, Rz(θ) Tx(l) Rx(α) Ry(β)
            // (Eq. 2); nominal β = 0.
            Isometry3::rotation(Vector3::z() * theta)
                * Isometry3::translation(nominal[2] + e[2], 0.0, 0.0)
                * Isometry3::rotation(Vector3::x() * (nominal[3] + e[3]))
                * Isometry3::rotation(Vector3::y() * e[1])
        } else {
            // Denavit–Hartenberg link Rz(θ) Tz(d) Tx(a) Rx(α) (Eq. 1).
            Isometry3::rotation(Vector3::z() * theta)
                * Isometry3::translation(nominal[2] + e[2], 0.0, nominal[1] + e[1])
                * Isometry3::rotation(Vector3::x() * (nominal[3] + e[3]))
        };
    }
    let tool = &x[4 * ERROR_LINKS..4 * ERROR_LINKS + 3];
    pose *= Isometry3::translation(TOOL[0] + tool[0], TOOL[1] + tool[1], TOOL[2] + tool[2]);
    Point3::from(pose.translation.vector)
}

impl SyntheticCalibration {
    fn new(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // Lengths ±1 mm; angles ±2 mrad (θ, α, and the HM β of link 2 at index 5).
        let truth: Vec<f64> = (0..PARAMETERS)
            .map(|i| {
                let length = i >= 4 * ERROR_LINKS || (i != 5 && matches!(i % 4, 1 | 2));
                if length {
                    rng.random_range(-1.0..1.0)
                } else {
                    rng.random_range(-2e-3..2e-3)
                }
            })
            .collect();
        let joints: Vec<[f64; LINKS]> = (0..POSES)
            .map(|_| std::array::from_fn(|_| rng.random_range(-1.2..1.2)))
            .collect();
        let measured = joints
            .iter()
            .map(|q| {
                let p = tcp(&truth, q);
                p + Vector3::from_fn(|_, _| rng.random_range(-0.02..0.02))
            })
            .collect();
        SyntheticCalibration {
            joints,
            measured,
            bounds: vec![(f64::NEG_INFINITY, f64::INFINITY); PARAMETERS],
        }
    }

    fn residuals(&self, x: &[f64]) -> DVector<f64> {
        let mut r = DVector::zeros(3 * POSES);
        for (k, (q, m)) in self.joints.iter().zip(&self.measured).enumerate() {
            let p = tcp(x, q);
            r.fixed_rows_mut::<3>(3 * k).copy_from(&(m - p));
        }
        r
    }
}

impl Problem for SyntheticCalibration {
    fn parameter_names(&self) -> Vec<String> {
        (0..PARAMETERS).map(|i| format!("p{i}")).collect()
    }
    fn initial(&self) -> Vec<f64> {
        vec![0.0; PARAMETERS]
    }
    fn bounds(&self) -> Vec<(f64, f64)> {
        self.bounds.clone()
    }
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation> {
        let r = self.residuals(x);
        let mut jacobian = DMatrix::zeros(r.len(), PARAMETERS);
        let mut xp = x.to_vec();
        for i in 0..PARAMETERS {
            let h = 1e-6 * x[i].abs().max(1e-2);
            xp[i] = x[i] + h;
            let plus = self.residuals(&xp);
            xp[i] = x[i] - h;
            let minus = self.residuals(&xp);
            xp[i] = x[i];
            jacobian.set_column(i, &((plus - minus) / (2.0 * h)));
        }
        Ok(Evaluation {
            residuals: r.as_slice().to_vec(),
            jacobian,
        })
    }
}

fn bounded() -> SyntheticCalibration {
    let mut problem = SyntheticCalibration::new(11);
    // Tight boxes on a few length errors, so some bounds end up active.
    for i in [1, 6, 10, 14, 18] {
        problem.bounds[i] = (-0.1, 0.1);
    }
    problem
}

fn benches(c: &mut Criterion) {
    let mut free = SyntheticCalibration::new(11);
    let mut boxed = bounded();
    let mut solver = BoundedGaussNewton::default();

    // Say what is being timed: iterations, cost, active bounds.
    for (name, problem) in [("unbounded", &mut free), ("bounded", &mut boxed)] {
        let s = solver.solve(problem).expect("synthetic problem solves");
        eprintln!(
            "{name}: {} iterations, stop {}, cost {:.6e} mm², active bounds {:?}",
            s.iterations,
            s.stop.as_str(),
            s.cost,
            s.active_bounds
        );
    }

    c.bench_function("evaluate (27x3 residuals, 25 parameters)", |b| {
        let x = vec![0.0; PARAMETERS];
        b.iter(|| free.evaluate(black_box(&x)).unwrap())
    });
    c.bench_function("solve unbounded", |b| {
        b.iter(|| solver.solve(&mut free).unwrap())
    });
    c.bench_function("solve bounded (5 boxes)", |b| {
        b.iter(|| solver.solve(&mut boxed).unwrap())
    });

    // One Clarabel subproblem at the start point, bounds included.
    let x = vec![0.0; PARAMETERS];
    let eval = boxed.evaluate(&x).unwrap();
    let r = DVector::from_vec(eval.residuals);
    let normal = eval.jacobian.tr_mul(&eval.jacobian);
    let gradient = eval.jacobian.tr_mul(&r);
    let scale: Vec<f64> = eval
        .jacobian
        .column_iter()
        .map(|c| c.norm().max(1e-6))
        .collect();
    let names = boxed.parameter_names();
    let bounds = BoxBounds::combine(&names, &boxed.bounds, &Default::default()).unwrap();
    let subproblem = TrustRegionSubproblem {
        normal: &normal,
        gradient: &gradient,
        cost: 0.5 * r.norm_squared(),
        x: &x,
        bounds: &bounds,
        scale: &scale,
        mu: 1e-8,
    };
    c.bench_function("clarabel subproblem (25 parameters, 5 boxes, SOC)", |b| {
        b.iter(|| subproblem.step(black_box(100.0)).unwrap())
    });
}

criterion_group!(clarabel, benches);
criterion_main!(clarabel);
