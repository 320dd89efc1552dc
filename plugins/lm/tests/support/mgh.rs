//! The Moré–Garbow–Hillstrom least-squares test problems (J. J. Moré, B. S. Garbow,
//! K. E. Hillstrom, "Testing unconstrained optimization software", ACM TOMS 7(1), 1981, 17–41;
//! the set MINPACK-1's `lmder` is tested on), with their standard starting points.
//!
//! **Minima are given as published, f = ‖r‖²** (the papers' sum of squares), not as the
//! solvers' cost ½‖r‖². The digits beyond those printed by MGH come from MINPACK runs and the
//! NIST StRD certified value (Osborne 1 = MGH17); every listed alternative is a local minimum
//! (or a limit at infinity) MGH name for that start.
//!
//! Shared by the `lm` and `clarabel` tests (`#[path]`-included), so both solve the same set.
#![allow(dead_code)]

use std::f64::consts::PI;

use nalgebra::DMatrix;
use robcal_sdk::{Evaluation, Problem, Result};

/// Residuals and Jacobian at x.
pub type Model = fn(&[f64]) -> (Vec<f64>, DMatrix<f64>);

/// One test problem.
#[derive(Clone)]
pub struct Mgh {
    /// MGH's name.
    pub name: &'static str,
    /// Number of residuals.
    pub m: usize,
    /// The standard starting point (n = its length).
    pub x0: Vec<f64>,
    /// Published minima of f = ‖r‖²: the global one first, then the local ones MGH report.
    pub minima: &'static [f64],
    /// Residuals and Jacobian.
    pub model: Model,
    /// Box on x (±∞ unless a bounded variant sets it).
    pub bounds: Vec<(f64, f64)>,
}

impl Mgh {
    fn new(name: &'static str, m: usize, x0: &[f64], minima: &'static [f64], model: Model) -> Self {
        Mgh {
            name,
            m,
            x0: x0.to_vec(),
            minima,
            model,
            bounds: vec![(f64::NEG_INFINITY, f64::INFINITY); x0.len()],
        }
    }

    /// f = ‖r(x)‖².
    pub fn f(&self, x: &[f64]) -> f64 {
        (self.model)(x).0.iter().map(|v| v * v).sum()
    }
}

impl Problem for Mgh {
    fn parameter_names(&self) -> Vec<String> {
        (1..=self.x0.len()).map(|i| format!("x{i}")).collect()
    }
    fn initial(&self) -> Vec<f64> {
        self.x0.clone()
    }
    fn bounds(&self) -> Vec<(f64, f64)> {
        self.bounds.clone()
    }
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation> {
        let (residuals, jacobian) = (self.model)(x);
        Ok(Evaluation {
            residuals,
            jacobian,
        })
    }
}

/// Every problem of the set.
pub fn all() -> Vec<Mgh> {
    vec![
        Mgh::new("linear full rank", 10, &[1.0; 5], &[5.0], linear_full_rank),
        Mgh::new(
            "linear rank 1",
            10,
            &[1.0; 5],
            &[90.0 / 42.0],
            linear_rank_1,
        ),
        Mgh::new("Rosenbrock", 2, &[-1.2, 1.0], &[0.0], rosenbrock),
        Mgh::new(
            "helical valley",
            3,
            &[-1.0, 0.0, 0.0],
            &[0.0],
            helical_valley,
        ),
        Mgh::new(
            "Powell singular",
            4,
            &[3.0, -1.0, 0.0, 1.0],
            &[0.0],
            powell_singular,
        ),
        Mgh::new(
            "Freudenstein-Roth",
            2,
            &[0.5, -2.0],
            &[0.0, 48.98425367924],
            freudenstein_roth,
        ),
        Mgh::new(
            "Bard",
            15,
            &[1.0, 1.0, 1.0],
            &[8.21487730658e-3, 17.4286937100670],
            bard,
        ),
        Mgh::new(
            "Kowalik-Osborne",
            11,
            &[0.25, 0.39, 0.415, 0.39],
            &[3.07505603849e-4, 1.02734e-3],
            kowalik_osborne,
        ),
        Mgh::new(
            "Meyer",
            16,
            &[0.02, 4000.0, 250.0],
            &[87.94585517067975],
            meyer,
        ),
        Mgh::new("Watson n=6", 31, &[0.0; 6], &[2.28767005355e-3], watson),
        Mgh::new(
            "Watson n=9",
            31,
            &[0.0; 9],
            &[1.3997601381012686e-6],
            watson,
        ),
        Mgh::new("Box 3-D", 10, &[0.0, 10.0, 20.0], &[0.0], box_3d),
        Mgh::new(
            "Jennrich-Sampson",
            10,
            &[0.3, 0.4],
            &[124.362182355615],
            jennrich_sampson,
        ),
        Mgh::new(
            "Brown-Dennis",
            20,
            &[25.0, 5.0, -5.0, -1.0],
            &[85822.2016263563],
            brown_dennis,
        ),
        Mgh::new(
            "Osborne 1",
            33,
            &[0.5, 1.5, -1.0, 0.01, 0.02],
            &[5.464894697482687e-5],
            osborne_1,
        ),
        Mgh::new(
            "Osborne 2",
            65,
            &[1.3, 0.65, 0.65, 0.7, 0.6, 3.0, 5.0, 7.0, 2.0, 4.5, 5.5],
            &[4.01377362935e-2],
            osborne_2,
        ),
        Mgh::new("Beale", 3, &[1.0, 1.0], &[0.0], beale),
        Mgh::new("Wood", 6, &[-3.0, -1.0, -3.0, -1.0], &[0.0], wood),
        Mgh::new(
            "Gaussian",
            15,
            &[0.4, 1.0, 0.0],
            &[1.12793276962e-8],
            gaussian,
        ),
    ]
}

/// The problem called `name`.
pub fn by_name(name: &str) -> Mgh {
    all()
        .into_iter()
        .find(|p| p.name == name)
        .unwrap_or_else(|| panic!("no MGH problem `{name}`"))
}

fn jac(m: usize, n: usize, f: impl FnMut(usize, usize) -> f64) -> DMatrix<f64> {
    DMatrix::from_fn(m, n, f)
}

fn linear_full_rank(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let (m, n) = (10, x.len());
    let s: f64 = x.iter().sum();
    let r = (0..m)
        .map(|i| {
            let base = -2.0 * s / m as f64 - 1.0;
            if i < n { x[i] + base } else { base }
        })
        .collect();
    let j = jac(m, n, |i, k| {
        (if i == k { 1.0 } else { 0.0 }) - 2.0 / m as f64
    });
    (r, j)
}

fn linear_rank_1(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let (m, n) = (10, x.len());
    let s: f64 = x.iter().enumerate().map(|(k, v)| (k + 1) as f64 * v).sum();
    let r = (0..m).map(|i| (i + 1) as f64 * s - 1.0).collect();
    (r, jac(m, n, |i, k| ((i + 1) * (k + 1)) as f64))
}

fn rosenbrock(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let r = vec![10.0 * (x[1] - x[0] * x[0]), 1.0 - x[0]];
    (
        r,
        DMatrix::from_row_slice(2, 2, &[-20.0 * x[0], 10.0, -1.0, 0.0]),
    )
}

fn helical_valley(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let theta = if x[0] > 0.0 {
        (x[1] / x[0]).atan() / (2.0 * PI)
    } else if x[0] < 0.0 {
        (x[1] / x[0]).atan() / (2.0 * PI) + 0.5
    } else {
        0.25f64.copysign(x[1])
    };
    let s = x[0] * x[0] + x[1] * x[1];
    let root = s.sqrt();
    let r = vec![10.0 * (x[2] - 10.0 * theta), 10.0 * (root - 1.0), x[2]];
    let t = 2.0 * PI * s;
    let j = DMatrix::from_row_slice(
        3,
        3,
        &[
            100.0 * x[1] / t,
            -100.0 * x[0] / t,
            10.0,
            10.0 * x[0] / root,
            10.0 * x[1] / root,
            0.0,
            0.0,
            0.0,
            1.0,
        ],
    );
    (r, j)
}

fn powell_singular(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let (s5, s10) = (5f64.sqrt(), 10f64.sqrt());
    let (a, b) = (x[1] - 2.0 * x[2], x[0] - x[3]);
    let r = vec![x[0] + 10.0 * x[1], s5 * (x[2] - x[3]), a * a, s10 * b * b];
    #[rustfmt::skip]
    let j = DMatrix::from_row_slice(4, 4, &[
        1.0, 10.0, 0.0, 0.0,
        0.0, 0.0, s5, -s5,
        0.0, 2.0 * a, -4.0 * a, 0.0,
        2.0 * s10 * b, 0.0, 0.0, -2.0 * s10 * b,
    ]);
    (r, j)
}

fn freudenstein_roth(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let y = x[1];
    let r = vec![
        -13.0 + x[0] + ((5.0 - y) * y - 2.0) * y,
        -29.0 + x[0] + ((y + 1.0) * y - 14.0) * y,
    ];
    let j = DMatrix::from_row_slice(
        2,
        2,
        &[
            1.0,
            y * (10.0 - 3.0 * y) - 2.0,
            1.0,
            y * (2.0 + 3.0 * y) - 14.0,
        ],
    );
    (r, j)
}

const BARD_Y: [f64; 15] = [
    0.14, 0.18, 0.22, 0.25, 0.29, 0.32, 0.35, 0.39, 0.37, 0.58, 0.73, 0.96, 1.34, 2.10, 4.39,
];

fn bard(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let mut r = vec![0.0; 15];
    let mut j = DMatrix::zeros(15, 3);
    for i in 0..15 {
        let u = (i + 1) as f64;
        let v = 15.0 - i as f64;
        let w = u.min(v);
        let d = v * x[1] + w * x[2];
        r[i] = BARD_Y[i] - (x[0] + u / d);
        j[(i, 0)] = -1.0;
        j[(i, 1)] = u * v / (d * d);
        j[(i, 2)] = u * w / (d * d);
    }
    (r, j)
}

const KOWALIK_Y: [f64; 11] = [
    0.1957, 0.1947, 0.1735, 0.1600, 0.0844, 0.0627, 0.0456, 0.0342, 0.0323, 0.0235, 0.0246,
];
const KOWALIK_U: [f64; 11] = [
    4.0, 2.0, 1.0, 0.5, 0.25, 0.167, 0.125, 0.1, 0.0833, 0.0714, 0.0625,
];

fn kowalik_osborne(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let mut r = vec![0.0; 11];
    let mut j = DMatrix::zeros(11, 4);
    for i in 0..11 {
        let u = KOWALIK_U[i];
        let num = u * (u + x[1]);
        let den = u * (u + x[2]) + x[3];
        r[i] = KOWALIK_Y[i] - x[0] * num / den;
        j[(i, 0)] = -num / den;
        j[(i, 1)] = -x[0] * u / den;
        j[(i, 2)] = x[0] * num * u / (den * den);
        j[(i, 3)] = x[0] * num / (den * den);
    }
    (r, j)
}

const MEYER_Y: [f64; 16] = [
    34780.0, 28610.0, 23650.0, 19630.0, 16370.0, 13720.0, 11540.0, 9744.0, 8261.0, 7030.0, 6005.0,
    5147.0, 4427.0, 3820.0, 3307.0, 2872.0,
];

fn meyer(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let mut r = vec![0.0; 16];
    let mut j = DMatrix::zeros(16, 3);
    for i in 0..16 {
        let d = 45.0 + 5.0 * (i + 1) as f64 + x[2];
        let e = (x[1] / d).exp();
        r[i] = x[0] * e - MEYER_Y[i];
        j[(i, 0)] = e;
        j[(i, 1)] = x[0] * e / d;
        j[(i, 2)] = -x[0] * e * x[1] / (d * d);
    }
    (r, j)
}

fn watson(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let n = x.len();
    let mut r = vec![0.0; 31];
    let mut j = DMatrix::zeros(31, n);
    for i in 0..29 {
        let t = (i + 1) as f64 / 29.0;
        let s: f64 = (0..n).map(|k| x[k] * t.powi(k as i32)).sum();
        let d: f64 = (1..n).map(|k| k as f64 * x[k] * t.powi(k as i32 - 1)).sum();
        r[i] = d - s * s - 1.0;
        for k in 0..n {
            let dk = if k == 0 {
                0.0
            } else {
                k as f64 * t.powi(k as i32 - 1)
            };
            j[(i, k)] = dk - 2.0 * s * t.powi(k as i32);
        }
    }
    r[29] = x[0];
    r[30] = x[1] - x[0] * x[0] - 1.0;
    j[(29, 0)] = 1.0;
    j[(30, 0)] = -2.0 * x[0];
    j[(30, 1)] = 1.0;
    (r, j)
}

fn box_3d(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let mut r = vec![0.0; 10];
    let mut j = DMatrix::zeros(10, 3);
    for i in 0..10 {
        let t = 0.1 * (i + 1) as f64;
        let (a, b) = ((-t * x[0]).exp(), (-t * x[1]).exp());
        let c = (-t).exp() - (-10.0 * t).exp();
        r[i] = a - b - x[2] * c;
        j[(i, 0)] = -t * a;
        j[(i, 1)] = t * b;
        j[(i, 2)] = -c;
    }
    (r, j)
}

fn jennrich_sampson(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let mut r = vec![0.0; 10];
    let mut j = DMatrix::zeros(10, 2);
    for i in 0..10 {
        let k = (i + 1) as f64;
        let (a, b) = ((k * x[0]).exp(), (k * x[1]).exp());
        r[i] = 2.0 + 2.0 * k - (a + b);
        j[(i, 0)] = -k * a;
        j[(i, 1)] = -k * b;
    }
    (r, j)
}

fn brown_dennis(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let mut r = vec![0.0; 20];
    let mut j = DMatrix::zeros(20, 4);
    for i in 0..20 {
        let t = (i + 1) as f64 / 5.0;
        let a = x[0] + t * x[1] - t.exp();
        let b = x[2] + x[3] * t.sin() - t.cos();
        r[i] = a * a + b * b;
        j[(i, 0)] = 2.0 * a;
        j[(i, 1)] = 2.0 * a * t;
        j[(i, 2)] = 2.0 * b;
        j[(i, 3)] = 2.0 * b * t.sin();
    }
    (r, j)
}

const OSBORNE1_Y: [f64; 33] = [
    0.844, 0.908, 0.932, 0.936, 0.925, 0.908, 0.881, 0.850, 0.818, 0.784, 0.751, 0.718, 0.685,
    0.658, 0.628, 0.603, 0.580, 0.558, 0.538, 0.522, 0.506, 0.490, 0.478, 0.467, 0.457, 0.448,
    0.438, 0.431, 0.424, 0.420, 0.414, 0.411, 0.406,
];

fn osborne_1(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let mut r = vec![0.0; 33];
    let mut j = DMatrix::zeros(33, 5);
    for i in 0..33 {
        let t = 10.0 * i as f64;
        let (a, b) = ((-t * x[3]).exp(), (-t * x[4]).exp());
        r[i] = OSBORNE1_Y[i] - (x[0] + x[1] * a + x[2] * b);
        j[(i, 0)] = -1.0;
        j[(i, 1)] = -a;
        j[(i, 2)] = -b;
        j[(i, 3)] = t * x[1] * a;
        j[(i, 4)] = t * x[2] * b;
    }
    (r, j)
}

const OSBORNE2_Y: [f64; 65] = [
    1.366, 1.191, 1.112, 1.013, 0.991, 0.885, 0.831, 0.847, 0.786, 0.725, 0.746, 0.679, 0.608,
    0.655, 0.616, 0.606, 0.602, 0.626, 0.651, 0.724, 0.649, 0.649, 0.694, 0.644, 0.624, 0.661,
    0.612, 0.558, 0.533, 0.495, 0.500, 0.423, 0.395, 0.375, 0.372, 0.391, 0.396, 0.405, 0.428,
    0.429, 0.523, 0.562, 0.607, 0.653, 0.672, 0.708, 0.633, 0.668, 0.645, 0.632, 0.591, 0.559,
    0.597, 0.625, 0.739, 0.710, 0.729, 0.720, 0.636, 0.581, 0.428, 0.292, 0.162, 0.098, 0.054,
];

fn osborne_2(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let mut r = vec![0.0; 65];
    let mut j = DMatrix::zeros(65, 11);
    for i in 0..65 {
        let t = i as f64 / 10.0;
        let e1 = (-t * x[4]).exp();
        let mut model = x[0] * e1;
        j[(i, 0)] = -e1;
        j[(i, 4)] = t * x[0] * e1;
        for k in 1..4 {
            // Gaussian term k: amplitude x[k], rate x[k + 4], centre x[k + 7].
            let d = t - x[k + 7];
            let e = (-x[k + 4] * d * d).exp();
            model += x[k] * e;
            j[(i, k)] = -e;
            j[(i, k + 4)] = x[k] * d * d * e;
            j[(i, k + 7)] = -2.0 * x[k] * x[k + 4] * d * e;
        }
        r[i] = OSBORNE2_Y[i] - model;
    }
    (r, j)
}

fn beale(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let y = [1.5, 2.25, 2.625];
    let mut r = vec![0.0; 3];
    let mut j = DMatrix::zeros(3, 2);
    for i in 0..3 {
        let p = (i + 1) as i32;
        r[i] = y[i] - x[0] * (1.0 - x[1].powi(p));
        j[(i, 0)] = -(1.0 - x[1].powi(p));
        j[(i, 1)] = x[0] * p as f64 * x[1].powi(p - 1);
    }
    (r, j)
}

fn wood(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let (s90, s10) = (90f64.sqrt(), 10f64.sqrt());
    let r = vec![
        10.0 * (x[1] - x[0] * x[0]),
        1.0 - x[0],
        s90 * (x[3] - x[2] * x[2]),
        1.0 - x[2],
        s10 * (x[1] + x[3] - 2.0),
        (x[1] - x[3]) / s10,
    ];
    #[rustfmt::skip]
    let j = DMatrix::from_row_slice(6, 4, &[
        -20.0 * x[0], 10.0, 0.0, 0.0,
        -1.0, 0.0, 0.0, 0.0,
        0.0, 0.0, -2.0 * s90 * x[2], s90,
        0.0, 0.0, -1.0, 0.0,
        0.0, s10, 0.0, s10,
        0.0, 1.0 / s10, 0.0, -1.0 / s10,
    ]);
    (r, j)
}

const GAUSSIAN_Y: [f64; 15] = [
    0.0009, 0.0044, 0.0175, 0.0540, 0.1295, 0.2420, 0.3521, 0.3989, 0.3521, 0.2420, 0.1295, 0.0540,
    0.0175, 0.0044, 0.0009,
];

fn gaussian(x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let mut r = vec![0.0; 15];
    let mut j = DMatrix::zeros(15, 3);
    for i in 0..15 {
        let t = (7.0 - i as f64) / 2.0;
        let d = t - x[2];
        let e = (-0.5 * x[1] * d * d).exp();
        r[i] = x[0] * e - GAUSSIAN_Y[i];
        j[(i, 0)] = e;
        j[(i, 1)] = -0.5 * x[0] * d * d * e;
        j[(i, 2)] = x[0] * x[1] * d * e;
    }
    (r, j)
}

/// Largest relative difference between the analytic Jacobian and central differences at x.
pub fn jacobian_error(p: &Mgh, x: &[f64]) -> f64 {
    let (_, j) = (p.model)(x);
    let mut worst: f64 = 0.0;
    for k in 0..x.len() {
        let h = 1e-6 * (1.0 + x[k].abs());
        let (mut a, mut b) = (x.to_vec(), x.to_vec());
        a[k] += h;
        b[k] -= h;
        let (ra, rb) = ((p.model)(&a).0, (p.model)(&b).0);
        let scale = j.column(k).amax().max(1.0);
        for i in 0..p.m {
            let fd = (ra[i] - rb[i]) / (2.0 * h);
            worst = worst.max((fd - j[(i, k)]).abs() / scale);
        }
    }
    worst
}
