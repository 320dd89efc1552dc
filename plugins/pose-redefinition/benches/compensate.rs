//! Compensated targets per second: a batch of 100 000 IRB2000 targets along a program path,
//! calibrated model = nominal + realistic errors (base placement, ±0.5 mm, ±0.05°).
//!
//! `cargo bench -p robcal-pose-redefinition --bench compensate`

use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::Isometry3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use robcal_pose_redefinition::PoseRedefinition;
use robcal_sdk::model::RobotModelFile;
use robcal_sdk::{CompensationRequest, Compensator};

const IRB2000: &str = include_str!("../../../configs/robots/irb2000.toml");
const TARGETS: usize = 100_000;

fn calibrated_model() -> String {
    let model = RobotModelFile::from_toml(IRB2000, "irb2000.toml").expect("shipped model");
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let delta: Vec<f64> = model
        .chain()
        .error_parameters()
        .iter()
        .map(|p| match p.name.as_str() {
            "B.Tx" => 1250.0,
            "B.Ty" => -430.0,
            "B.Tz" => 210.0,
            "B.Rz" => 32.0f64.to_radians(),
            _ if p.kind.is_rotation() => rng.random_range(-0.05f64..0.05).to_radians(),
            _ => rng.random_range(-0.5..0.5),
        })
        .collect();
    model.with_delta(&delta).to_toml()
}

/// Desired poses along a smooth joint-space path (as a robot program visits them), reachable
/// by the calibrated robot, in the measuring frame.
fn targets(calibrated: &str) -> Vec<Isometry3<f64>> {
    let chain = RobotModelFile::from_toml(calibrated, "calibrated")
        .expect("calibrated model")
        .chain()
        .clone();
    let amplitude = [50.0f64, 25.0, 15.0, 80.0, 30.0, 80.0].map(f64::to_radians);
    let centre = [0.0f64, 5.0, 0.0, 0.0, 50.0, 0.0].map(f64::to_radians);
    let frequency = [1.0, 1.7, 2.3, 3.1, 2.9, 3.7];
    (0..TARGETS)
        .map(|i| {
            let t = i as f64 / TARGETS as f64 * std::f64::consts::TAU;
            let q: Vec<f64> = (0..6)
                .map(|j| centre[j] + amplitude[j] * (frequency[j] * t).sin())
                .collect();
            chain.forward(&q, &[])
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let calibrated = calibrated_model();
    let targets = targets(&calibrated);
    let request = |n: usize| CompensationRequest {
        nominal: IRB2000.to_string(),
        calibrated: calibrated.clone(),
        targets: targets[..n].to_vec(),
        seed: vec![0.0, 0.0, 0.0, 0.0, 50f64.to_radians(), 0.0],
        controller_frame: None,
    };
    let mut group = c.benchmark_group("compensate");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(1));
    group.measurement_time(Duration::from_secs(5));
    // The headline figure is the linearised batch of 100 000; the iterated variant runs on a
    // shorter batch of the same path so the whole bench stays under a minute.
    for (name, settings, n) in [
        ("linearised_100k", "", TARGETS),
        ("iterated_20k", "iterate = true", TARGETS / 5),
    ] {
        let request = request(n);
        let mut compensator = PoseRedefinition::from_settings(settings).expect("settings");
        // Fail loudly if the benchmark would measure failing targets.
        let results = compensator.compensate(&request).expect("request");
        let failed = results.iter().filter(|r| r.is_err()).count();
        assert_eq!(failed, 0, "{name}: {failed} targets failed");
        group.throughput(Throughput::Elements(n as u64));
        group.bench_function(name, |b| {
            b.iter(|| compensator.compensate(&request).expect("request"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
