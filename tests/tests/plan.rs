//! Planning for observability on synthetic IRB2000 data: orientations chosen D-optimally from
//! a pool of feasible candidates against a random feasible choice, the plan file of
//! `robcal plan` measured on a robot with unknown errors and identified by `robcal identify`,
//! and that file against the plan of the straightforward exchange.

use std::process::Command;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robcal::identification::{CalibrationOptions, Observation, calibrate, position_errors};
use robcal::job::PlanSection;
use robcal::plan::accuracy::{predict, prior_magnitudes};
use robcal::plan::design::DesignSpace;
use robcal::plan::feasibility::Feasibility;
use robcal::plan::pool::{OrientationRange, candidates_along, tool_axis};
use robcal::plan::{Criterion, Method, PlanningIk};
use robcal_sdk::kinematics::ik::{MultiStartOptions, inverse_kinematics_nearest};
use robcal_sdk::kinematics::rotation_from_fixed_xyz;
use robcal_sdk::model::RobotModelFile;
use robcal_tests::observations;
use robcal_virtual_cell::robot::ErrorSigma;
use robcal_virtual_cell::synthetic::Scenario;

fn irb2000() -> RobotModelFile {
    let path = robcal_tests::workspace_root().join("configs/robots/irb2000.toml");
    robcal::io::load_robot(&path).unwrap()
}

/// Base 2 m away, turned 135°.
fn far_base() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(2000.0, 0.0, -600.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 135f64.to_radians()),
    )
}

/// Table 1-sized errors: σ 1 mm, 0.12°.
fn table1_sigma() -> ErrorSigma {
    ErrorSigma {
        length: 1.0,
        angle: 0.12f64.to_radians(),
    }
}

const NOISE_MM: f64 = 0.05;
const CENTER: [f64; 3] = [1100.0, 0.0, 900.0];
const SIDE: f64 = 600.0;

fn range(model: &RobotModelFile) -> OrientationRange {
    OrientationRange {
        nominal: rotation_from_fixed_xyz(0.0, 90f64.to_radians(), 0.0),
        tool_axis: tool_axis(model.chain(), &[0.0; 6]),
        cone: 30f64.to_radians(),
        turn: 90f64.to_radians(),
    }
}

/// `count` feasible poses at random positions in the cube and random orientations in range.
fn random_poses(model: &RobotModelFile, count: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
    let chain = model.chain();
    let feasibility = Feasibility::new(chain, &PlanSection::default(), true);
    let range = range(model);
    let mut out = Vec::new();
    let mut q = vec![0.0, 0.0, 0.0, 0.0, 0.5, 0.0];
    while out.len() < count {
        let p = Vector3::from(CENTER)
            + Vector3::from_fn(|_, _| rng.random_range(-SIDE / 2.0..=SIDE / 2.0));
        let target = Isometry3::from_parts(Translation3::from(p), range.draw(rng));
        if let Ok(sol) =
            inverse_kinematics_nearest(chain, &target, &q, &[], &MultiStartOptions::default())
            && feasibility.check(chain, &sol).is_ok()
        {
            q = sol.clone();
            out.push(sol);
        }
    }
    out
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Over 8 seeds (pool, truth and noise): 27 poses of a 600 mm cube, orientations chosen
/// D-optimally from ≥ 500 feasible candidates, predict and reach a lower error at held-out
/// random orientations than a random feasible orientation per position.
#[test]
fn d_optimal_orientations_beat_random_feasible_ones() {
    let model = irb2000();
    let chain = model.chain();
    let feasibility = Feasibility::new(chain, &PlanSection::default(), true);
    let range = range(&model);
    let positions = robcal::plan::cube_points(CENTER, SIDE, robcal::job::CubePattern::Grid27);
    let prior = prior_magnitudes(chain, 1.0, 0.1);
    let mut solver = robcal_tests::registry()
        .create::<dyn robcal_sdk::Solver>("lm", "", "test")
        .unwrap();
    let (mut predicted, mut measured) = ([0.0; 2], [0.0; 2]);
    let seeds = 8;
    for seed in 0..seeds {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut ik = PlanningIk::new(chain);
        let pool: Vec<Vec<Vec<f64>>> = candidates_along(
            &mut ik,
            chain,
            &positions,
            &range,
            &feasibility,
            20,
            80,
            &[0.0, 0.0, 0.0, 0.0, 0.5, 0.0],
            &mut rng,
        )
        .unwrap()
        .into_iter()
        .map(|c| c.into_iter().map(|c| c.joints).collect())
        .collect();
        let candidates: usize = pool.iter().map(Vec::len).sum();
        assert!(candidates >= 500, "seed {seed}: {candidates} candidates");
        let space = DesignSpace::new(
            chain,
            &pool,
            robcal::identification::options::DEFAULT_MIN_SINGULAR_RATIO,
        );
        let chosen = space.select(Criterion::D);
        let random: Vec<usize> = pool.iter().map(|c| rng.random_range(0..c.len())).collect();
        assert!(space.value(Criterion::D, &chosen) > space.value(Criterion::D, &random));
        let held = random_poses(&model, 100, &mut rng);
        let mut scenario =
            Scenario::with_random_errors(chain.clone(), table1_sigma(), 100 + seed, far_base());
        scenario.noise_sigma = NOISE_MM;
        scenario.seed = seed;
        let held_obs = observations(&scenario, &held);
        for (k, choice) in [chosen, random].iter().enumerate() {
            let q: Vec<Vec<f64>> = pool
                .iter()
                .zip(choice)
                .map(|(c, &i)| c[i].clone())
                .collect();
            predicted[k] += predict(
                chain,
                &q,
                &held,
                NOISE_MM * 3f64.sqrt(),
                &prior,
                robcal::identification::options::DEFAULT_MIN_SINGULAR_RATIO,
            )
            .noise_mean_mm
                / seeds as f64;
            let cal = calibrate(
                &model,
                &observations(&scenario, &q),
                solver.as_mut(),
                &CalibrationOptions::default(),
            )
            .unwrap();
            measured[k] += mean(&position_errors(chain, &cal.delta, &held_obs)) / seeds as f64;
        }
    }
    println!(
        "D-optimal: predicted {:.4} mm, measured {:.4} mm; random: predicted {:.4} mm, measured {:.4} mm",
        predicted[0], measured[0], predicted[1], measured[1]
    );
    assert!(predicted[0] < predicted[1], "predicted {predicted:?}");
    assert!(measured[0] < measured[1], "measured {measured:?}");
}

/// `robcal plan` of the default job into `dir`: the plan file's path.
fn plan_default_job(dir: &std::path::Path) -> std::path::PathBuf {
    let plan = dir.join("plan.csv");
    let job = robcal_tests::workspace_root().join("configs/jobs/irb2000-virtual.toml");
    let o = Command::new(robcal_tests::robcal_bin())
        .args([
            "plan",
            job.to_str().unwrap(),
            "--output",
            plan.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    plan
}

/// `robcal plan` writes the plan `robcal run` would execute; its calibration rows, measured on a
/// robot with unknown errors and identified by `robcal identify`, give a model whose error at
/// the plan's held-out poses (random orientations) is within 2× the noise floor.
#[test]
fn plan_file_calibration_rows_identify_a_model_good_across_orientations() {
    let dir = tempfile::tempdir().unwrap();
    let plan = plan_default_job(dir.path());
    let mut reader = csv::Reader::from_path(&plan).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(
        header,
        [
            "region", "role", "q1", "q2", "q3", "q4", "q5", "q6", "x", "y", "z", "rx", "ry", "rz"
        ]
    );
    let model = irb2000();
    let chain = model.chain();
    let (mut cal, mut held, mut roles) = (Vec::new(), Vec::new(), Vec::new());
    for row in reader.records() {
        let row = row.unwrap();
        let v: Vec<f64> = (2..14).map(|i| row[i].parse().unwrap()).collect();
        let q: Vec<f64> = v[..6].iter().map(|d| d.to_radians()).collect();
        // Every row's pose is the nominal model's TCP at its joints.
        let pose = chain.forward(&q, &[]);
        assert!((pose.translation.vector - Vector3::new(v[6], v[7], v[8])).norm() < 1e-3);
        let r = rotation_from_fixed_xyz(v[9].to_radians(), v[10].to_radians(), v[11].to_radians());
        assert!(pose.rotation.angle_to(&r) < 1e-6);
        roles.push(row[1].to_string());
        match &row[1] {
            "calibration" => cal.push((row[0].to_string(), q)),
            "held-out" => held.push(q),
            "validation" => {}
            other => panic!("unknown role {other}"),
        }
    }
    assert_eq!(cal.len(), 2 * 12 + 3 * 27);
    assert!(roles.iter().any(|r| r == "validation"));
    let mut scenario = Scenario::with_random_errors(chain.clone(), table1_sigma(), 77, far_base());
    scenario.noise_sigma = NOISE_MM;
    let cal_q: Vec<Vec<f64>> = cal.iter().map(|(_, q)| q.clone()).collect();
    let rows = scenario.generate(&cal_q).unwrap();
    let mut text = String::from("q1,q2,q3,q4,q5,q6,x,y,z,region\n");
    for ((region, _), r) in cal.iter().zip(&rows) {
        let q: Vec<String> = r.q.iter().map(|v| v.to_degrees().to_string()).collect();
        text.push_str(&format!(
            "{},{},{},{},{region}\n",
            q.join(","),
            r.measured.x,
            r.measured.y,
            r.measured.z
        ));
    }
    let data = dir.path().join("measurements.csv");
    std::fs::write(&data, text).unwrap();
    let identified = dir.path().join("identified.toml");
    let robot = robcal_tests::workspace_root().join("configs/robots/irb2000.toml");
    let o = Command::new(robcal_tests::robcal_bin())
        .args([
            "identify",
            "--robot",
            robot.to_str().unwrap(),
            "--data",
            data.to_str().unwrap(),
            "--output",
            identified.to_str().unwrap(),
            "--plugin-dir",
            robcal_tests::plugin_dir().to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fitted = robcal::io::load_robot(&identified).unwrap();
    let mut noise = scenario.clone();
    noise.seed = 5;
    let held_obs: Vec<Observation> = observations(&noise, &held);
    let errors = position_errors(fitted.chain(), &[], &held_obs);
    // The floor: the true robot's own error on the same noisy measurements.
    let truth: Vec<f64> = held
        .iter()
        .zip(&held_obs)
        .map(|(q, o)| {
            let p = far_base() * Point3::from(chain.with_delta(&scenario.delta).position(q, &[]));
            (o.position - p).norm()
        })
        .collect();
    println!(
        "identified from the plan: {:.4} mm at {} held-out poses; noise floor {:.4} mm",
        mean(&errors),
        held.len(),
        mean(&truth)
    );
    assert!(mean(&errors) <= 2.0 * mean(&truth));
}

/// `robcal plan` of the default job writes, byte for byte, the plan of the straightforward
/// paths (every candidate's criterion from its own information matrix, every target solved by
/// the multi-start IK) planned in this process: the same points, orientations and joints, the
/// same choice in every volume.
#[test]
fn the_default_jobs_plan_file_is_the_straightforward_exchanges() {
    let dir = tempfile::tempdir().unwrap();
    let written = plan_default_job(dir.path());
    let path = robcal_tests::workspace_root().join("configs/jobs/irb2000-virtual.toml");
    let job = robcal::job::Job::read(&path).unwrap();
    let model = robcal::pipeline::resolve::load_model(&job, &robcal_tests::registry()).unwrap();
    let straightforward =
        robcal::plan::make_plan_with(&job, &model, Method::STRAIGHTFORWARD).unwrap();
    assert_eq!(straightforward.designs.len(), 5);
    let expected = dir.path().join("straightforward.csv");
    let rows = robcal::pipeline::resolve::plan_file_rows(&straightforward);
    robcal::io::plan_file::write_plan(&expected, &model, rows).unwrap();
    let (written, expected) = (
        std::fs::read_to_string(&written).unwrap(),
        std::fs::read_to_string(&expected).unwrap(),
    );
    assert_eq!(written.lines().count(), 306);
    assert!(written == expected, "the plan files differ");
}
