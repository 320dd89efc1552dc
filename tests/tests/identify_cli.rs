//! `robcal identify` end to end through the binary: an unconverged fit fails loudly, an
//! unknown tool point is registered, the report says what was fitted.

use std::path::Path;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use robcal_sdk::kinematics::rotation_from_fixed_xyz;
use robcal_tests::robcal;
use robcal_virtual_cell::robot::ErrorSigma;
use robcal_virtual_cell::synthetic::{
    CubeLayout, Scenario, cube_points, joints_for_points, to_csv,
};
use serde_json::Value;

fn irb2000_path() -> String {
    robcal_tests::workspace_root()
        .join("configs/robots/irb2000.toml")
        .display()
        .to_string()
}

/// Measurements of the IRB2000 with random errors, its tool 200 mm further out along the
/// flange's z than nominal, base 2 m away: 27 poses on a cube, orientation varied.
fn write_data(dir: &Path, tool_offset: f64) -> String {
    let model = robcal::io::load_robot(Path::new(&irb2000_path())).unwrap();
    let chain = model.chain().clone();
    let names = model.parameter_names();
    let sigma = ErrorSigma {
        length: 0.5,
        angle: 0.25f64.to_radians(),
    };
    let base = Isometry3::from_parts(
        Translation3::new(2000.0, 300.0, -400.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 45f64.to_radians()),
    );
    let mut scenario = Scenario::with_random_errors(chain.clone(), sigma, 9, base);
    let tz = names.iter().position(|n| n == "6.Tz").unwrap();
    scenario.delta[tz] += tool_offset;
    scenario.noise_sigma = 0.03;
    let grid = cube_points(&Point3::new(1100.0, 0.0, 900.0), 500.0, CubeLayout::Grid27);
    let opts = robcal_sdk::kinematics::ik::IkOptions::default();
    let mut q = vec![0.0, 0.0, 0.0, 0.0, 0.5, 0.0];
    let mut rows = Vec::new();
    for (i, p) in grid.iter().enumerate() {
        let k = i as f64 * 2.399;
        let r = rotation_from_fixed_xyz(
            0.3 * k.sin(),
            90f64.to_radians() + 0.3 * k.cos(),
            0.2 * (1.3 * k).sin(),
        );
        q = joints_for_points(&chain, &[*p], &r, &q, &opts).unwrap()[0].clone();
        rows.push(q.clone());
    }
    let csv = to_csv(&scenario.generate(&rows).unwrap(), &chain.joint_kinds()).unwrap();
    let path = dir.join("m.csv");
    std::fs::write(&path, csv).unwrap();
    path.display().to_string()
}

#[test]
fn an_iteration_limit_exits_non_zero_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let data = write_data(dir.path(), 0.0);
    let model = dir.path().join("out.toml");
    let out = robcal(&[
        "identify",
        "--robot",
        &irb2000_path(),
        "--data",
        &data,
        "--solver-settings",
        "max_iterations = 3",
        "--output",
        model.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("did not converge") && err.contains("iteration-limit"),
        "{err}"
    );
    assert!(
        err.contains("last cost") && err.contains("max_iterations"),
        "{err}"
    );
    assert!(!model.exists(), "no model is written on a failed fit");

    let report = dir.path().join("r.json");
    let out = robcal(&[
        "identify",
        "--robot",
        &irb2000_path(),
        "--data",
        &data,
        "--solver-settings",
        "max_iterations = 3",
        "--accept-unconverged",
        "--output",
        model.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("NOT converge"), "{text}");
    let json: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(json["calibration"]["converged"], false);
    assert!(model.exists());
}

#[test]
fn a_200_mm_tool_offset_converges_with_defaults_and_registers_an_honest_before() {
    let dir = tempfile::tempdir().unwrap();
    let data = write_data(dir.path(), 200.0);
    let report = dir.path().join("r.json");
    let out = robcal(&[
        "identify",
        "--robot",
        &irb2000_path(),
        "--data",
        &data,
        "--report",
        report.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}{text}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("base and tool point registered"), "{text}");
    let json: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let cal = &json["calibration"];
    assert_eq!(cal["converged"], true);
    assert!(cal["fit_after"]["mean"].as_f64().unwrap() < 0.1, "{cal}");
    // With the tool point registered, "before" is the geometry errors, not the 200 mm.
    let before = cal["fit_before"]["mean"].as_f64().unwrap();
    println!("{text}");
    assert!(before < 20.0, "before {before} mm");
    let tz = cal["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "6.Tz")
        .unwrap();
    assert!((tz["delta"].as_f64().unwrap() - 200.0).abs() < 5.0, "{tz}");

    // Registration only: exactly the base and the tool point.
    let model = dir.path().join("reg.toml");
    let out = robcal(&[
        "identify",
        "--robot",
        &irb2000_path(),
        "--data",
        &data,
        "--registration-only",
        "--output",
        model.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let names: Vec<&str> = json["calibration"]["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "B.Tx", "B.Ty", "B.Tz", "B.Rx", "B.Ry", "B.Rz", "6.Tx", "6.Ty", "6.Tz"
        ]
    );
    let reg_after = json["calibration"]["fit_after"]["mean"].as_f64().unwrap();
    assert!(
        reg_after <= before + 1e-6,
        "registration {reg_after} vs closed form {before}"
    );
    assert!(model.exists());
}
