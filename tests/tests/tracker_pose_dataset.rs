//! `scripts/tracker-pose-dataset.py` on a synthetic checkout in the layout of a laser tracker's
//! three-reflector pose data set: the FANUC model with known errors, base and tool, measured
//! along single-joint sweeps with tracker noise. The script's held-out figures and its frames
//! beside the checkout's transforms (written as the truth) must say what the truth is.

use std::path::Path;
use std::process::Command;

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use robcal_sdk::model::RobotModelFile;
use robcal_tests::{robcal_bin, workspace_root};

/// The reflectors in the nest's frame (mm): N2 the origin, N1 on its x axis, N3 in its xy plane.
const NEST: [[f64; 3]; 3] = [[250.0, 0.0, 0.0], [0.0, 0.0, 0.0], [240.0, 250.0, 0.0]];
/// The tracker's noise per coordinate (mm).
const NOISE_MM: f64 = 0.02;

/// Controller joints (deg) of six single-joint sweeps of six poses; J3 = −J2 in the second
/// (the forearm keeps its angle to the upper arm).
fn sweeps() -> Vec<[f64; 6]> {
    let mut poses = Vec::new();
    for k in 0..6 {
        let t = k as f64;
        poses.push([-20.0 + 12.0 * t, 0.0, 0.0, 0.0, 0.0, 0.0]);
    }
    let sweep = |joint: usize, start: f64, step: f64| -> Vec<[f64; 6]> {
        (0..6)
            .map(|k| {
                let mut q = [30.0, 0.0, 0.0, 0.0, 0.0, 0.0];
                q[joint] = start + step * k as f64;
                if joint == 1 {
                    q[2] = -q[1];
                }
                q
            })
            .collect()
    };
    poses.extend(sweep(1, -25.0, 15.0));
    poses.extend(sweep(2, -50.0, 15.0));
    poses.extend(sweep(3, -300.0, 120.0));
    poses.extend(sweep(4, -70.0, 25.0));
    poses.extend(sweep(5, -300.0, 120.0));
    poses
}

/// A 3 × 4 transform [R | t] as the data set writes it.
fn transform_file(pose: &Isometry3<f64>) -> String {
    let r = pose.rotation.to_rotation_matrix();
    let t = pose.translation.vector;
    (0..3)
        .map(|i| {
            format!(
                "{:.18e} {:.18e} {:.18e} {:.18e}",
                r[(i, 0)],
                r[(i, 1)],
                r[(i, 2)],
                t[i]
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

/// Writes the checkout: poses, the tool's and the base's true transforms.
fn write_checkout(dir: &Path) {
    let text =
        std::fs::read_to_string(workspace_root().join("configs/robots/fanuc-r2000ic-165f.toml"))
            .unwrap();
    let model = RobotModelFile::from_toml(&text, "fanuc-r2000ic-165f.toml").unwrap();
    let chain = model.chain();
    let names = model.parameter_names();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(23);
    // Link errors up to 0.5 mm / 0.05°; the base where a tracker 4 m away sees the robot; the
    // nest 300 mm off the faceplate, turned.
    let mut delta: Vec<f64> = chain
        .error_parameters()
        .iter()
        .map(|p| {
            if p.kind.is_rotation() {
                rng.random_range(-0.05f64..0.05).to_radians()
            } else {
                rng.random_range(-0.5..0.5)
            }
        })
        .collect();
    let set = |delta: &mut Vec<f64>, name: &str, v: f64| {
        let i = names.iter().position(|n| n == name).unwrap();
        delta[i] = if name.contains(".R") {
            v.to_radians()
        } else {
            v
        };
    };
    for (name, v) in [
        ("B.Tx", -1400.0),
        ("B.Ty", -3650.0),
        ("B.Tz", -670.0),
        ("B.Rx", 0.4),
        ("B.Ry", -0.1),
        ("B.Rz", 22.0),
        ("T.Tx", 190.0),
        ("T.Ty", -50.0),
        ("T.Tz", 200.0),
        ("T.Rx", 50.0),
        ("T.Ry", 15.0),
        ("T.Rz", 140.0),
    ] {
        set(&mut delta, name, v);
    }
    let frame = |name: &str| -> Isometry3<f64> {
        let at = |step: &str| {
            delta[names
                .iter()
                .position(|n| *n == format!("{name}.{step}"))
                .unwrap()]
        };
        Isometry3::from_parts(
            Vector3::new(at("Tx"), at("Ty"), at("Tz")).into(),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), at("Rx"))
                * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), at("Ry"))
                * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), at("Rz")),
        )
    };
    std::fs::write(
        dir.join("TransTractoWorld0.csv"),
        transform_file(&frame("B")),
    )
    .unwrap();
    std::fs::write(
        dir.join("TransFlangtoNest0.csv"),
        transform_file(&frame("T")),
    )
    .unwrap();
    let mut lines = Vec::new();
    for controller in sweeps() {
        let c: Vec<f64> = controller.iter().map(|d| d.to_radians()).collect();
        let nest = chain.forward(&model.mapping().to_model(&c), &delta);
        let mut fields: Vec<String> = Vec::new();
        for [x, y, z] in NEST {
            let p = nest * Point3::new(x, y, z);
            for v in p.iter() {
                let noise: f64 = rng.sample(StandardNormal);
                fields.push(format!("{:.6e}", v + NOISE_MM * noise));
            }
        }
        fields.extend(std::iter::repeat_n(format!("{:.6e}", 0.0), 6));
        fields.extend(controller.iter().map(|v| format!("{v:.6e}")));
        lines.push(fields.join(" "));
    }
    std::fs::write(dir.join("N1N2N3Jval.csv"), lines.join("\n") + "\n").unwrap();
}

fn script(checkout: &Path, work: &Path) -> std::process::Output {
    Command::new("python3")
        .arg(workspace_root().join("scripts/tracker-pose-dataset.py"))
        .arg(checkout)
        .arg("--robcal")
        .arg(robcal_bin())
        .arg("--work")
        .arg(work)
        .output()
        .expect("python3 runs")
}

#[test]
fn the_protocol_recovers_a_known_robot_and_its_frames() {
    let checkout = tempfile::tempdir().unwrap();
    let work = tempfile::tempdir().unwrap();
    write_checkout(checkout.path());
    let out = script(checkout.path(), work.path());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{stdout}");
    assert!(
        stdout.contains("not the snapshot docs/datasets.md was measured on"),
        "{stdout}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(work.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["poses"], 36);
    let held = |kind: &str, set: &str, what: &str, stat: &str| -> f64 {
        summary["held_out"][kind][set][what][stat]
            .as_f64()
            .unwrap_or_else(|| panic!("{kind} {set} {what} {stat}: {summary:#}"))
    };
    // Interleaved folds see every joint move: the full model predicts held-out poses at the
    // tracker's noise (N2's position: the mean of a 3-D normal of σ 0.02 mm is 0.032 mm; the
    // frame's turn: σ ≈ √2·0.02/250 rad per axis, a mean angle of ≈ 0.010°), the registration
    // alone carries the link errors.
    let full = held("interleaved", "full", "position_mm", "mean");
    let registration = held("interleaved", "registration", "position_mm", "mean");
    assert!(full < 0.06, "full model held out {full} mm");
    assert!(
        registration > 4.0 * full,
        "registration {registration} mm, full {full} mm"
    );
    let turn = held("interleaved", "full", "orientation_deg", "mean");
    assert!(turn < 0.015, "full model held out {turn}°");
    for kind in ["interleaved", "contiguous"] {
        for set in ["registration", "joint offsets", "full"] {
            assert_eq!(held(kind, set, "position_mm", "n"), 36.0, "{kind} {set}");
        }
    }
    // The full model on every pose finds the true base and tool (the checkout's transforms).
    let frame = |set: &str, which: &str, what: &str| -> f64 {
        summary["frames"][set][which][what].as_f64().unwrap()
    };
    assert!(frame("full", "base", "origin_mm") < 0.2, "{summary:#}");
    assert!(frame("full", "base", "rotation_deg") < 0.01, "{summary:#}");
    assert!(frame("full", "tool", "origin_mm") < 0.2, "{summary:#}");
    assert!(frame("full", "tool", "rotation_deg") < 0.01, "{summary:#}");
    // The registration alone puts link errors into them.
    for which in ["base", "tool"] {
        let (registration, full) = (
            frame("registration", which, "origin_mm"),
            frame("full", which, "origin_mm"),
        );
        assert!(
            registration > 5.0 * full,
            "{which}: {registration} vs {full} mm"
        );
    }
}

#[test]
fn a_checkout_without_the_transforms_is_refused_by_name() {
    let checkout = tempfile::tempdir().unwrap();
    let work = tempfile::tempdir().unwrap();
    write_checkout(checkout.path());
    std::fs::remove_file(checkout.path().join("TransFlangtoNest0.csv")).unwrap();
    let out = script(checkout.path(), work.path());
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("TransFlangtoNest0.csv is missing"),
        "{stderr}"
    );
}
