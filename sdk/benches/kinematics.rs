//! Forward kinematics and Jacobians of the IRB2000 (Table 1), per pose.
//!
//! `cargo bench -p robcal-sdk --bench kinematics`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robcal_sdk::kinematics::Chain;
use robcal_sdk::kinematics::ik::{IkOptions, inverse_kinematics};
use robcal_sdk::model::RobotModelFile;

const IRB2000: &str = include_str!("../../configs/robots/irb2000.toml");

fn poses(chain: &Chain, n: usize) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    (0..n)
        .map(|_| {
            chain
                .joint_limits()
                .into_iter()
                .map(|(lo, hi)| rng.random_range(lo..hi))
                .collect()
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let model = RobotModelFile::from_toml(IRB2000, "irb2000.toml").unwrap();
    let chain = model.chain().clone();
    let delta: Vec<f64> = (0..chain.error_parameter_count())
        .map(|i| 1e-3 * i as f64)
        .collect();
    let qs = poses(&chain, 1024);
    let mut i = 0usize;
    let mut next = || {
        i = (i + 1) % qs.len();
        &qs[i]
    };

    c.bench_function("irb2000/forward", |b| {
        b.iter(|| black_box(chain.forward(black_box(next()), &delta)))
    });
    c.bench_function("irb2000/position", |b| {
        b.iter(|| black_box(chain.position(black_box(next()), &delta)))
    });
    c.bench_function("irb2000/parameter_jacobian (6x25)", |b| {
        b.iter(|| black_box(chain.parameter_jacobian(black_box(next()), &delta)))
    });
    let mut jac = nalgebra::Matrix6xX::zeros(delta.len());
    c.bench_function("irb2000/parameter_jacobian_into (6x25, reused)", |b| {
        b.iter(|| black_box(chain.parameter_jacobian_into(black_box(next()), &delta, &mut jac)))
    });
    // What one identification step does: the stacked 3m×25 position Jacobian of 10 000 poses.
    let many = poses(&chain, 10_000);
    let mut stacked = nalgebra::DMatrix::zeros(3 * many.len(), delta.len());
    c.bench_function("irb2000/stacked position Jacobian, 10000 poses", |b| {
        b.iter(|| {
            for (i, q) in many.iter().enumerate() {
                chain.parameter_jacobian_into(q, &delta, &mut jac);
                stacked
                    .view_mut((3 * i, 0), (3, jac.ncols()))
                    .copy_from(&jac.rows(0, 3));
            }
            black_box(&stacked);
        })
    });
    c.bench_function("irb2000/joint_jacobian (6x6)", |b| {
        b.iter(|| black_box(chain.joint_jacobian(black_box(next()), &delta)))
    });

    // IK from a seed 0.1 rad off, full pose.
    let targets: Vec<_> = qs.iter().map(|q| chain.forward(q, &delta)).collect();
    let seeds: Vec<Vec<f64>> = qs
        .iter()
        .map(|q| q.iter().map(|v| v + 0.05).collect())
        .collect();
    let options = IkOptions::default();
    let mut k = 0usize;
    c.bench_function("irb2000/inverse_kinematics", |b| {
        b.iter(|| {
            k = (k + 1) % targets.len();
            black_box(inverse_kinematics(&chain, &targets[k], &seeds[k], &delta, &options).ok())
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
