//! Stock six-axis URDFs calibrated through the `robcal` binary and checked by a third-party URDF
//! implementation: openrr's `k` on `urdf-rs` (tests/data/irb2400.urdf, tests/data/ur10.urdf;
//! each file names its source and licence).
//!
//! The true robot is the stock URDF with every joint origin of the chain moved 0.5–1 mm and
//! turned 0.05–0.1° (random directions), joint offsets of 0.05–0.1°, the base standing
//! somewhere in the measuring frame and a tool point off the last joint's axis, evaluated by
//! `k`. It is measured with 0.02 mm Gaussian noise per axis. `robcal import urdf` →
//! `identify` → `export urdf` gives a calibrated URDF, which `k` evaluates at 100 new poses.
//!
//! The noise-level error the calibrated URDF is compared with: the true robot's own error
//! against the same noisy held-out measurements, mean |truth(q) − m| (about 1.6 · 0.02 mm).
//! A calibration that misses directions the tool point sees (the last joint's axis tilts,
//! which an import choosing parameters at the flange centre left out) is far above it.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use k::nalgebra as kna;
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use robcal::urdf::{ErrorRule, Urdf, import};
use robcal_sdk::kinematics::identifiability;
use robcal_sdk::model::RobotModelFile;

/// Measurement noise σ per axis (mm).
const NOISE: f64 = 0.02;
/// Poses measured for the calibration, and new ones it is judged on.
const TRAINING: usize = 80;
const HELD_OUT: usize = 100;

struct Stock {
    file: &'static str,
    tip: &'static str,
    /// The tool point in the tip link's frame (mm), off the last joint's axis.
    tool: [f64; 3],
    seed: u64,
}

/// IRB 2400: `tool0`'s x axis is joint 6's axis.
const IRB2400: Stock = Stock {
    file: "irb2400.urdf",
    tip: "tool0",
    tool: [160.0, 35.0, -25.0],
    seed: 2400,
};

/// UR10: `tool0`'s z axis is the wrist 3 axis.
const UR10: Stock = Stock {
    file: "ur10.urdf",
    tip: "tool0",
    tool: [30.0, -40.0, 140.0],
    seed: 10,
};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn robcal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_robcal"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(out: &Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        out.status.success(),
        "robcal failed: {stderr}{}",
        String::from_utf8_lossy(&out.stdout)
    );
    stderr
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `k`'s pose (m) as this crate's nalgebra pose in mm.
fn mm(iso: &kna::Isometry3<f64>) -> Isometry3<f64> {
    let t = iso.translation.vector * 1000.0;
    let q = iso.rotation.quaternion().coords;
    Isometry3::from_parts(
        Translation3::new(t.x, t.y, t.z),
        UnitQuaternion::from_quaternion(Quaternion::new(q.w, q.x, q.y, q.z)),
    )
}

/// A URDF as `k` builds it, with the joints of the chain from `base_link` to `tip` in order.
struct KArm {
    chain: k::Chain<f64>,
    /// Moving joints of the chain, base first, with their limits (rad).
    joints: Vec<(String, f64, f64)>,
    /// Every joint of the chain, fixed ones included.
    all: Vec<String>,
}

impl KArm {
    fn new(text: &str, tip: &str) -> KArm {
        let robot = urdf_rs::read_from_string(text).unwrap();
        let mut all = Vec::new();
        let mut link = tip.to_owned();
        while link != "base_link" {
            let j = robot.joints.iter().find(|j| j.child.link == link).unwrap();
            all.push(j.name.clone());
            link = j.parent.link.clone();
        }
        all.reverse();
        let joints = all
            .iter()
            .map(|n| robot.joints.iter().find(|j| &j.name == n).unwrap())
            .filter(|j| !matches!(j.joint_type, urdf_rs::JointType::Fixed))
            .map(|j| (j.name.clone(), j.limit.lower, j.limit.upper))
            .collect();
        KArm {
            chain: k::Chain::from(&robot),
            joints,
            all,
        }
    }

    /// Pose (mm) of link `link` in the URDF's root link at joints `q` (rad, chain order).
    fn pose(&self, q: &[f64], link: &str) -> Isometry3<f64> {
        for ((name, _, _), &v) in self.joints.iter().zip(q) {
            self.chain
                .find(name)
                .unwrap()
                .set_joint_position(v)
                .unwrap();
        }
        self.chain.update_transforms();
        mm(&self
            .chain
            .find_link(link)
            .unwrap()
            .world_transform()
            .unwrap())
    }
}

fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if (0.1..1.0).contains(&v.norm()) {
            return v.normalize();
        }
    }
}

/// The true robot: the stock URDF with every chain joint's origin moved and turned, joint
/// offsets, a base and a tool point.
struct Truth {
    arm: KArm,
    tip: String,
    offsets: Vec<f64>,
    base: Isometry3<f64>,
    tool: Vector3<f64>,
}

impl Truth {
    fn new(text: &str, stock: &Stock, rng: &mut ChaCha8Rng) -> Truth {
        let arm = KArm::new(text, stock.tip);
        for name in &arm.all {
            let node = arm.chain.find(name).unwrap();
            let shift = unit(rng) * rng.random_range(0.5..1.0) / 1000.0;
            let turn = unit(rng) * rng.random_range(0.05f64..0.1).to_radians();
            let error = kna::Isometry3::from_parts(
                kna::Translation3::new(shift.x, shift.y, shift.z),
                kna::UnitQuaternion::from_scaled_axis(kna::Vector3::new(turn.x, turn.y, turn.z)),
            );
            node.set_origin(node.origin() * error);
        }
        let offsets = (0..arm.joints.len())
            .map(|_| {
                let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                sign * rng.random_range(0.05f64..0.1).to_radians()
            })
            .collect();
        let base = Isometry3::from_parts(
            Translation3::new(1850.0, -620.0, -410.0),
            UnitQuaternion::from_euler_angles(0.4f64.to_radians(), -0.7f64.to_radians(), 2.1),
        );
        let tool = Vector3::from(stock.tool) + unit(rng) * 0.6;
        Truth {
            arm,
            tip: stock.tip.to_owned(),
            offsets,
            base,
            tool,
        }
    }

    /// The measured point (mm, measuring frame) at controller joints `q` (rad).
    fn point(&self, q: &[f64]) -> Vector3<f64> {
        let at: Vec<f64> = q.iter().zip(&self.offsets).map(|(q, o)| q + o).collect();
        (self.base * self.arm.pose(&at, &self.tip) * Point3::from(self.tool)).coords
    }

    /// Joint readings (deg) drawn within the limits, 1° clear of them.
    fn poses(&self, n: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
        (0..n)
            .map(|_| {
                self.arm
                    .joints
                    .iter()
                    .map(|(_, lo, hi)| {
                        rng.random_range(lo.to_degrees() + 1.0..hi.to_degrees() - 1.0)
                    })
                    .collect()
            })
            .collect()
    }
}

fn radians(q: &[f64]) -> Vec<f64> {
    q.iter().map(|v| v.to_radians()).collect()
}

fn csv(poses: &[Vec<f64>], points: Option<&[Vector3<f64>]>) -> String {
    let n = poses[0].len();
    let mut out: Vec<String> = (1..=n).map(|i| format!("q{i}")).collect();
    if points.is_some() {
        out.extend(["x", "y", "z"].map(String::from));
    }
    let mut text = out.join(",") + "\n";
    for (i, q) in poses.iter().enumerate() {
        let mut row: Vec<String> = q.iter().map(|v| format!("{v:?}")).collect();
        if let Some(p) = points {
            row.extend(p[i].iter().map(|v| format!("{v:?}")));
        }
        text += &(row.join(",") + "\n");
    }
    text
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = v.fold((0.0, 0), |(s, n), x| (s + x, n + 1));
    sum / n as f64
}

/// Identifies `model` from the training file, exports the URDF and returns the calibrated
/// URDF's points (mm, `k`, measuring frame → `tool_point`) at the held-out poses, with
/// `robcal predict`'s points for the same poses.
fn calibrate(
    dir: &Path,
    tag: &str,
    model: &Path,
    urdf: &Path,
    training: &Path,
    held_out: &[Vec<f64>],
) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>, String) {
    let calibrated = dir.join(format!("{tag}-calibrated.toml"));
    ok(&robcal(&[
        "identify",
        "--robot",
        path(model),
        "--data",
        path(training),
        "--output",
        path(&calibrated),
    ]));
    let out = dir.join(format!("{tag}-calibrated.urdf"));
    let stderr = ok(&robcal(&[
        "export",
        "urdf",
        "--robot",
        path(&calibrated),
        "--urdf",
        path(urdf),
        "--output",
        path(&out),
    ]));
    let text = std::fs::read_to_string(&out).unwrap();
    let arm = KArm::new(&text, "tool_point");
    // Measured from the root `k` builds the tree from: the measuring frame.
    let points = held_out
        .iter()
        .map(|q| arm.pose(&radians(q), "tool_point").translation.vector)
        .collect();
    let joints = dir.join(format!("{tag}-held-out-joints.csv"));
    std::fs::write(&joints, csv(held_out, None)).unwrap();
    let predicted = robcal(&[
        "predict",
        "--robot",
        path(&calibrated),
        "--joints",
        path(&joints),
    ]);
    ok(&predicted);
    let predicted = String::from_utf8(predicted.stdout)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            Vector3::new(v[0], v[1], v[2])
        })
        .collect();
    (points, predicted, stderr + &text)
}

fn stock_arm_calibrated_urdf_is_at_the_noise_level(stock: &Stock) {
    let dir = tempfile::tempdir().unwrap();
    let urdf_path = data(stock.file);
    let text = std::fs::read_to_string(&urdf_path).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(stock.seed);
    let truth = Truth::new(&text, stock, &mut rng);
    let noise = Normal::new(0.0, NOISE).unwrap();
    let measure = |poses: &[Vec<f64>], rng: &mut ChaCha8Rng| -> Vec<Vector3<f64>> {
        poses
            .iter()
            .map(|q| {
                truth.point(&radians(q))
                    + Vector3::new(noise.sample(rng), noise.sample(rng), noise.sample(rng))
            })
            .collect()
    };
    let training = truth.poses(TRAINING, &mut rng);
    let training_points = measure(&training, &mut rng);
    let held_out = truth.poses(HELD_OUT, &mut rng);
    let measured = measure(&held_out, &mut rng);
    let training_path = dir.path().join("training.csv");
    std::fs::write(&training_path, csv(&training, Some(&training_points))).unwrap();

    // Import with the tool point's nominal position: 27 parameters.
    let model_path = dir.path().join("model.toml");
    let tool = stock.tool.map(|v| v.to_string()).join(",");
    let stderr = ok(&robcal(&[
        "import",
        "urdf",
        path(&urdf_path),
        "--base",
        "base_link",
        "--tip",
        stock.tip,
        "--tool",
        &tool,
        "--output",
        path(&model_path),
    ]));
    assert!(stderr.contains("27 error parameters"), "{stderr}");
    assert!(!stderr.contains("move nothing"), "{stderr}");

    let (points, predicted, exported) = calibrate(
        dir.path(),
        "27",
        &model_path,
        &urdf_path,
        &training_path,
        &held_out,
    );
    // The base and tool point are printed and written as URDF origins, rounding noise dropped.
    assert!(
        exported.contains("base: joint `measuring_frame_joint` (`measuring_frame` -> `base_link`, added): <origin xyz=\"")
            && exported.contains("tool point: joint `tool_point_joint`"),
        "{exported}"
    );
    let values = |key: &'static str| exported.split(key).skip(1);
    for attr in values("xyz=\"").chain(values("rpy=\"")) {
        let value = &attr[..attr.find('"').unwrap()];
        let numbers: Vec<&str> = value.split_whitespace().collect();
        assert!(
            numbers.len() == 3
                && numbers
                    .iter()
                    .all(|n| n.parse::<f64>().is_ok() && !n.contains(['e', 'E'])),
            "{value}"
        );
    }
    let calibrated = mean(points.iter().zip(&measured).map(|(p, m)| (p - m).norm()));
    let floor = mean(
        held_out
            .iter()
            .zip(&measured)
            .map(|(q, m)| (truth.point(&radians(q)) - m).norm()),
    );
    let exact = mean(
        held_out
            .iter()
            .zip(&points)
            .map(|(q, p)| (truth.point(&radians(q)) - p).norm()),
    );
    let to_predict = points
        .iter()
        .zip(&predicted)
        .map(|(p, r)| (p - r).norm())
        .fold(0.0f64, f64::max);
    println!(
        "{}: {HELD_OUT} held-out poses, mean |URDF − measured| = {calibrated:.4} mm, true robot's {floor:.4} mm (ratio {:.3}); mean |URDF − truth| = {exact:.4} mm; max |URDF − predict| = {to_predict:.2e} mm",
        stock.file,
        calibrated / floor
    );
    assert!(
        calibrated <= 1.5 * floor,
        "{calibrated} mm against {floor} mm"
    );
    assert!(to_predict <= 1e-6, "{to_predict} mm from `robcal predict`");

    // Without the directions only a tool point off the last axis shows (what a choice made at
    // the flange centre leaves), the same data stay far above the noise.
    let urdf = Urdf::parse(&text, stock.file).unwrap();
    let at_flange = import(&urdf, "base_link", stock.tip, ErrorRule::Full, None).unwrap();
    assert_eq!(at_flange.blind.len(), 2, "{:?}", at_flange.blind);
    let model =
        RobotModelFile::from_toml(&std::fs::read_to_string(&model_path).unwrap(), "model.toml")
            .unwrap();
    let fewer: Vec<String> = model
        .parameter_names()
        .into_iter()
        .filter(|n| !at_flange.blind.contains(n))
        .collect();
    assert_eq!(fewer.len(), 25);
    let fewer_path = dir.path().join("model-25.toml");
    std::fs::write(
        &fewer_path,
        model.with_identified(&fewer).unwrap().to_toml(),
    )
    .unwrap();
    let (points, _, _) = calibrate(
        dir.path(),
        "25",
        &fewer_path,
        &urdf_path,
        &training_path,
        &held_out,
    );
    let without = mean(points.iter().zip(&measured).map(|(p, m)| (p - m).norm()));
    println!(
        "{}: without {:?}: mean |URDF − measured| = {without:.4} mm (ratio {:.3})",
        stock.file,
        at_flange.blind,
        without / floor
    );
    assert!(without > 1.5 * floor, "{without} mm against {floor} mm");
}

#[test]
fn irb2400_calibrated_urdf_is_at_the_noise_level_and_equals_predict() {
    stock_arm_calibrated_urdf_is_at_the_noise_level(&IRB2400);
}

#[test]
fn ur10_calibrated_urdf_is_at_the_noise_level_and_equals_predict() {
    stock_arm_calibrated_urdf_is_at_the_noise_level(&UR10);
}

#[test]
fn stock_arms_keep_27_parameters_whatever_the_tip_link() {
    for (file, tips) in [
        ("irb2400.urdf", &["tool0", "link_6"][..]),
        ("ur10.urdf", &["tool0", "ee_link", "wrist_3_link"][..]),
    ] {
        let text = std::fs::read_to_string(data(file)).unwrap();
        let urdf = Urdf::parse(&text, file).unwrap();
        for tip in tips {
            let imported = import(&urdf, "base_link", tip, ErrorRule::Full, None).unwrap();
            let names = imported.model.parameter_names();
            assert_eq!(names.len(), 27, "{file} to {tip}: {names:?}");
            // With the probe as the tool point, the 27 are independent over other poses.
            let at_probe = import(
                &urdf,
                "base_link",
                tip,
                ErrorRule::Full,
                Some(imported.probe),
            )
            .unwrap();
            let chain = at_probe.model.chain();
            let mut rng = ChaCha8Rng::seed_from_u64(27);
            let mut jacobian = nalgebra::DMatrix::zeros(3 * 50, names.len());
            for p in 0..50 {
                let q: Vec<f64> = chain
                    .joint_limits()
                    .iter()
                    .map(|&(lo, hi)| rng.random_range(lo..hi))
                    .collect();
                let (_, j) = chain.parameter_jacobian(&q, &[]);
                jacobian
                    .view_mut((3 * p, 0), (3, names.len()))
                    .copy_from(&j.rows(0, 3));
            }
            let report = identifiability::analyze(&jacobian, &names);
            assert_eq!(report.rank, 27, "{file} to {tip}: {:?}", report.groups);
        }
    }
}
