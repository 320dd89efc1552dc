//! Planning time of the default job: the whole plan (candidate pools, selection, held-out and
//! validation draws), and per volume the pool of one 27-point cube and its D-optimal selection.
//!
//! `cargo bench -p robcal --bench plan`

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robcal::job::{CubePattern, Job};
use robcal::plan::Criterion as Design;
use robcal::plan::design::DesignSpace;
use robcal::plan::feasibility::Feasibility;
use robcal::plan::pool::{OrientationRange, candidates_at, tool_axis};
use robcal::plan::{cube_points, make_plan};
use robcal_sdk::kinematics::rotation_from_fixed_xyz;

fn bench(c: &mut Criterion) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let job = Job::read(&root.join("configs/jobs/irb2000-virtual.toml")).unwrap();
    let model = robcal::io::load_robot(&root.join("configs/robots/irb2000.toml")).unwrap();
    let chain = model.chain();
    let plan = make_plan(&job, &model).unwrap();
    for d in &plan.designs {
        println!("{}: pool of {} feasible candidates", d.region, d.candidates);
    }
    let mut group = c.benchmark_group("plan");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(20));
    group.bench_function("default_job/make_plan", |b| {
        b.iter(|| make_plan(black_box(&job), &model).unwrap())
    });
    let range = OrientationRange {
        nominal: rotation_from_fixed_xyz(0.0, 90f64.to_radians(), 0.0),
        tool_axis: tool_axis(chain, &[0.0; 6]),
        cone: job.plan.cone.to_radians(),
        turn: job.plan.turn.to_radians(),
    };
    let feasibility = Feasibility::new(chain, &job.plan, true);
    let positions = cube_points([1100.0, 0.0, 900.0], 600.0, CubePattern::Grid27);
    let pool = || -> Vec<Vec<Vec<f64>>> {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut start = vec![0.0; 6];
        positions
            .iter()
            .map(|p| {
                let c = candidates_at(chain, *p, &range, &feasibility, 20, 80, &start, &mut rng)
                    .unwrap();
                start = c[0].joints.clone();
                c.into_iter().map(|c| c.joints).collect()
            })
            .collect()
    };
    group.bench_function("cube27/pool_540", |b| b.iter(pool));
    let joints = pool();
    group.bench_function("cube27/design_space", |b| {
        b.iter(|| {
            DesignSpace::new(
                chain,
                black_box(&joints),
                robcal::identification::calibration::DEFAULT_MIN_SINGULAR_RATIO,
            )
        })
    });
    let space = DesignSpace::new(
        chain,
        &joints,
        robcal::identification::calibration::DEFAULT_MIN_SINGULAR_RATIO,
    );
    group.bench_function("cube27/select_d_optimal", |b| {
        b.iter(|| space.select(black_box(Design::D)))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
