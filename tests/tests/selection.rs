//! What `robcal identify` fits, end to end through the binary: noise-free data fitted exactly,
//! a tool far from nominal ending up in the tool point, `--select cv` against the candidates
//! it compares, per-point σ weighting the fit (from the file, the journal and the job's
//! measurement file), and what `--loss squared` does with large residuals.

use std::path::Path;

use nalgebra::{Point3, Vector3};
use robcal::identification::{CalibrationOptions, Observation, calibrate};
use robcal::io::journal::JournalEntry;
use robcal_sdk::model::RobotModelFile;
use robcal_tests::poses::{far_base, joints, mean, random_points_in_cube};
use robcal_tests::{assert_success, nominal_path, robcal};
use robcal_virtual_cell::robot::ErrorSigma;
use robcal_virtual_cell::synthetic::{CubeLayout, Scenario, SyntheticRow, cube_points, to_csv};
use serde_json::Value;

const CENTER: Point3<f64> = Point3::new(1100.0, 0.0, 900.0);

/// Table 1's errors as the virtual cell draws them: 1 mm on lengths, 0.3° on angles.
const TRUTH: ErrorSigma = ErrorSigma {
    length: 1.0,
    angle: 0.3 * std::f64::consts::PI / 180.0,
};

fn irb2000() -> RobotModelFile {
    robcal::io::load_robot(Path::new(&nominal_path())).unwrap()
}

/// A scenario of `model` with random errors from `seed`, the base 2 m away, noise σ per axis.
fn scenario(model: &RobotModelFile, seed: u64, noise: f64) -> Scenario {
    let mut s = Scenario::with_random_errors(model.chain().clone(), TRUTH, seed, far_base());
    s.noise_sigma = noise;
    s.seed = 100 + seed;
    s
}

/// The true TCP positions of `scenario` at joints `q` (mm, measuring frame).
fn truth(scenario: &Scenario, q: &[Vec<f64>]) -> Vec<Point3<f64>> {
    let mut exact = scenario.clone();
    exact.noise_sigma = 0.0;
    exact
        .generate(q)
        .unwrap()
        .into_iter()
        .map(|r| r.measured)
        .collect()
}

/// Per pose, |truth − prediction| of the calibrated model written at `path` (mm).
fn model_errors(path: &Path, q: &[Vec<f64>], truth: &[Point3<f64>]) -> Vec<f64> {
    let model = robcal::io::load_robot(path).unwrap();
    q.iter()
        .zip(truth)
        .map(|(q, t)| (t.coords - model.chain().position(q, &[])).norm())
        .collect()
}

/// Writes `rows` as a measurement file `name` in `dir`, with `extra` columns per row when given
/// (`header`, then one text per row).
fn write_rows(
    dir: &Path,
    name: &str,
    model: &RobotModelFile,
    rows: &[SyntheticRow],
    extra: Option<(&str, Vec<String>)>,
) -> String {
    let csv = to_csv(rows, &model.chain().joint_kinds()).unwrap();
    let text = match extra {
        None => csv,
        Some((header, cells)) => {
            let mut lines = csv.lines();
            let mut out = format!("{},{header}\n", lines.next().unwrap());
            for (line, cell) in lines.zip(cells) {
                out.push_str(&format!("{line},{cell}\n"));
            }
            out
        }
    };
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

/// `robcal identify` on `data` with `args`, writing the model and report into `dir`; the
/// report, the model's path and the standard output.
fn identify(
    dir: &Path,
    robot: &str,
    data: &str,
    args: &[&str],
) -> (Value, std::path::PathBuf, String) {
    let model = dir.join("cal.toml");
    let report = dir.join("report.json");
    let mut all = vec![
        "identify",
        "--robot",
        robot,
        "--data",
        data,
        "--output",
        model.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ];
    all.extend(args);
    let out = robcal(&all);
    assert_success(&out);
    let json: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    (
        json,
        model,
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

/// The calibration orientations the default job plans for its internal 600 mm cube (model
/// joints, rad), from `robcal plan`.
fn planned_cube(dir: &Path) -> Vec<Vec<f64>> {
    let plan = dir.join("plan.csv");
    let job = robcal_tests::workspace_root().join("configs/jobs/irb2000-virtual.toml");
    assert_success(&robcal(&[
        "plan",
        job.to_str().unwrap(),
        "--output",
        plan.to_str().unwrap(),
    ]));
    std::fs::read_to_string(&plan)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|f| f[0] == "internal-600" && f[1] == "calibration")
        .map(|f| {
            f[2..8]
                .iter()
                .map(|v| v.parse::<f64>().unwrap().to_radians())
                .collect()
        })
        .collect()
}

/// Noise-free data are fitted exactly: at one fixed orientation (where 8 directions are no
/// data's to see, and the held-out poses share the orientation) and at the orientations the
/// default job plans (held-out poses tilted up to 30°), the calibrated model is within 1e-6 mm
/// of the truth, identify exits 0 and the report says converged.
#[test]
fn noise_free_data_are_fitted_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let model = irb2000();
    let fixed = joints(
        &model,
        &cube_points(&CENTER, 600.0, CubeLayout::Grid27),
        0.0,
        0,
    );
    let held_fixed = joints(&model, &random_points_in_cube(CENTER, 600.0, 50, 7), 0.0, 0);
    let planned = planned_cube(dir.path());
    assert_eq!(planned.len(), 27);
    let held_tilted = joints(
        &model,
        &random_points_in_cube(CENTER, 600.0, 100, 8),
        30f64.to_radians(),
        5,
    );
    assert!(
        held_tilted.len() >= 90,
        "{} held-out poses reached",
        held_tilted.len()
    );
    for (name, cal, held) in [
        ("fixed", &fixed, &held_fixed),
        ("planned", &planned, &held_tilted),
    ] {
        for seed in [1, 2] {
            let s = scenario(&model, seed, 0.0);
            let data = write_rows(dir.path(), "m.csv", &model, &s.generate(cal).unwrap(), None);
            let (report, path, _) = identify(dir.path(), &nominal_path(), &data, &[]);
            assert_eq!(
                report["calibration"]["converged"], true,
                "{name} seed {seed}"
            );
            let worst = model_errors(&path, held, &truth(&s, held))
                .into_iter()
                .fold(0.0, f64::max);
            println!("{name}, seed {seed}: largest held-out error {worst:.2e} mm");
            assert!(
                worst <= 1e-6,
                "{name} seed {seed}: held-out error {worst:e} mm"
            );
        }
    }
}

/// The IRB2000 with the flange's joint offset `6.theta` identified too: with the tool point
/// off the flange axis, it turns the tool point about that axis, which the tool point's own
/// Tx, Ty already do — a group the order of preference resolves for the tool point.
fn irb2000_with_flange_offset() -> String {
    let text = std::fs::read_to_string(nominal_path()).unwrap();
    let with = text.replacen(
        "{ kind = \"Rz\", name = \"theta\", value = 0.0 },",
        "{ kind = \"Rz\", name = \"theta\", value = 0.0, identify = true },",
        1,
    );
    assert_ne!(
        with, text,
        "link 6 of irb2000.toml no longer reads as expected"
    );
    with
}

/// A marker 200 mm off the flange axis, where the model has none: with default settings the
/// fit converges, the tool point carries the 200 mm (within 3 standard errors of the truth),
/// the flange offset `6.theta` is the member of its group left out, and every joint offset is
/// within 3 standard errors of its truth.
#[test]
fn a_tool_point_200_mm_off_ends_up_in_the_tool_point() {
    let dir = tempfile::tempdir().unwrap();
    let robot = dir.path().join("irb2000-flange.toml");
    std::fs::write(&robot, irb2000_with_flange_offset()).unwrap();
    let model = robcal::io::load_robot(&robot).unwrap();
    let names = model.parameter_names();
    let at = |n: &str| names.iter().position(|m| m == n).unwrap();
    let q = joints(
        &model,
        &cube_points(&CENTER, 500.0, CubeLayout::Grid27),
        20f64.to_radians(),
        1,
    );
    for seed in [3, 4] {
        let mut s = scenario(&model, seed, 0.03);
        // The flange offset is not separable from where the tool point is: the truth has none
        // (it would only turn the tool point's Tx, Ty), and the tool point is 200 mm out. The
        // other joints are 0.3° off (the cell's σ), so that each offset is there to be fitted.
        s.delta[at("6.theta")] = 0.0;
        s.delta[at("6.Tx")] += 200.0;
        for (k, name) in ["2.Rz", "3.Rz", "4.Rz", "5.Rz"].iter().enumerate() {
            s.delta[at(name)] = if k.is_multiple_of(2) { 0.3 } else { -0.3 }
                * (seed as f64 - 2.5).signum()
                * std::f64::consts::PI
                / 180.0;
        }
        let data = write_rows(dir.path(), "m.csv", &model, &s.generate(&q).unwrap(), None);
        let (report, _, text) = identify(dir.path(), robot.to_str().unwrap(), &data, &[]);
        let cal = &report["calibration"];
        assert_eq!(cal["converged"], true, "{text}");
        let parameters = cal["parameters"].as_array().unwrap();
        let by_role = |role: &'static str| parameters.iter().filter(move |p| p["role"] == role);
        let flange = parameters.iter().find(|p| p["name"] == "6.theta").unwrap();
        assert_eq!(flange["identifiable"], false, "{flange}");
        let mut checked = 0;
        for p in by_role("tool-point").chain(by_role("joint-offset")) {
            let name = p["name"].as_str().unwrap();
            if name == "6.theta" {
                continue;
            }
            let se = p["std_error"]
                .as_f64()
                .unwrap_or_else(|| panic!("{name} not fitted:\n{text}"));
            let i = at(name);
            let true_delta = if p["unit"] == "deg" {
                s.delta[i].to_degrees()
            } else {
                s.delta[i]
            };
            let off = (p["delta"].as_f64().unwrap() - true_delta).abs();
            println!(
                "seed {seed}: {name} off by {off:.5} ({:.2} standard errors)",
                off / se
            );
            assert!(
                off <= 3.0 * se,
                "{name}: {} vs true {true_delta} (σ {se})",
                p["delta"]
            );
            checked += 1;
        }
        assert_eq!(
            checked,
            3 + 4,
            "6.Tx, 6.Ty, 6.Tz and the joint offsets 2.Rz … 5.Rz"
        );
        assert!(text.contains("tool point: 6.Tx = "), "{text}");
    }
}

/// Candidates of `--select cv`, fitted in process as the binary fits them, and the model error
/// of each at `held` (mm, mean).
fn candidate_errors(
    model: &RobotModelFile,
    report: &Value,
    rows: &[SyntheticRow],
    held: &[Vec<f64>],
    truth: &[Point3<f64>],
) -> Vec<(String, f64, bool)> {
    let obs: Vec<Observation> = rows
        .iter()
        .map(|r| Observation {
            joints: r.q.clone(),
            position: r.measured,
            orientation: None,
            sigma: None,
            rotation_sigma: None,
            line: 0,
        })
        .collect();
    let mut lm = robcal_tests::registry()
        .create::<dyn robcal_sdk::Solver>("lm", "", "test")
        .unwrap();
    report["calibration"]["candidates"]["candidates"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let names: Vec<String> = c["parameters"]
                .as_array()
                .unwrap()
                .iter()
                .map(|n| n.as_str().unwrap().to_string())
                .collect();
            let m = model.with_identified(&names).unwrap();
            let mut options = CalibrationOptions::default();
            if c["name"] != "selected" {
                options.selection.folds = 0;
            }
            let fit = calibrate(&m, &obs, lm.as_mut(), &options).unwrap();
            let e = mean(
                &held
                    .iter()
                    .zip(truth)
                    .map(|(q, t)| (t.coords - m.chain().position(q, &fit.delta)).norm())
                    .collect::<Vec<_>>(),
            );
            (
                c["name"].as_str().unwrap().to_string(),
                e,
                c["chosen"] == true,
            )
        })
        .collect()
}

/// `identify --select cv` where the full model overfits (12 poses, 0.1 mm noise) and where it
/// does not (27 poses, 0.05 mm), the orientations tilted up to 20°: over 8 seeds the chosen
/// set's model error at 100 poses tilted up to 30° is within 5 % of the best candidate's (the
/// candidate set of lowest mean error over the seeds).
#[test]
fn select_cv_is_within_five_percent_of_the_best_candidate() {
    let dir = tempfile::tempdir().unwrap();
    let model = irb2000();
    let held = joints(
        &model,
        &random_points_in_cube(CENTER, 600.0, 100, 99),
        30f64.to_radians(),
        7,
    );
    for (name, layout, noise) in [
        ("12 poses, 0.1 mm", CubeLayout::EdgeMidpoints12, 0.1),
        ("27 poses, 0.05 mm", CubeLayout::Grid27, 0.05),
    ] {
        let q = joints(
            &model,
            &cube_points(&CENTER, 600.0, layout),
            20f64.to_radians(),
            1,
        );
        let mut chosen = Vec::new();
        let mut by_candidate: Vec<(String, Vec<f64>)> = Vec::new();
        for seed in 1..=8 {
            let s = scenario(&model, seed, noise);
            let rows = s.generate(&q).unwrap();
            let data = write_rows(dir.path(), "m.csv", &model, &rows, None);
            let (report, path, text) =
                identify(dir.path(), &nominal_path(), &data, &["--select", "cv"]);
            assert!(text.contains("model selection by held-out error"), "{text}");
            let exact = truth(&s, &held);
            let e = mean(&model_errors(&path, &held, &exact));
            let candidates = candidate_errors(&model, &report, &rows, &held, &exact);
            let (picked, own, _) = candidates.iter().find(|c| c.2).unwrap();
            // The written model is the chosen candidate's fit.
            assert!((own - e).abs() <= 1e-6, "{name} seed {seed}: {own} vs {e}");
            println!(
                "{name}, seed {seed}: chose {picked} ({e:.4} mm); {}",
                candidates
                    .iter()
                    .map(|(n, e, _)| format!("{n} {e:.4}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            chosen.push(e);
            for (n, e, _) in candidates {
                match by_candidate.iter_mut().find(|(m, _)| *m == n) {
                    Some((_, v)) => v.push(e),
                    None => by_candidate.push((n, vec![e])),
                }
            }
        }
        let best = by_candidate
            .iter()
            .map(|(n, v)| (n.clone(), mean(v)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        let ours = mean(&chosen);
        println!(
            "{name}: chosen {ours:.4} mm mean, best candidate `{}` {:.4} mm ({:+.1} %)",
            best.0,
            best.1,
            100.0 * (ours / best.1 - 1.0)
        );
        assert!(
            ours <= 1.05 * best.1,
            "{name}: chosen {ours:.4} vs best {best:?}"
        );
    }
}

/// The σ a point states weights it: half the points measured ten times worse and saying so
/// (file columns `sx,sy,sz`; the journal's stated uncertainty, a 3-D figure) give a model
/// closer to the truth than the same points taken alike; the journal and the file give the same
/// fit.
#[test]
fn per_point_sigma_from_the_file_and_the_journal_weights_the_fit() {
    let dir = tempfile::tempdir().unwrap();
    let model = irb2000();
    let q = joints(
        &model,
        &cube_points(&CENTER, 600.0, CubeLayout::Grid27),
        20f64.to_radians(),
        1,
    );
    let held = joints(
        &model,
        &random_points_in_cube(CENTER, 600.0, 100, 98),
        30f64.to_radians(),
        4,
    );
    let sigma = |i: usize| if i.is_multiple_of(2) { 0.02 } else { 0.2 };
    let (mut weighted, mut alike) = (Vec::new(), Vec::new());
    for seed in 1..=4 {
        let good = scenario(&model, seed, 0.02);
        let mut bad = good.clone();
        bad.noise_sigma = 0.2;
        let rows: Vec<SyntheticRow> = good
            .generate(&q)
            .unwrap()
            .into_iter()
            .zip(bad.generate(&q).unwrap())
            .enumerate()
            .map(|(i, (g, b))| if i.is_multiple_of(2) { g } else { b })
            .collect();
        let stated = (0..rows.len())
            .map(|i| format!("{0},{0},{0}", sigma(i)))
            .collect();
        let with = write_rows(
            dir.path(),
            "with.csv",
            &model,
            &rows,
            Some(("sx,sy,sz", stated)),
        );
        let without = write_rows(dir.path(), "without.csv", &model, &rows, None);
        let exact = truth(&good, &held);
        let (file_fit, path, _) = identify(dir.path(), &nominal_path(), &with, &[]);
        weighted.push(mean(&model_errors(&path, &held, &exact)));
        let (_, path, _) = identify(dir.path(), &nominal_path(), &without, &[]);
        alike.push(mean(&model_errors(&path, &held, &exact)));
        // The journal's way in: the device states a 3-D uncertainty, √3 σ.
        let obs: Vec<Observation> = rows
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let entry = JournalEntry {
                    index: i,
                    region: "cube".into(),
                    role: robcal::role::Role::Calibration,
                    joints: r.q.iter().map(|v| v.to_degrees()).collect(),
                    controller_tcp: None,
                    measured: r.measured.coords.into(),
                    orientation: None,
                    uncertainty_mm: Some(sigma(i) * 3f64.sqrt()),
                    orientation_sigma_rad: None,
                    time: 0.0,
                };
                Observation::from_journal(&model, &entry)
            })
            .collect();
        assert!((obs[1].sigma.unwrap() - Vector3::repeat(0.2)).norm() < 1e-12);
        let mut lm = robcal_tests::registry()
            .create::<dyn robcal_sdk::Solver>("lm", "", "test")
            .unwrap();
        let journal_fit =
            calibrate(&model, &obs, lm.as_mut(), &CalibrationOptions::default()).unwrap();
        let file_delta: Vec<f64> = file_fit["calibration"]["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["delta"].as_f64().unwrap())
            .collect();
        let journal_delta: Vec<f64> = journal_fit.parameters.iter().map(|p| p.delta).collect();
        let gap = file_delta
            .iter()
            .zip(&journal_delta)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            gap <= 1e-4,
            "seed {seed}: journal and file fits differ by {gap:e}"
        );
    }
    println!("model error: weighted {weighted:?}, alike {alike:?}");
    assert!(
        mean(&weighted) < 0.8 * mean(&alike),
        "weighted {weighted:?} vs alike {alike:?}"
    );
}

/// With `--loss squared` a point beyond the outlier threshold stays in the fit and is reported
/// as a large residual (moving it moves the calibrated model's predictions); with the Huber
/// loss it is left out (moving it further leaves them where they were) and reported as an
/// outlier.
#[test]
fn squared_loss_keeps_large_residuals_and_huber_leaves_them_out() {
    let dir = tempfile::tempdir().unwrap();
    let model = irb2000();
    let q = joints(
        &model,
        &cube_points(&CENTER, 600.0, CubeLayout::Grid27),
        15f64.to_radians(),
        1,
    );
    let held = joints(
        &model,
        &random_points_in_cube(CENTER, 600.0, 100, 96),
        30f64.to_radians(),
        4,
    );
    let s = scenario(&model, 6, 0.05);
    let mut rows = s.generate(&q).unwrap();
    rows[4].measured += Vector3::new(2.0, 0.0, 0.0);
    rows[17].measured += Vector3::new(0.0, -3.0, 4.0);
    let mut further = rows.clone();
    further[17].measured += Vector3::new(10.0, 0.0, 0.0);
    let near = write_rows(dir.path(), "near.csv", &model, &rows, None);
    let far = write_rows(dir.path(), "far.csv", &model, &further, None);
    let predictions = |path: &Path| -> Vec<Point3<f64>> {
        let m = robcal::io::load_robot(path).unwrap();
        held.iter()
            .map(|q| Point3::from(m.chain().position(q, &[])))
            .collect()
    };
    for (loss, left_out) in [("squared", false), ("huber", true)] {
        let (a, path, text) = identify(dir.path(), &nominal_path(), &near, &["--loss", loss]);
        let outliers = a["calibration"]["outliers"].as_array().unwrap();
        // Point 17 (file line 19), 5 mm off, is flagged either way; it is left out only by Huber.
        let flagged = outliers
            .iter()
            .find(|o| o["index"] == 17)
            .unwrap_or_else(|| panic!("{loss}: {text}"));
        assert_eq!(flagged["left_out"], left_out, "{loss}: {flagged}");
        let said = if left_out {
            "outlier, left out of the fit: line 19"
        } else {
            "large residual, kept in the fit (squared loss): line 19"
        };
        assert!(text.contains(said), "{loss}: {text}");
        let before = predictions(&path);
        let (_, path, _) = identify(dir.path(), &nominal_path(), &far, &["--loss", loss]);
        let moved = before
            .iter()
            .zip(predictions(&path))
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        println!(
            "{loss}: moving the outlier 10 mm further moves the predictions by up to {moved:.2e} mm"
        );
        if left_out {
            assert!(
                moved <= 1e-4,
                "{loss}: the left-out point moved the model by {moved} mm"
            );
        } else {
            assert!(
                moved >= 0.05,
                "{loss}: the point in the fit moved the model by only {moved} mm"
            );
        }
    }
}

/// `robcal run` of the default job with the output folder `out`.
fn run_default_job(out: &Path) {
    let job = robcal_tests::workspace_root().join("configs/jobs/irb2000-virtual.toml");
    assert_success(&robcal(&[
        "run",
        job.to_str().unwrap(),
        "--quiet",
        "--output",
        out.to_str().unwrap(),
    ]));
}

/// The fitted δ of a report's calibration, by parameter name.
fn deltas(report: &Value) -> Vec<(String, f64)> {
    report["calibration"]["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            (
                p["name"].as_str().unwrap().to_string(),
                p["delta"].as_f64().unwrap(),
            )
        })
        .collect()
}

/// Largest |a − b| over the parameters of two fits (mm or deg).
fn largest_gap(a: &[(String, f64)], b: &[(String, f64)]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|((n, x), (m, y))| {
            assert_eq!(n, m);
            (x - y).abs()
        })
        .fold(0.0, f64::max)
}

/// The job weights a point by the uncertainty its device states, and writes that σ into
/// `measurements.csv`: with every other calibration point's stated uncertainty ten times
/// larger in the journal, the re-analysed run's fit moves, its measurement file carries each
/// point's σ (uncertainty/√3 per axis), and standalone `identify` on that file gives the job's
/// fit.
#[test]
fn the_jobs_measurement_file_carries_the_stated_sigma_and_identify_weights_like_the_job() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("job");
    run_default_job(&out);
    let read_report = |path: &Path| -> Value {
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
    };
    let alike = deltas(&read_report(&out.join("report.json")));
    let journal = out.join("journal.jsonl");
    let mut stated = Vec::new();
    let lines: Vec<String> = std::fs::read_to_string(&journal)
        .unwrap()
        .lines()
        .map(|line| {
            let mut entry: Value = serde_json::from_str(line).unwrap();
            if entry["role"] != "calibration" {
                return line.to_string();
            }
            let mut u = entry["uncertainty_mm"]
                .as_f64()
                .expect("a stated uncertainty");
            if !stated.len().is_multiple_of(2) {
                u *= 10.0;
                entry["uncertainty_mm"] = u.into();
            }
            stated.push(u);
            entry.to_string()
        })
        .collect();
    assert!(stated.len() > 100, "{} calibration points", stated.len());
    std::fs::write(&journal, lines.join("\n") + "\n").unwrap();
    // A finished run of the same plan is re-analysed from its journal.
    run_default_job(&out);
    let job = deltas(&read_report(&out.join("report.json")));
    let moved = largest_gap(&job, &alike);
    println!("stating half the points 10× worse moves the job's fit by up to {moved:.4}");
    assert!(moved > 0.01, "the stated σ did not change the job's fit");

    let measurements = out.join("measurements.csv");
    let text = std::fs::read_to_string(&measurements).unwrap();
    let mut rows = text.lines();
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (sx, sz) = (column("sx"), column("sz"));
    let mut count = 0;
    for (row, u) in rows.zip(&stated) {
        let cells: Vec<&str> = row.split(',').collect();
        for c in &cells[sx..=sz] {
            let s: f64 = c.parse().unwrap();
            assert!((s - u / 3f64.sqrt()).abs() <= 1e-8, "{row}: σ {s} for {u}");
        }
        count += 1;
    }
    assert_eq!(count, stated.len());

    let report = dir.path().join("identify.json");
    assert_success(&robcal(&[
        "identify",
        "--robot",
        &nominal_path(),
        "--data",
        measurements.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]));
    let standalone = deltas(&read_report(&report));
    let gap = largest_gap(&standalone, &job);
    println!("standalone identify vs the job: {gap:.2e}");
    assert!(
        gap <= 1e-6,
        "standalone identify differs from the job by {gap:e}"
    );
}

/// One rule, one threshold: with the job's `[identification]` guard and folds changed, `plan`,
/// `check` and the job state the selection rule in the words `identify` uses with the same
/// settings, and `analyze` judges a pose set by the same guard.
#[test]
fn identify_analyze_check_plan_and_the_job_state_one_rule() {
    let dir = tempfile::tempdir().unwrap();
    let default = robcal_tests::workspace_root().join("configs/jobs/irb2000-virtual.toml");
    let job = dir.path().join("job.toml");
    let text = std::fs::read_to_string(&default).unwrap();
    assert!(
        !text.contains("[identification]"),
        "the default job has its own section now"
    );
    std::fs::write(
        &job,
        text + "\n[identification]\nmin_singular_ratio = 1e-9\nfolds = 20\n",
    )
    .unwrap();
    let job = job.to_str().unwrap();
    let stdout = |args: &[&str]| -> String {
        let out = robcal(args);
        assert_success(&out);
        String::from_utf8_lossy(&out.stdout).into_owned()
    };

    let model = irb2000();
    let q = joints(
        &model,
        &cube_points(&CENTER, 600.0, CubeLayout::Grid27),
        20f64.to_radians(),
        1,
    );
    let s = scenario(&model, 1, 0.05);
    let data = write_rows(dir.path(), "m.csv", &model, &s.generate(&q).unwrap(), None);
    let (_, _, identified) = identify(
        dir.path(),
        &nominal_path(),
        &data,
        &["--min-singular-ratio", "1e-9", "--folds", "20"],
    );
    let rule = identified
        .lines()
        .find(|l| l.starts_with("selection: "))
        .unwrap_or_else(|| panic!("identify states no rule:\n{identified}"))
        .to_string();
    assert!(
        rule.contains("20-fold") && rule.contains("relative singular value ≥ 1e-9"),
        "{rule}"
    );
    let plan = dir.path().join("plan.csv");
    let out = dir.path().join("out");
    for (command, said) in [
        (
            "plan",
            stdout(&["plan", job, "--output", plan.to_str().unwrap()]),
        ),
        ("check", stdout(&["check", job])),
        (
            "run",
            stdout(&["run", job, "--quiet", "--output", out.to_str().unwrap()]),
        ),
    ] {
        assert!(
            said.contains(&rule),
            "{command} does not state\n{rule}\n{said}"
        );
    }
    let mut joints_csv = String::from("q1,q2,q3,q4,q5,q6\n");
    for q in &q {
        let deg: Vec<String> = q.iter().map(|v| v.to_degrees().to_string()).collect();
        joints_csv.push_str(&(deg.join(",") + "\n"));
    }
    let poses = dir.path().join("poses.csv");
    std::fs::write(&poses, joints_csv).unwrap();
    let analysed = stdout(&[
        "analyze",
        "--robot",
        &nominal_path(),
        "--joints",
        poses.to_str().unwrap(),
        "--position-only",
        "--min-singular-ratio",
        "1e-9",
    ]);
    assert!(
        analysed.contains("relative singular value ≥ 1e-9: the numerical guard of identify"),
        "{analysed}"
    );
}
