//! Planning time of the default job: the whole plan (candidate pools, selection, held-out and
//! validation draws), and per volume the pool of one 27-point cube, its design space and its
//! D-optimal selection; each beside its baseline in the same process (the whole plan by the
//! straightforward paths — every target solved by the multi-start IK, the exchange recomputing
//! every candidate's criterion — and with the IK alone exhaustive, the pool with an IK prepared
//! per target and no reach check, the design space with dense products on one core, the
//! selection recomputing every candidate's criterion), after checking both give the same
//! result. The ratios are printed at the end, from alternating runs.
//!
//! `cargo bench -p robcal --bench plan`

mod baseline;

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robcal::identification::options::DEFAULT_MIN_SINGULAR_RATIO as RATIO;
use robcal::job::{CubePattern, Job};
use robcal::plan::Criterion as Design;
use robcal::plan::design::DesignSpace;
use robcal::plan::feasibility::Feasibility;
use robcal::plan::pool::{OrientationRange, candidates_along, tool_axis};
use robcal::plan::{Method, PlanningIk, cube_points, make_plan, make_plan_with};
use robcal_sdk::kinematics::rotation_from_fixed_xyz;

/// Median wall time (ms) of `runs` calls of each of `a` and `b`, run alternately.
fn alternate(runs: usize, mut a: impl FnMut(), mut b: impl FnMut()) -> (f64, f64) {
    let (mut ta, mut tb) = (Vec::new(), Vec::new());
    for _ in 0..runs {
        let t = Instant::now();
        a();
        ta.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        b();
        tb.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    (median(ta), median(tb))
}

fn bench(c: &mut Criterion) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let job = Job::read(&root.join("configs/jobs/irb2000-virtual.toml")).unwrap();
    let model = robcal::io::load_robot(&root.join("configs/robots/irb2000.toml")).unwrap();
    let chain = model.chain();
    let plan = make_plan(&job, &model).unwrap();
    for d in &plan.designs {
        println!("{}: pool of {} feasible candidates", d.region, d.candidates);
    }
    let straightforward_plan = || make_plan_with(&job, &model, Method::STRAIGHTFORWARD);
    assert!(
        straightforward_plan().unwrap() == plan,
        "the straightforward paths plan otherwise"
    );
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
        let mut ik = PlanningIk::new(chain);
        candidates_along(
            &mut ik,
            chain,
            &positions,
            &range,
            &feasibility,
            20,
            80,
            &[0.0; 6],
            &mut rng,
        )
        .unwrap()
        .into_iter()
        .map(|c| c.into_iter().map(|c| c.joints).collect())
        .collect()
    };
    let baseline_pool = || -> Vec<Vec<Vec<f64>>> {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut start = vec![0.0; 6];
        positions
            .iter()
            .map(|p| {
                let c = baseline::candidates_at(
                    chain,
                    *p,
                    &range,
                    &feasibility,
                    20,
                    80,
                    &start,
                    &mut rng,
                );
                start = c[0].clone();
                c
            })
            .collect()
    };
    let joints = pool();
    assert_eq!(baseline_pool(), joints, "the baseline pool differs");
    let space = DesignSpace::new(chain, &joints, RATIO);
    assert_eq!(
        baseline::design_blocks(chain, &joints),
        space.blocks,
        "the baseline design space differs"
    );
    assert_eq!(
        space.select_recomputing(Design::D),
        space.select(Design::D),
        "the straightforward exchange chooses otherwise"
    );

    let mut group = c.benchmark_group("plan");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));
    group.bench_function("default_job/make_plan", |b| {
        b.iter(|| make_plan(black_box(&job), &model).unwrap())
    });
    group.bench_function("default_job/make_plan_straightforward", |b| {
        b.iter(|| straightforward_plan().unwrap())
    });
    group.bench_function("cube27/pool_540", |b| b.iter(pool));
    group.bench_function("cube27/pool_540_ik_per_target", |b| b.iter(baseline_pool));
    group.bench_function("cube27/design_space", |b| {
        b.iter(|| DesignSpace::new(chain, black_box(&joints), RATIO))
    });
    group.bench_function("cube27/design_space_dense", |b| {
        b.iter(|| baseline::design_blocks(chain, black_box(&joints)))
    });
    group.bench_function("cube27/select_d_optimal", |b| {
        b.iter(|| space.select(black_box(Design::D)))
    });
    group.bench_function("cube27/select_d_optimal_recomputing", |b| {
        b.iter(|| space.select_recomputing(black_box(Design::D)))
    });
    group.finish();

    println!("ratios from alternating runs in this process (median ms):");
    let exhaustive_ik = Method {
        exhaustive_ik: true,
        ..Method::FAST
    };
    assert!(
        make_plan_with(&job, &model, exhaustive_ik).unwrap() == plan,
        "the exhaustive IK plans otherwise"
    );
    let rows: [(&str, (f64, f64)); 5] = [
        (
            "default_job make_plan vs straightforward paths",
            alternate(
                9,
                || drop(black_box(make_plan(&job, &model))),
                || drop(black_box(straightforward_plan())),
            ),
        ),
        (
            "default_job make_plan vs every target solved by the multi-start IK",
            alternate(
                9,
                || drop(black_box(make_plan(&job, &model))),
                || drop(black_box(make_plan_with(&job, &model, exhaustive_ik))),
            ),
        ),
        (
            "cube27 pool vs IK per target",
            alternate(
                9,
                || drop(black_box(pool())),
                || drop(black_box(baseline_pool())),
            ),
        ),
        (
            "cube27 design space vs dense",
            alternate(
                21,
                || drop(black_box(DesignSpace::new(chain, &joints, RATIO))),
                || drop(black_box(baseline::design_blocks(chain, &joints))),
            ),
        ),
        (
            "cube27 select D vs recomputing",
            alternate(
                21,
                || drop(black_box(space.select(Design::D))),
                || drop(black_box(space.select_recomputing(Design::D))),
            ),
        ),
    ];
    for (name, (fast, base)) in rows {
        println!(
            "  {name}: {fast:.2} ms vs {base:.2} ms, ratio {:.2}",
            base / fast
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
