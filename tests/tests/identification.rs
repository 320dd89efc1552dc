//! Parameter identification on synthetic IRB2000 data, through the real `lm` and `clarabel`
//! plugins (loaded by dlopen): accuracy against the statistical floor, exact recovery without
//! noise, rank deficiency, bounds.

use nalgebra::{Point3, Vector3};
use robcal::identification::{
    Calibration, CalibrationOptions, Observation, calibrate, position_errors,
};
use robcal_sdk::Solver;
use robcal_sdk::model::RobotModelFile;
use robcal_tests::observations;
use robcal_tests::poses::{far_base, joints, mean, random_points_in_cube};
use robcal_virtual_cell::robot::ErrorSigma;
use robcal_virtual_cell::synthetic::{CubeLayout, Scenario, cube_points};

fn irb2000() -> RobotModelFile {
    let path = robcal_tests::workspace_root().join("configs/robots/irb2000.toml");
    robcal::io::load_robot(&path).unwrap()
}

fn solver(name: &str, settings: &str) -> Box<dyn Solver> {
    robcal_tests::registry()
        .create::<dyn robcal_sdk::Solver>(name, settings, "test")
        .unwrap()
}

fn calibrate_with(
    model: &RobotModelFile,
    obs: &[Observation],
    solver: &mut dyn Solver,
) -> Calibration {
    calibrate(model, obs, solver, &CalibrationOptions::default()).unwrap()
}

const CENTER: Point3<f64> = Point3::new(1100.0, 0.0, 900.0);

/// The headline accuracy check: over 8 seeds, the calibrated model's mean error on 100 held-out
/// poses is within 12 % (on average) of the true model's own error on them.
#[test]
fn calibrated_model_reaches_the_statistical_floor() {
    let model = irb2000();
    let chain = model.chain().clone();
    let grid = cube_points(&CENTER, 600.0, CubeLayout::Grid27);
    let q_cal = joints(&model, &grid, 0.0, 0);
    let held = random_points_in_cube(CENTER, 600.0, 100, 99);
    let q_held = joints(&model, &held, 0.0, 0);
    let sigma = ErrorSigma {
        length: 0.5,
        angle: 0.4f64.to_radians(),
    };
    let mut ratios = Vec::new();
    for seed in 1..=8u64 {
        let mut scenario = Scenario::with_random_errors(chain.clone(), sigma, seed, far_base());
        scenario.noise_sigma = 0.05;
        scenario.seed = 100 + seed;
        let fit = observations(&scenario, &q_cal);
        let mut held_scenario = scenario.clone();
        held_scenario.seed = 200 + seed;
        let test = observations(&held_scenario, &q_held);
        let mut lm = solver("lm", "");
        let result = calibrate_with(&model, &fit, lm.as_mut());
        assert!(
            result.before.mean >= 1.0,
            "seed {seed}: errors before calibration only {:.3} mm",
            result.before.mean
        );
        let calibrated = mean(&position_errors(&chain, &result.delta, &test));
        // The true model: nominal + true δ, with the base placed exactly.
        let truth: Vec<f64> = test
            .iter()
            .zip(held_scenario.generate(&q_held).unwrap())
            .map(|(o, _)| {
                let p = scenario.base
                    * Point3::from(chain.forward(&o.joints, &scenario.delta).translation.vector);
                (o.position - p).norm()
            })
            .collect();
        let ratio = calibrated / mean(&truth);
        println!(
            "seed {seed}: before {:.3} mm, calibrated {calibrated:.4} mm, true model {:.4} mm, ratio {ratio:.3}",
            result.before.mean,
            mean(&truth)
        );
        ratios.push(ratio);
    }
    let avg = mean(&ratios);
    let worst = ratios.iter().copied().fold(0.0, f64::max);
    println!("mean ratio {avg:.3}, worst {worst:.3}");
    assert!(avg <= 1.12, "mean ratio {avg:.3} > 1.12 ({ratios:?})");
    assert!(worst <= 1.25, "worst ratio {worst:.3} > 1.25 ({ratios:?})");
}

/// Noise-free data with the TCP orientation varied: every identifiable parameter comes back to
/// 1e-6 (mm / rad), and B.Tz/1.Tz are flagged as one group that cannot be told apart, of which
/// 1.Tz is fitted.
#[test]
fn noise_free_data_recover_the_true_parameters() {
    let model = irb2000();
    let chain = model.chain().clone();
    let grid = cube_points(&CENTER, 600.0, CubeLayout::Grid27);
    let q = joints(&model, &grid, 15f64.to_radians(), 3);
    let sigma = ErrorSigma {
        length: 0.5,
        angle: 0.25f64.to_radians(),
    };
    let mut scenario = Scenario::with_random_errors(chain.clone(), sigma, 5, far_base());
    scenario.noise_sigma = 0.0;
    let obs = observations(&scenario, &q);
    let mut lm = solver("lm", "");
    let result = calibrate_with(&model, &obs, lm.as_mut());
    assert_eq!(
        result.identifiability.rank, 24,
        "{:?}",
        result.identifiability
    );
    assert!(
        result
            .identifiability
            .groups
            .iter()
            .any(|g| g.contains(&"B.Tz".to_string()) && g.contains(&"1.Tz".to_string())),
        "groups {:?}",
        result.identifiability.groups
    );
    // The truth in the model's parametrisation: the base link carries the placement.
    let names = chain.error_parameters();
    let base = far_base();
    let angles = robcal_sdk::kinematics::intrinsic_xyz_from_rotation(&base.rotation);
    let mut truth = scenario.delta.clone();
    let t = base.translation.vector;
    truth[..6].copy_from_slice(&[t.x, t.y, t.z, angles[0], angles[1], angles[2]]);
    for (i, p) in result.parameters.iter().enumerate() {
        if p.name == "B.Tz" || p.name == "1.Tz" {
            // One of the pair is fitted: the link's offset, the base's left at its
            // registration (the base comes last in the order of preference).
            assert_eq!(p.identifiable, p.name == "1.Tz", "{p:?}");
            continue;
        }
        assert!(p.identifiable, "{} not identifiable", p.name);
        let err = (result.delta[i] - truth[i]).abs();
        assert!(
            err < 1e-6,
            "{}: identified {:.9}, true {:.9}",
            names[i].name,
            result.delta[i],
            truth[i]
        );
    }
    // B.Tz and 1.Tz always enter as a sum: the sum is exact.
    let (bz, z1) = (2, 6);
    let sum_err = (result.delta[bz] + result.delta[z1] - truth[bz] - truth[z1]).abs();
    assert!(sum_err < 1e-6, "B.Tz + 1.Tz off by {sum_err}");
    assert!(
        result.after.mean < 1e-6,
        "residual {:.3e} mm",
        result.after.mean
    );
}

/// One fixed TCP orientation, position only: at the nominal model 8 of the 25 directions are
/// undetermined (rank 17, as the report says); the robot's own errors turn the tool a little
/// from pose to pose, which makes most of them visible at the fit, and noise-free data then
/// fit them too, so the model is exact at poses of that orientation.
#[test]
fn one_fixed_orientation_leaves_eight_directions_and_stays_accurate() {
    let model = irb2000();
    let chain = model.chain().clone();
    let grid = cube_points(&CENTER, 600.0, CubeLayout::Grid27);
    let q = joints(&model, &grid, 0.0, 0);
    let held = random_points_in_cube(CENTER, 600.0, 50, 7);
    let q_held = joints(&model, &held, 0.0, 0);
    let sigma = ErrorSigma {
        length: 0.5,
        angle: 0.25f64.to_radians(),
    };
    let mut scenario = Scenario::with_random_errors(chain.clone(), sigma, 2, far_base());
    scenario.noise_sigma = 0.0;
    let obs = observations(&scenario, &q);
    let mut lm = solver("lm", "");
    let result = calibrate_with(&model, &obs, lm.as_mut());
    assert_eq!(
        result.identifiability.rank, 17,
        "{:?}",
        result.identifiability.singular_values
    );
    let not_fitted = result.parameters.iter().filter(|p| !p.identifiable).count();
    assert!((1..8).contains(&not_fitted), "{:#?}", result.parameters);
    let test = observations(&scenario, &q_held);
    let err = mean(&position_errors(&chain, &result.delta, &test));
    println!("{not_fitted} not fitted; held-out error {err:.3e} mm");
    assert!(
        err < 1e-6,
        "held-out error {err:.3e} mm at the calibration orientation"
    );
    assert!(result.delta.iter().all(|d| d.is_finite() && d.abs() < 1e4));
}

/// The Clarabel solver reaches the LM optimum when bounds are inactive, sits on a bound that
/// the optimum violates (and says so), and survives Table 1's rank deficiency.
#[test]
fn clarabel_matches_lm_and_respects_bounds() {
    let model = irb2000();
    let chain = model.chain().clone();
    let grid = cube_points(&CENTER, 600.0, CubeLayout::Grid27);
    let q = joints(&model, &grid, 15f64.to_radians(), 1);
    let sigma = ErrorSigma {
        length: 0.5,
        angle: 0.25f64.to_radians(),
    };
    let mut scenario = Scenario::with_random_errors(chain.clone(), sigma, 4, far_base());
    scenario.noise_sigma = 0.05;
    let obs = observations(&scenario, &q);
    let mut lm = solver("lm", "");
    let a = calibrate_with(&model, &obs, lm.as_mut());
    let mut cl = solver("clarabel", "");
    let b = calibrate_with(&model, &obs, cl.as_mut());
    let rel = (a.solution.cost - b.solution.cost).abs() / a.solution.cost;
    assert!(
        rel < 1e-8,
        "costs lm {} clarabel {} (rel {rel:e})",
        a.solution.cost,
        b.solution.cost
    );
    for (pa, pb) in a.parameters.iter().zip(&b.parameters) {
        if let Some(se) = pa.std_error {
            assert!(
                (pa.delta - pb.delta).abs() <= se,
                "{}: lm {} clarabel {} (σ {se})",
                pa.name,
                pa.delta,
                pb.delta
            );
        }
    }
    // A bound the unconstrained optimum violates: 2.Tx (mm) held within ±0.05 of zero.
    let i = a.parameters.iter().position(|p| p.name == "2.Tx").unwrap();
    let free = a.parameters[i].delta;
    assert!(
        free.abs() > 0.1,
        "choose a parameter whose optimum lies outside the bound ({free})"
    );
    // Bounds go to the solver in internal units (mm for 2.Tx).
    let mut bounded = solver("clarabel", "[bounds]\n\"2.Tx\" = [-0.05, 0.05]\n");
    let c = calibrate_with(&model, &obs, bounded.as_mut());
    let p = &c.parameters[i];
    assert!(
        (p.delta.abs() - 0.05).abs() < 1e-6,
        "2.Tx = {} should sit on the bound",
        p.delta
    );
    assert!(p.at_bound, "the report must list the active bound");
    assert!(
        c.solution.cost > b.solution.cost,
        "a bound that binds costs something"
    );
    let others_moved = c
        .parameters
        .iter()
        .zip(&b.parameters)
        .filter(|(x, y)| x.name != "2.Tx" && (x.delta - y.delta).abs() > 1e-6)
        .count();
    assert!(others_moved > 0, "the other parameters are re-fitted");
    println!(
        "lm {} iterations, clarabel {} iterations, bounded {} iterations",
        a.solution.iterations, b.solution.iterations, c.solution.iterations
    );
    let _ = chain;
}

/// Bounds written in the robot TOML (`bounds = { l = [lo, hi] }`, mm) reach the bounded solver
/// through the identification problem.
#[test]
fn bounds_in_the_robot_file_bind_in_the_clarabel_solver() {
    let text =
        std::fs::read_to_string(robcal_tests::workspace_root().join("configs/robots/irb2000.toml"))
            .unwrap();
    let bounded_text = text.replacen(
        "l = 710.0\nalpha = 0.0\nbeta = 0.0\nidentify = [\"theta\", \"l\", \"alpha\", \"beta\"]",
        "l = 710.0\nalpha = 0.0\nbeta = 0.0\nidentify = [\"theta\", \"l\", \"alpha\", \"beta\"]\nbounds = { l = [-0.05, 0.05] }",
        1,
    );
    assert_ne!(
        bounded_text, text,
        "link 2 of irb2000.toml no longer reads as expected"
    );
    let bounded = RobotModelFile::from_toml(&bounded_text, "bounded irb2000").unwrap();
    let model = irb2000();
    let grid = cube_points(&CENTER, 600.0, CubeLayout::Grid27);
    let q = joints(&model, &grid, 15f64.to_radians(), 1);
    let sigma = ErrorSigma {
        length: 0.5,
        angle: 0.25f64.to_radians(),
    };
    let mut scenario = Scenario::with_random_errors(model.chain().clone(), sigma, 4, far_base());
    scenario.noise_sigma = 0.05;
    let obs = observations(&scenario, &q);
    let mut cl = solver("clarabel", "");
    let free = calibrate_with(&model, &obs, cl.as_mut());
    let i = free
        .parameters
        .iter()
        .position(|p| p.name == "2.Tx")
        .unwrap();
    assert!(
        free.parameters[i].delta.abs() > 0.1,
        "the free optimum must violate the bound"
    );
    let c = calibrate_with(&bounded, &obs, cl.as_mut());
    let p = &c.parameters[i];
    assert!(
        (p.delta.abs() - 0.05).abs() < 1e-6 && p.at_bound,
        "2.Tx = {} at_bound {}",
        p.delta,
        p.at_bound
    );
}

/// The IRB2000 model with prior σ on every error parameter but the base's (`[priors]`).
fn irb2000_with_priors(length: f64, angle: f64) -> RobotModelFile {
    let path = robcal_tests::workspace_root().join("configs/robots/irb2000.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let at = text.find("[[links]]").unwrap();
    let with = format!(
        "{}[priors]\nlength = {length}\nangle = {angle}\n\n{}",
        &text[..at],
        &text[at..]
    );
    RobotModelFile::from_toml(&with, "irb2000-priors.toml").unwrap()
}

/// Held-out mean error of `model` fitted to `fit` over `test`, and of the true model.
fn held_out_ratio(
    model: &RobotModelFile,
    options: &CalibrationOptions,
    scenario: &Scenario,
    fit: &[Observation],
    test: &[Observation],
    q_held: &[Vec<f64>],
    held_seed: u64,
) -> (f64, f64) {
    let chain = model.chain();
    let mut lm = solver("lm", "");
    let result = calibrate(model, fit, lm.as_mut(), options).unwrap();
    assert!(result.converged);
    let calibrated = mean(&position_errors(chain, &result.delta, test));
    let mut held = scenario.clone();
    held.seed = held_seed;
    let truth: Vec<f64> = test
        .iter()
        .zip(held.generate(q_held).unwrap())
        .map(|(o, _)| {
            let p = scenario.base
                * Point3::from(chain.forward(&o.joints, &scenario.delta).translation.vector);
            (o.position - p).norm()
        })
        .collect();
    (calibrated, mean(&truth))
}

/// Truth spread of the priors cases: σ 1 mm on lengths, 0.3° on angles, as the default
/// virtual cell draws its errors.
const TRUTH: ErrorSigma = ErrorSigma {
    length: 1.0,
    angle: 0.3 * std::f64::consts::PI / 180.0,
};

/// The prior σ a manufacturer's tolerance gives for the IRB2000's link parameters: ±2 mm and
/// ±0.6° as 2σ (the truth's spread, not below it).
const PRIOR_LENGTH_MM: f64 = 1.0;
const PRIOR_ANGLE_DEG: f64 = 0.3;

/// The IRB2000 keeping the base-side member of a group the data cannot tell apart (the
/// `representatives` key in chain order), as identification once did.
fn irb2000_base_side() -> RobotModelFile {
    let path = robcal_tests::workspace_root().join("configs/robots/irb2000.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let with = text.replacen(
        "name = \"ABB IRB2000\"\n",
        "name = \"ABB IRB2000\"\nrepresentatives = [\"B.*\", \"1.*\", \"2.*\", \"3.*\", \"4.*\", \"5.*\", \"6.*\"]\n",
        1,
    );
    assert_ne!(
        with, text,
        "irb2000.toml no longer names itself as expected"
    );
    RobotModelFile::from_toml(&with, "irb2000-base-side.toml").unwrap()
}

/// Least squares as identification fitted it before the cross-validation: every direction
/// whose relative singular value is at least `ratio`, no cross-validation.
fn every_direction_above(ratio: f64) -> CalibrationOptions {
    let mut options = CalibrationOptions::default();
    options.selection.folds = 0;
    options.selection.min_singular_ratio = ratio;
    options
}

/// Mean held-out ratios to the true model's error, over 8 seeds of [`TRUTH`] with 0.05 mm
/// noise, calibrated at `points` and evaluated at 100 random points of the same cube (`side`
/// mm), all at one fixed orientation (tool down): least squares as identification fitted it
/// when these tests were written (every direction above 1e-4, the base-side member of each
/// group kept: the reference the MAP fit is compared with), least squares as the selection rule
/// fits it now, and MAP.
fn priors_case(points: &[Point3<f64>], side: f64) -> (f64, f64, f64) {
    let plain = irb2000();
    let base_side = irb2000_base_side();
    let map = irb2000_with_priors(PRIOR_LENGTH_MM, PRIOR_ANGLE_DEG);
    let chain = plain.chain().clone();
    let q_cal = joints(&plain, points, 0.0, 0);
    let held = random_points_in_cube(CENTER, side, 100, 99);
    let q_held = joints(&plain, &held, 0.0, 0);
    let (mut all, mut guard, mut rule, mut mp) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let default = CalibrationOptions::default();
    for seed in 1..=8u64 {
        let mut scenario = Scenario::with_random_errors(chain.clone(), TRUTH, seed, far_base());
        scenario.noise_sigma = 0.05;
        scenario.seed = 100 + seed;
        let fit = observations(&scenario, &q_cal);
        let mut held_scenario = scenario.clone();
        held_scenario.seed = 200 + seed;
        let test = observations(&held_scenario, &q_held);
        let case = |m: &RobotModelFile, o: &CalibrationOptions| {
            held_out_ratio(m, o, &scenario, &fit, &test, &q_held, 200 + seed)
        };
        let (a, truth) = case(&base_side, &every_direction_above(1e-4));
        let (g, _) = case(
            &plain,
            &every_direction_above(default.selection.min_singular_ratio),
        );
        let (r, _) = case(&plain, &default);
        let (b, _) = case(&map, &default);
        println!(
            "seed {seed}: least squares {a:.4} (guard only {g:.4}, rule {r:.4}), MAP {b:.4}, truth {truth:.4} mm (ratios {:.4}, {:.4}, {:.4}, {:.4})",
            a / truth,
            g / truth,
            r / truth,
            b / truth
        );
        all.push(a / truth);
        guard.push(g / truth);
        rule.push(r / truth);
        mp.push(b / truth);
    }
    let (all, guard, rule, mp) = (mean(&all), mean(&guard), mean(&rule), mean(&mp));
    println!(
        "{} points, {side} mm cube: mean held-out ratio least squares {all:.4} (now, every direction the guard keeps {guard:.4}, the rule's {rule:.4}), MAP {mp:.4}",
        points.len()
    );
    (all, rule, mp)
}

/// One fixed orientation, 0.05 mm noise, 8 seeds, the 27-point grid of a 600 mm cube: the MAP
/// fit's held-out error is within 5 % of the true model's on average, and no worse than least
/// squares without priors; nor is the selection rule's least squares.
#[test]
fn priors_bring_the_fixed_orientation_fit_to_the_floor() {
    let grid = cube_points(&CENTER, 600.0, CubeLayout::Grid27);
    let (ls, rule, mp) = priors_case(&grid, 600.0);
    assert!(mp <= 1.05, "MAP ratio {mp:.4} (least squares {ls:.4})");
    assert!(mp <= ls + 1e-3, "MAP {mp:.4} vs least squares {ls:.4}");
    assert!(
        rule <= ls + 1e-3,
        "the rule's {rule:.4} vs least squares {ls:.4}"
    );
}

/// The same with fewer calibration points, the 8 corners and 12 edge midpoints of the cube
/// (no face centres, no centre), where least squares sits near 1.08 (measured 1.074): MAP with
/// the tolerance priors is no worse than least squares (measured 1.074 too). It does not reach
/// 1.05 here, and no weighting of the priors could: even with the noise σ stated exactly the
/// MAP ratio stays at 1.074, because at 0.05 mm every direction these points determine is
/// determined far more tightly than a 1 mm / 0.3° prior, which then cannot shrink its variance.
/// The selection rule's least squares is no worse either (measured 1.072: of the groups the
/// data cannot tell apart it keeps the tool point and the joint offsets).
#[test]
fn priors_on_a_sparse_fixed_orientation_set() {
    let points: Vec<Point3<f64>> = cube_points(&CENTER, 600.0, CubeLayout::Grid27)
        .into_iter()
        .filter(|p| {
            let d = p - CENTER;
            [d.x, d.y, d.z].iter().filter(|v| v.abs() > 1.0).count() >= 2
        })
        .collect();
    assert_eq!(points.len(), 20);
    let (ls, rule, mp) = priors_case(&points, 600.0);
    assert!(ls >= 1.06, "least squares {ls:.4}: not the sparse case");
    assert!(mp <= ls + 1e-3, "MAP {mp:.4} vs least squares {ls:.4}");
    assert!(
        rule <= ls + 1e-3,
        "the rule's {rule:.4} vs least squares {ls:.4}"
    );
}

/// With 12 poses the data alone barely determine the model; the MAP fit with the tolerance
/// priors beats least squares on held-out poses (mean over 8 seeds).
#[test]
fn with_few_poses_map_beats_least_squares() {
    let plain = irb2000();
    let map = irb2000_with_priors(PRIOR_LENGTH_MM, PRIOR_ANGLE_DEG);
    let chain = plain.chain().clone();
    let pts = random_points_in_cube(CENTER, 600.0, 12, 3);
    let q_cal = joints(&plain, &pts, 20f64.to_radians(), 2);
    let held = random_points_in_cube(CENTER, 600.0, 100, 98);
    let q_held = joints(&plain, &held, 20f64.to_radians(), 5);
    let (mut ls, mut mp) = (Vec::new(), Vec::new());
    for seed in 1..=8u64 {
        let mut scenario = Scenario::with_random_errors(chain.clone(), TRUTH, seed, far_base());
        scenario.noise_sigma = 0.05;
        scenario.seed = 300 + seed;
        let fit = observations(&scenario, &q_cal);
        let mut held_scenario = scenario.clone();
        held_scenario.seed = 400 + seed;
        let test = observations(&held_scenario, &q_held);
        let default = CalibrationOptions::default();
        let (a, _) = held_out_ratio(
            &plain,
            &default,
            &scenario,
            &fit,
            &test,
            &q_held,
            400 + seed,
        );
        let (b, _) = held_out_ratio(&map, &default, &scenario, &fit, &test, &q_held, 400 + seed);
        println!("seed {seed}: least squares {a:.4} mm, MAP {b:.4} mm");
        ls.push(a);
        mp.push(b);
    }
    println!(
        "12 poses: mean held-out error least squares {:.4} mm, MAP {:.4} mm",
        mean(&ls),
        mean(&mp)
    );
    assert!(mean(&mp) < mean(&ls), "MAP {mp:?} vs LS {ls:?}");
}

/// Two of 27 points off by 2 and 5 mm: both reported, and the held-out error stays within
/// 10 % of the clean fit's.
#[test]
fn outliers_are_reported_and_do_not_pull_the_fit() {
    let model = irb2000();
    let chain = model.chain().clone();
    let grid = cube_points(&CENTER, 600.0, CubeLayout::Grid27);
    let q_cal = joints(&model, &grid, 15f64.to_radians(), 1);
    let held = random_points_in_cube(CENTER, 600.0, 100, 97);
    let q_held = joints(&model, &held, 15f64.to_radians(), 4);
    let sigma = ErrorSigma {
        length: 0.5,
        angle: 0.25f64.to_radians(),
    };
    let mut scenario = Scenario::with_random_errors(chain.clone(), sigma, 6, far_base());
    scenario.noise_sigma = 0.05;
    scenario.seed = 61;
    let clean = observations(&scenario, &q_cal);
    let mut dirty = clean.clone();
    dirty[4].position += Vector3::new(2.0, 0.0, 0.0);
    dirty[17].position += Vector3::new(0.0, -3.0, 4.0);
    let mut held_scenario = scenario.clone();
    held_scenario.seed = 62;
    let test = observations(&held_scenario, &q_held);
    let mut lm = solver("lm", "");
    let a = calibrate_with(&model, &clean, lm.as_mut());
    let b = calibrate_with(&model, &dirty, lm.as_mut());
    let indices: Vec<usize> = b.outliers.iter().map(|o| o.index).collect();
    assert_eq!(indices, vec![4, 17], "{:?}", b.outliers);
    assert!(a.outliers.is_empty(), "{:?}", a.outliers);
    let ea = mean(&position_errors(&chain, &a.delta, &test));
    let eb = mean(&position_errors(&chain, &b.delta, &test));
    println!("held-out: clean {ea:.4} mm, with outliers {eb:.4} mm");
    assert!(eb <= 1.1 * ea, "clean {ea:.4}, with outliers {eb:.4}");
    // Plain least squares is pulled by them.
    let options = CalibrationOptions {
        loss: robcal::identification::Loss::Squared,
        ..CalibrationOptions::default()
    };
    let c = calibrate(&model, &dirty, lm.as_mut(), &options).unwrap();
    let ec = mean(&position_errors(&chain, &c.delta, &test));
    println!("held-out, plain least squares with outliers: {ec:.4} mm");
    assert!(ec > eb, "squared {ec:.4} vs Huber {eb:.4}");
}

/// A solve stopped by its iteration limit is a failed identification naming the reason; with
/// `accept_unconverged` it comes back marked as such.
#[test]
fn an_iteration_limit_fails_the_identification() {
    let model = irb2000();
    let chain = model.chain().clone();
    let grid = cube_points(&CENTER, 600.0, CubeLayout::Grid27);
    let q = joints(&model, &grid, 15f64.to_radians(), 1);
    let sigma = ErrorSigma {
        length: 0.5,
        angle: 0.25f64.to_radians(),
    };
    let scenario = Scenario::with_random_errors(chain, sigma, 5, far_base());
    let obs = observations(&scenario, &q);
    let mut lm = solver("lm", "max_iterations = 1");
    let err = calibrate(&model, &obs, lm.as_mut(), &CalibrationOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("did not converge")
            && err.contains("iteration-limit")
            && err.contains("max_iterations"),
        "{err}"
    );
    let options = CalibrationOptions {
        accept_unconverged: true,
        ..CalibrationOptions::default()
    };
    let result = calibrate(&model, &obs, lm.as_mut(), &options).unwrap();
    assert!(!result.converged);
}

/// Per-point σ weights the residuals: half the points measured 25 times worse, saying so in
/// their σ, pull the weighted fit less than the unweighted one.
#[test]
fn per_point_sigma_weights_the_fit() {
    let model = irb2000();
    let chain = model.chain().clone();
    let grid = cube_points(&CENTER, 600.0, CubeLayout::Grid27);
    let q_cal = joints(&model, &grid, 15f64.to_radians(), 1);
    let held = random_points_in_cube(CENTER, 600.0, 100, 96);
    let q_held = joints(&model, &held, 15f64.to_radians(), 4);
    let sigma = ErrorSigma {
        length: 0.5,
        angle: 0.25f64.to_radians(),
    };
    let mut errs = (Vec::new(), Vec::new());
    for seed in 1..=4u64 {
        let mut good = Scenario::with_random_errors(chain.clone(), sigma, seed, far_base());
        good.noise_sigma = 0.02;
        good.seed = 500 + seed;
        let mut bad = good.clone();
        bad.noise_sigma = 0.5;
        let g = observations(&good, &q_cal);
        let b = observations(&bad, &q_cal);
        let mut fit: Vec<Observation> = Vec::new();
        for (i, (og, ob)) in g.into_iter().zip(b).enumerate() {
            fit.push(if i % 2 == 0 {
                Observation {
                    sigma: Some(Vector3::repeat(0.02)),
                    ..og
                }
            } else {
                Observation {
                    sigma: Some(Vector3::repeat(0.5)),
                    ..ob
                }
            });
        }
        let unweighted: Vec<Observation> = fit
            .iter()
            .map(|o| Observation {
                sigma: None,
                ..o.clone()
            })
            .collect();
        let mut held_scenario = good.clone();
        held_scenario.seed = 600 + seed;
        let test = observations(&held_scenario, &q_held);
        let mut lm = solver("lm", "");
        let options = CalibrationOptions {
            loss: robcal::identification::Loss::Squared,
            ..CalibrationOptions::default()
        };
        let w = calibrate(&model, &fit, lm.as_mut(), &options).unwrap();
        let u = calibrate(&model, &unweighted, lm.as_mut(), &options).unwrap();
        errs.0.push(mean(&position_errors(&chain, &w.delta, &test)));
        errs.1.push(mean(&position_errors(&chain, &u.delta, &test)));
    }
    println!("held-out: weighted {:?}, unweighted {:?}", errs.0, errs.1);
    assert!(mean(&errs.0) < 0.8 * mean(&errs.1), "{errs:?}");
}

/// `analyze` (and `check`, which runs the same analysis) and `identify` count the rank with
/// one threshold, the numerical guard `min_singular_ratio`: at the default, and at a coarse
/// ratio that leaves out directions the machine-precision rank would still count. With the
/// guard alone (`folds = 0`) identify fits exactly that many; with the default rule the
/// cross-validation may leave some of them out, never more in.
#[test]
fn analyze_and_identify_agree_on_the_rank() {
    let model = irb2000();
    let chain = model.chain().clone();
    let grid = cube_points(&CENTER, 300.0, CubeLayout::Grid27);
    let sigma = ErrorSigma {
        length: 0.5,
        angle: 0.25f64.to_radians(),
    };
    let guard = robcal::identification::options::DEFAULT_MIN_SINGULAR_RATIO;
    let mut scenario = Scenario::with_random_errors(chain.clone(), sigma, 7, far_base());
    scenario.noise_sigma = 0.01;
    for (tilt, ratio) in [(0.0, guard), (15.0, guard), (15.0, 1e-2)] {
        let q = joints(&model, &grid, f64::to_radians(tilt), 1);
        let obs = observations(&scenario, &q);
        let analysis = robcal::identification::analysis::analyze_poses(
            &model,
            &q,
            true,
            ratio,
            Default::default(),
        );
        let mut fitted = Vec::new();
        for folds in [0, 10] {
            let options = CalibrationOptions {
                selection: robcal::identification::Selection {
                    min_singular_ratio: ratio,
                    folds,
                    ..Default::default()
                },
                ..CalibrationOptions::default()
            };
            let mut lm = solver("lm", "");
            let c = calibrate(&model, &obs, lm.as_mut(), &options).unwrap();
            assert_eq!(analysis.identifiability.rank, c.identifiability.rank);
            fitted.push(c.parameters.iter().filter(|p| p.identifiable).count());
        }
        println!(
            "tilt {tilt}°, ratio {ratio:e}: analyze rank {}, fits {}; identify fits {} (guard only), {} (rule)",
            analysis.identifiability.rank, analysis.fitted_rank, fitted[0], fitted[1]
        );
        assert_eq!(analysis.fitted_rank, analysis.identifiability.rank);
        assert_eq!(fitted[0], analysis.identifiability.rank);
        assert!(fitted[1] <= fitted[0]);
        let smax = analysis.identifiability.singular_values[0];
        let above = analysis
            .identifiability
            .singular_values
            .iter()
            .filter(|&&v| v > ratio * smax)
            .count();
        assert_eq!(analysis.identifiability.rank, above);
    }
}

/// Per-point orientation σ (`srot`) weights the orientation residuals: half the points'
/// orientations measured 100 times worse, saying so in their σ, pull the fit less than when
/// every orientation is taken at the good device's stated σ.
#[test]
fn per_point_orientation_sigma_weights_the_fit() {
    let model = irb2000();
    let chain = model.chain().clone();
    let grid = cube_points(&CENTER, 600.0, CubeLayout::Grid27);
    let q_cal = joints(&model, &grid, 15f64.to_radians(), 1);
    let held = random_points_in_cube(CENTER, 600.0, 100, 95);
    let q_held = joints(&model, &held, 15f64.to_radians(), 4);
    let (fine, coarse) = (0.005f64.to_radians(), 0.5f64.to_radians());
    let with_orientation = |s: &Scenario, rotation_sigma: f64| -> Vec<Observation> {
        s.generate(&q_cal)
            .unwrap()
            .into_iter()
            .map(|r| Observation {
                joints: r.q,
                position: r.measured,
                orientation: r.orientation,
                sigma: None,
                rotation_sigma: Some(rotation_sigma),
                line: 0,
            })
            .collect()
    };
    let mut errs = (Vec::new(), Vec::new());
    for seed in 1..=4u64 {
        let mut good = Scenario::with_random_errors(chain.clone(), TRUTH, seed, far_base());
        good.noise_sigma = 0.05;
        good.orientation_sigma = Some(fine);
        good.seed = 700 + seed;
        let mut bad = good.clone();
        bad.orientation_sigma = Some(coarse);
        let g = with_orientation(&good, fine);
        let b = with_orientation(&bad, coarse);
        let fit: Vec<Observation> = g
            .into_iter()
            .zip(b)
            .enumerate()
            .map(|(i, (og, ob))| if i % 2 == 0 { og } else { ob })
            .collect();
        let unweighted: Vec<Observation> = fit
            .iter()
            .map(|o| Observation {
                rotation_sigma: None,
                ..o.clone()
            })
            .collect();
        let mut held_scenario = good.clone();
        held_scenario.orientation_sigma = None;
        held_scenario.seed = 800 + seed;
        let test = observations(&held_scenario, &q_held);
        let mut lm = solver("lm", "");
        let options = CalibrationOptions {
            loss: robcal::identification::Loss::Squared,
            measurement_sigma: Some(0.05),
            orientation_sigma: Some(fine),
            ..CalibrationOptions::default()
        };
        let w = calibrate(&model, &fit, lm.as_mut(), &options).unwrap();
        let u = calibrate(&model, &unweighted, lm.as_mut(), &options).unwrap();
        errs.0.push(mean(&position_errors(&chain, &w.delta, &test)));
        errs.1.push(mean(&position_errors(&chain, &u.delta, &test)));
    }
    println!(
        "held-out: srot-weighted {:?}, unweighted {:?}",
        errs.0, errs.1
    );
    assert!(mean(&errs.0) < 0.8 * mean(&errs.1), "{errs:?}");
}

/// The report's correlation matrix: the fitted parameters by name, symmetric, 1 on the
/// diagonal, |ρ| ≤ 1, and every pair listed in `correlations` read from it.
#[test]
fn the_correlation_matrix_covers_every_fitted_parameter() {
    let model = irb2000();
    let chain = model.chain().clone();
    let grid = cube_points(&CENTER, 600.0, CubeLayout::Grid27);
    let q = joints(&model, &grid, 0.0, 0);
    let mut scenario = Scenario::with_random_errors(chain, TRUTH, 3, far_base());
    scenario.noise_sigma = 0.05;
    let obs = observations(&scenario, &q);
    let mut lm = solver("lm", "");
    let c = calibrate_with(&model, &obs, lm.as_mut());
    let m = &c.correlation_matrix;
    let fitted: Vec<String> = c
        .parameters
        .iter()
        .filter(|p| p.identifiable)
        .map(|p| p.name.clone())
        .collect();
    assert_eq!(m.parameters, fitted);
    assert_eq!(m.rho.len(), fitted.len());
    for (a, row) in m.rho.iter().enumerate() {
        assert_eq!(row.len(), fitted.len());
        assert_eq!(row[a], 1.0);
        for (b, &r) in row.iter().enumerate() {
            assert!(
                r.abs() <= 1.0 + 1e-9 && (r - m.rho[b][a]).abs() <= 1e-12,
                "{a} {b} {r}"
            );
        }
    }
    assert!(
        !c.correlations.is_empty(),
        "a fixed orientation leaves correlated pairs"
    );
    for pair in &c.correlations {
        let i = fitted
            .iter()
            .position(|n| *n == pair.parameters[0])
            .unwrap();
        let j = fitted
            .iter()
            .position(|n| *n == pair.parameters[1])
            .unwrap();
        assert_eq!(pair.rho, m.rho[i][j]);
    }
    let json = serde_json::to_value(robcal::report::CalibrationSummary::from(&c)).unwrap();
    assert_eq!(
        json["correlation_matrix"]["parameters"]
            .as_array()
            .unwrap()
            .len(),
        fitted.len()
    );
    assert_eq!(json["correlation_matrix"]["rho"][0][0], 1.0);
}
