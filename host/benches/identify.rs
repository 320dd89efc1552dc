//! Identification wall time on synthetic IRB2000 data, through the real solver plugins:
//! `lm` on 27 poses (the paper's 3×3×3 cube) and on 10 000 poses, and `clarabel` on the same
//! 27-pose problem, in one process so the ratio is meaningful.
//!
//! `cargo bench -p robcal --bench identify`

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use robcal::identification::{CalibrationOptions, Observation, calibrate};
use robcal::plugins::PluginRegistry;

mod synthetic;

fn observations(n: usize) -> (robcal_sdk::model::RobotModelFile, Vec<Observation>) {
    let model = synthetic::irb2000();
    let obs = synthetic::rows(&model, n)
        .into_iter()
        .map(|r| Observation {
            joints: r.q,
            position: r.measured,
            orientation: None,
            sigma: None,
            rotation_sigma: None,
            line: 0,
        })
        .collect();
    (model, obs)
}

fn bench(c: &mut Criterion) {
    let registry = PluginRegistry::discover(&[]).expect("plugins next to the bench binary");
    let options = CalibrationOptions::default();
    let mut group = c.benchmark_group("identify");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(5));
    let (model, small) = observations(27);
    for solver in ["lm", "clarabel"] {
        let mut s = registry
            .create::<dyn robcal_sdk::Solver>(solver, "", "bench")
            .unwrap();
        group.bench_function(format!("{solver}/27-poses"), |b| {
            b.iter(|| black_box(calibrate(&model, &small, s.as_mut(), &options).unwrap()))
        });
    }
    let (model, large) = observations(10_000);
    let mut s = registry
        .create::<dyn robcal_sdk::Solver>("lm", "", "bench")
        .unwrap();
    group.bench_function("lm/10000-poses", |b| {
        b.iter(|| black_box(calibrate(&model, &large, s.as_mut(), &options).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
