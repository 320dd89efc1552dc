//! `robcal import urdf` and `robcal export urdf` end to end on two arms (tests/data/arm6.urdf,
//! tests/data/arm7.urdf): the imported model, the calibrated model and the exported URDF are
//! checked against a forward kinematics of the URDF written here from the URDF elements alone
//! (homogeneous transforms, metres → mm), independent of the converter. The stock arms, checked
//! by a third-party URDF library, are in `urdf_stock.rs`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use nalgebra::{Isometry3, Matrix3, Matrix4, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robcal::urdf::{ErrorRule, Urdf, export, import};
use robcal_sdk::kinematics::{Chain, JointKind, identifiability};
use robcal_sdk::model::RobotModelFile;

// ---------------------------------------------------------------- independent URDF FK

fn numbers(node: Option<roxmltree::Node<'_, '_>>, attr: &str, default: [f64; 3]) -> [f64; 3] {
    match node.and_then(|n| n.attribute(attr)) {
        Some(text) => {
            let v: Vec<f64> = text
                .split_whitespace()
                .map(|t| t.parse().unwrap())
                .collect();
            [v[0], v[1], v[2]]
        }
        None => default,
    }
}

fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Rotation by `angle` about the unit vector `k` (Rodrigues).
fn rot_axis(k: Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let kx = Matrix3::new(0.0, -k.z, k.y, k.z, 0.0, -k.x, -k.y, k.x, 0.0);
    Matrix3::identity() * c + k * k.transpose() * (1.0 - c) + kx * s
}

fn homogeneous(r: Matrix3<f64>, p: Vector3<f64>) -> Matrix4<f64> {
    let mut t = Matrix4::identity();
    t.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    t.fixed_view_mut::<3, 1>(0, 3).copy_from(&p);
    t
}

/// Pose (mm) of link `tip` in link `base` for the moving joints' values `q` (rad, or mm for
/// prismatic joints), base first.
fn urdf_fk(text: &str, base: &str, tip: &str, q: &[f64]) -> Matrix4<f64> {
    let doc = roxmltree::Document::parse(text).unwrap();
    let joints: Vec<_> = doc
        .root_element()
        .children()
        .filter(|n| n.has_tag_name("joint"))
        .collect();
    let child_link = |j: &roxmltree::Node<'_, '_>, tag: &str| {
        j.children()
            .find(|c| c.has_tag_name(tag))
            .unwrap()
            .attribute("link")
            .unwrap()
            .to_owned()
    };
    let mut chain = Vec::new();
    let mut link = tip.to_owned();
    while link != base {
        let j = *joints
            .iter()
            .find(|j| child_link(j, "child") == link)
            .unwrap();
        link = child_link(&j, "parent");
        chain.push(j);
    }
    chain.reverse();
    let mut t = Matrix4::identity();
    let mut qi = 0;
    for j in chain {
        let origin = j.children().find(|c| c.has_tag_name("origin"));
        let [x, y, z] = numbers(origin, "xyz", [0.0; 3]);
        let [r, p, yaw] = numbers(origin, "rpy", [0.0; 3]);
        t *= homogeneous(
            rot_z(yaw) * rot_y(p) * rot_x(r),
            Vector3::new(x, y, z) * 1000.0,
        );
        let axis = Vector3::from(numbers(
            j.children().find(|c| c.has_tag_name("axis")),
            "xyz",
            [1.0, 0.0, 0.0],
        ))
        .normalize();
        match j.attribute("type").unwrap() {
            "revolute" | "continuous" => {
                t *= homogeneous(rot_axis(axis, q[qi]), Vector3::zeros());
                qi += 1;
            }
            "prismatic" => {
                t *= homogeneous(Matrix3::identity(), axis * q[qi]);
                qi += 1;
            }
            "fixed" => {}
            other => panic!("joint type {other} in a test chain"),
        }
    }
    assert_eq!(qi, q.len(), "joint values for the chain");
    t
}

fn matrix(iso: &Isometry3<f64>) -> Matrix4<f64> {
    iso.to_homogeneous()
}

/// Largest position (mm) and rotation-matrix element difference of two poses.
fn difference(a: &Matrix4<f64>, b: &Matrix4<f64>) -> (f64, f64) {
    let dp = (a.fixed_view::<3, 1>(0, 3) - b.fixed_view::<3, 1>(0, 3)).norm();
    let dr = (a.fixed_view::<3, 3>(0, 0) - b.fixed_view::<3, 3>(0, 0)).amax();
    (dp, dr)
}

// ---------------------------------------------------------------- helpers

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

fn ok(out: Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        out.status.success(),
        "robcal failed: {stderr}{}",
        String::from_utf8_lossy(&out.stdout)
    );
    stderr
}

fn load(path: &Path) -> RobotModelFile {
    RobotModelFile::from_toml(
        &std::fs::read_to_string(path).unwrap(),
        &path.display().to_string(),
    )
    .unwrap()
}

fn random_joints(chain: &Chain, rng: &mut ChaCha8Rng) -> Vec<f64> {
    chain
        .joint_limits()
        .iter()
        .map(|&(lo, hi)| rng.random_range(lo..hi))
        .collect()
}

/// Joint values as written in files: deg, mm for prismatic joints.
fn file_joints(chain: &Chain, q: &[f64]) -> Vec<f64> {
    q.iter()
        .zip(chain.joint_kinds())
        .map(|(&v, k)| match k {
            JointKind::Revolute => v.to_degrees(),
            JointKind::Prismatic => v,
        })
        .collect()
}

fn link_pose(chain: &Chain, index: usize) -> Isometry3<f64> {
    Chain::new(vec![chain.links[index].clone()]).forward(&[], &[])
}

/// `text` without the measuring frame and tool point elements export adds before `</robot>`,
/// and those elements.
fn without_frames(text: &str) -> (String, Option<String>) {
    let Some(at) = text.find("<!-- Calibrated by robcal") else {
        return (text.to_owned(), None);
    };
    let block = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let end = text.rfind("</robot>").unwrap();
    (
        format!("{}{}", &text[..block], &text[end..]),
        Some(text[block..end].to_owned()),
    )
}

/// The lines of `exported` are those of `original`, except that lines with `<origin` may
/// differ, lines holding only a new `<origin …/>` element may be added, and the measuring
/// frame and tool point elements are added before `</robot>`. Returns how many origin lines
/// were changed or added.
fn only_origins_differ(original: &str, exported: &str) -> usize {
    let (exported, added) = without_frames(exported);
    let added = added.expect("the measuring frame and tool point elements");
    for element in [
        "<link name=\"measuring_frame\"/>",
        "<joint name=\"measuring_frame_joint\" type=\"fixed\">",
        "<link name=\"tool_point\"/>",
        "<joint name=\"tool_point_joint\" type=\"fixed\">",
    ] {
        assert_eq!(added.matches(element).count(), 1, "{element} in {added}");
    }
    let (original, _) = without_frames(original);
    let (a, b): (Vec<&str>, Vec<&str>) = (original.lines().collect(), exported.lines().collect());
    let (mut i, mut k, mut changed) = (0, 0, 0);
    while i < a.len() || k < b.len() {
        if i < a.len() && k < b.len() && a[i] == b[k] {
            i += 1;
            k += 1;
        } else if i < a.len() && k < b.len() && a[i].contains("<origin") && b[k].contains("<origin")
        {
            let shape = |l: &str| l.split('"').step_by(2).collect::<Vec<_>>().join("\"");
            assert_eq!(shape(a[i]), shape(b[k]), "only attribute values change");
            i += 1;
            k += 1;
            changed += 1;
        } else if k < b.len() && b[k].trim_start().starts_with("<origin ") && b[k].ends_with("/>") {
            k += 1;
            changed += 1;
        } else {
            panic!(
                "exported URDF differs outside joint origins at original line {}: {:?} vs {:?}",
                i + 1,
                a.get(i),
                b.get(k)
            );
        }
    }
    changed
}

// ---------------------------------------------------------------- the round trip

struct Arm {
    file: &'static str,
    base: &'static str,
    tip: &'static str,
    joints: usize,
    /// The tool point given to the import (mm, tip link frame), off the last joint's axis.
    tool: &'static str,
    /// Error parameters: 4 per revolute joint, 2 per prismatic, base and tool point, less the
    /// 3 a position measurement cannot see.
    parameters: usize,
}

const ARM6: Arm = Arm {
    file: "arm6.urdf",
    base: "base_link",
    tip: "tool0",
    joints: 6,
    tool: "40,-30,120",
    parameters: 27,
};

const ARM7: Arm = Arm {
    file: "arm7.urdf",
    base: "base",
    tip: "flange",
    joints: 7,
    tool: "-25,60,80",
    parameters: 29,
};

fn translation(p: Vector3<f64>) -> Matrix4<f64> {
    homogeneous(Matrix3::identity(), p)
}

fn round_trip(arm: &Arm, seed: u64) {
    let dir = tempfile::tempdir().unwrap();
    let urdf_path = data(arm.file);
    let urdf_text = std::fs::read_to_string(&urdf_path).unwrap();
    let model_path = dir.path().join("model.toml");
    ok(robcal(&[
        "import",
        "urdf",
        urdf_path.to_str().unwrap(),
        "--base",
        arm.base,
        "--tip",
        arm.tip,
        "--tool",
        arm.tool,
        "--output",
        model_path.to_str().unwrap(),
    ]));
    let model = load(&model_path);
    let chain = model.chain();
    assert_eq!(chain.joint_count(), arm.joints);
    assert_eq!(chain.error_parameter_count(), arm.parameters);
    let tool: Vec<f64> = arm.tool.split(',').map(|v| v.parse().unwrap()).collect();
    let tool = translation(Vector3::new(tool[0], tool[1], tool[2]));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);

    // 1. The imported model's forward kinematics is the URDF's, with the tool point.
    let (mut dp_max, mut dr_max) = (0.0f64, 0.0f64);
    for _ in 0..200 {
        let q = random_joints(chain, &mut rng);
        let (dp, dr) = difference(
            &matrix(&chain.forward(&q, &[])),
            &(urdf_fk(&urdf_text, arm.base, arm.tip, &q) * tool),
        );
        dp_max = dp_max.max(dp);
        dr_max = dr_max.max(dr);
    }
    println!(
        "{}: imported model vs URDF FK, 200 poses: max |Δp| = {dp_max:.3e} mm, max |ΔR| = {dr_max:.3e}",
        arm.file
    );
    assert!(dp_max < 1e-6 && dr_max < 1e-9, "{dp_max} mm, {dr_max}");

    // `robcal predict` gives the same positions (it prints six decimals).
    let poses: Vec<Vec<f64>> = (0..5).map(|_| random_joints(chain, &mut rng)).collect();
    let header: Vec<String> = (1..=arm.joints).map(|i| format!("q{i}")).collect();
    let mut csv = header.join(",") + "\n";
    for q in &poses {
        let v: Vec<String> = file_joints(chain, q)
            .iter()
            .map(|v| format!("{v:?}"))
            .collect();
        csv += &(v.join(",") + "\n");
    }
    let joints_path = dir.path().join("joints.csv");
    std::fs::write(&joints_path, csv).unwrap();
    let predicted = robcal(&[
        "predict",
        "--robot",
        model_path.to_str().unwrap(),
        "--joints",
        joints_path.to_str().unwrap(),
    ]);
    let text = String::from_utf8(predicted.stdout.clone()).unwrap();
    ok(predicted);
    for (line, q) in text.lines().skip(1).zip(&poses) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let t = urdf_fk(&urdf_text, arm.base, arm.tip, q) * tool;
        for axis in 0..3 {
            assert!((v[axis] - t[(axis, 3)]).abs() < 1e-5, "{line} vs {t}");
        }
    }

    // 2. Every error parameter is identifiable from positions over a spread of poses.
    let names = model.parameter_names();
    let mut jacobian = nalgebra::DMatrix::zeros(3 * 50, names.len());
    for p in 0..50 {
        let q = random_joints(chain, &mut rng);
        let (_, j) = chain.parameter_jacobian(&q, &[]);
        jacobian
            .view_mut((3 * p, 0), (3, names.len()))
            .copy_from(&j.rows(0, 3));
    }
    let report = identifiability::analyze(&jacobian, &names);
    assert_eq!(report.rank, names.len(), "groups: {:?}", report.groups);

    // 3. Calibrate on synthetic positions of a perturbed robot.
    let delta: Vec<f64> = chain
        .error_parameters()
        .iter()
        .map(|p| {
            let base = p.name.starts_with("B.");
            match (p.kind.is_rotation(), base) {
                (false, false) => rng.random_range(-0.5..0.5),
                (true, false) => rng.random_range(-0.2f64..0.2).to_radians(),
                (false, true) => rng.random_range(-20.0..20.0),
                (true, true) => rng.random_range(-2.0f64..2.0).to_radians(),
            }
        })
        .collect();
    let truth = model.with_delta(&delta);
    let mut csv = header.join(",") + ",x,y,z\n";
    for _ in 0..80 {
        let q = random_joints(chain, &mut rng);
        let p = truth.chain().position(&q, &[]);
        let mut v: Vec<String> = file_joints(chain, &q)
            .iter()
            .map(|v| format!("{v:?}"))
            .collect();
        v.extend([p.x, p.y, p.z].map(|x| format!("{x:?}")));
        csv += &(v.join(",") + "\n");
    }
    let data_path = dir.path().join("data.csv");
    std::fs::write(&data_path, csv).unwrap();
    let cal_path = dir.path().join("calibrated.toml");
    ok(robcal(&[
        "identify",
        "--robot",
        model_path.to_str().unwrap(),
        "--data",
        data_path.to_str().unwrap(),
        "--output",
        cal_path.to_str().unwrap(),
    ]));
    let cal = load(&cal_path);
    let (mut before, mut after) = (0.0f64, 0.0f64);
    for _ in 0..40 {
        let q = random_joints(chain, &mut rng);
        let real = truth.chain().position(&q, &[]);
        before = before.max((chain.position(&q, &[]) - real).norm());
        after = after.max((cal.chain().position(&q, &[]) - real).norm());
    }
    println!(
        "{}: held-out max error before {before:.3} mm, after calibration {after:.2e} mm",
        arm.file
    );
    assert!(before > 1.0, "the perturbation is visible: {before} mm");
    assert!(after < 1e-3, "calibration recovers the robot: {after} mm");

    // 4. Export: the written URDF from the measuring frame to the tool point is the
    // calibrated model.
    let out_path = dir.path().join("calibrated.urdf");
    let stderr = ok(robcal(&[
        "export",
        "urdf",
        "--robot",
        cal_path.to_str().unwrap(),
        "--urdf",
        urdf_path.to_str().unwrap(),
        "--output",
        out_path.to_str().unwrap(),
    ]));
    assert!(stderr.contains("joint origins rewritten"), "{stderr}");
    let exported = std::fs::read_to_string(&out_path).unwrap();
    let changed = only_origins_differ(&urdf_text, &exported);
    assert!(changed >= arm.joints - 2, "{changed} origins rewritten");
    let cal_chain = cal.chain();
    let base_inv = matrix(&link_pose(cal_chain, 0).inverse());
    let tool = link_pose(cal_chain, cal_chain.links.len() - 1).to_homogeneous();
    let (mut dp_max, mut dr_max) = (0.0f64, 0.0f64);
    for _ in 0..200 {
        let q = random_joints(chain, &mut rng);
        let model_pose = matrix(&cal_chain.forward(&q, &[]));
        let urdf_pose = urdf_fk(&exported, "measuring_frame", "tool_point", &q);
        let (dp, dr) = difference(&model_pose, &urdf_pose);
        dp_max = dp_max.max(dp);
        dr_max = dr_max.max(dr);
    }
    println!(
        "{}: exported URDF vs calibrated model, 200 poses: max |Δp| = {dp_max:.3e} mm, max |ΔR| = {dr_max:.3e}",
        arm.file
    );
    assert!(dp_max < 1e-6 && dr_max < 1e-9, "{dp_max} mm, {dr_max}");

    // The exported URDF imports again, and its nominal model is the calibrated robot.
    let again = robcal::urdf::Urdf::parse(&exported, "calibrated.urdf").unwrap();
    let re = import(&again, arm.base, arm.tip, ErrorRule::Full, None).unwrap();
    for _ in 0..20 {
        let q = random_joints(chain, &mut rng);
        let p = (base_inv * matrix(&cal_chain.forward(&q, &[])))
            .fixed_view::<3, 1>(0, 3)
            .into_owned();
        let r = re.model.chain().forward(&q, &[])
            * nalgebra::Point3::from(tool.fixed_view::<3, 1>(0, 3).into_owned());
        assert!((p - r.coords).norm() < 1e-6);
    }

    // Exported again into its own output (after another calibration), the measuring frame and
    // tool point joints are rewritten, not added twice.
    let delta: Vec<f64> = (0..re.model.parameter_names().len())
        .map(|_| rng.random_range(-0.01..0.01))
        .collect();
    let recal = re.model.with_delta(&delta);
    let twice = export(&exported, &again, &recal, "recal.toml").unwrap();
    assert!(!twice.base.added && !twice.tool.added);
    assert!(only_origins_differ(&exported, &twice.text) >= arm.joints - 2);
    for _ in 0..20 {
        let q = random_joints(chain, &mut rng);
        let (dp, dr) = difference(
            &matrix(&recal.chain().forward(&q, &[])),
            &urdf_fk(&twice.text, "measuring_frame", "tool_point", &q),
        );
        assert!(dp < 1e-6 && dr < 1e-9, "{dp} mm {dr}");
    }
}

#[test]
fn six_axis_arm_imports_calibrates_and_exports() {
    round_trip(&ARM6, 6);
}

#[test]
fn seven_axis_arm_with_a_prismatic_joint_imports_calibrates_and_exports() {
    round_trip(&ARM7, 7);
}

// ---------------------------------------------------------------- rules and refusals

fn parse(name: &str) -> (String, Urdf) {
    let text = std::fs::read_to_string(data(name)).unwrap();
    let urdf = Urdf::parse(&text, name).unwrap();
    (text, urdf)
}

#[test]
fn the_offsets_rule_identifies_joint_offsets_base_and_tool_only() {
    let (text, urdf) = parse("arm7.urdf");
    let imported = import(&urdf, "base", "flange", ErrorRule::Offsets, None).unwrap();
    let names = imported.model.parameter_names();
    for n in &names {
        assert!(
            n.starts_with("B.")
                || n.starts_with("T.")
                || n.ends_with(".theta")
                || n.ends_with(".d"),
            "{n}"
        );
    }
    // The first joint's offset is the base's rotation about it: not a parameter.
    assert!(!names.contains(&"j1.theta".to_owned()), "{names:?}");
    assert!(names.contains(&"j4.d".to_owned()), "{names:?}");
    // Offsets alone, folded into origins, give the same forward kinematics.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let delta: Vec<f64> = names
        .iter()
        .map(|_| rng.random_range(-0.01..0.01))
        .collect();
    let cal = imported.model.with_delta(&delta);
    let out = export(&text, &urdf, &cal, "cal.toml").unwrap();
    let chain = cal.chain();
    let base_inv = matrix(&link_pose(chain, 0).inverse());
    let tool = link_pose(chain, chain.links.len() - 1).to_homogeneous();
    for _ in 0..50 {
        let q = random_joints(chain, &mut rng);
        let (dp, dr) = difference(
            &(base_inv * matrix(&chain.forward(&q, &[]))),
            &(urdf_fk(&out.text, "base", "flange", &q) * tool),
        );
        assert!(dp < 1e-6 && dr < 1e-9, "{dp} mm {dr}");
    }
    // j1 carries nothing, so its origin is kept as written.
    assert!(!out.changed.contains(&"j1".to_owned()), "{:?}", out.changed);
}

#[test]
fn a_model_not_imported_from_this_urdf_is_refused() {
    let (text6, urdf6) = parse("arm6.urdf");
    let (text7, urdf7) = parse("arm7.urdf");
    let model6 = import(&urdf6, "base_link", "tool0", ErrorRule::Full, None).unwrap();
    let e = export(&text7, &urdf7, &model6.model, "cal6.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("cal6.toml")
            && e.contains("`joint_1`")
            && e.contains("not imported from this URDF"),
        "{e}"
    );
    // Same joint names, other nominal geometry: the URDF changed since the import.
    let edited = model6.toml.replace(
        "{ kind = \"Ty\", value = 600.0 }",
        "{ kind = \"Ty\", value = 601.0 }",
    );
    assert_ne!(edited, model6.toml);
    let edited = RobotModelFile::from_toml(&edited, "edited.toml").unwrap();
    let e = export(&text6, &urdf6, &edited, "edited.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("link `joint_3`") && e.contains("`Ty`"), "{e}");
    // A model written by hand.
    let puma = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/robots/puma560.toml");
    let puma = RobotModelFile::from_toml(&std::fs::read_to_string(&puma).unwrap(), "puma560.toml")
        .unwrap();
    let e = export(&text6, &urdf6, &puma, "puma560.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("puma560.toml") && e.contains("link `1`"), "{e}");
    // Only part of the chain.
    let part = import(&urdf6, "base_link", "link_3", ErrorRule::Full, None).unwrap();
    assert!(export(&text6, &urdf6, &part.model, "part.toml").is_ok());
    assert!(export(&text7, &urdf7, &part.model, "part.toml").is_err());
}

fn import_error(text: &str, base: &str, tip: &str) -> String {
    match Urdf::parse(text, "bad.urdf") {
        Err(e) => format!("{e:#}"),
        Ok(u) => format!(
            "{:#}",
            import(&u, base, tip, ErrorRule::Full, None).expect_err("the import must fail")
        ),
    }
}

#[test]
fn bad_urdfs_are_refused_naming_the_file_and_the_element() {
    let (text, _) = parse("arm6.urdf");
    // A mimic joint in the chain.
    let e = import_error(&text, "base_link", "finger_right");
    assert!(
        e.contains("bad.urdf:") && e.contains("joint `finger_right_joint`") && e.contains("mimic"),
        "{e}"
    );
    // A missing link.
    let e = import_error(&text, "base_link", "tool9");
    assert!(e.contains("bad.urdf") && e.contains("`tool9`"), "{e}");
    // A chain that does not connect base to tip (siblings, and reversed).
    let e = import_error(&text, "finger_left", "finger_right");
    assert!(
        e.contains("does not descend from link `finger_left`"),
        "{e}"
    );
    let e = import_error(&text, "tool0", "base_link");
    assert!(e.contains("does not descend"), "{e}");
    // Bad numbers, with the line of the element.
    let e = import_error(
        &text.replace("0.15 0 0.2", "0.15 0,0 0.2"),
        "base_link",
        "tool0",
    );
    assert!(
        e.starts_with("bad.urdf:31:") && e.contains("joint `joint_2`") && e.contains("xyz"),
        "{e}"
    );
    let e = import_error(
        &text.replace(
            "lower=\"-2.5\" upper=\"1.2\"",
            "lower=\"-2.5\" upper=\"inf\"",
        ),
        "base_link",
        "tool0",
    );
    assert!(e.contains("joint `joint_3`") && e.contains("upper"), "{e}");
    let e = import_error(
        &text.replace(
            "lower=\"-2.5\" upper=\"1.2\"",
            "lower=\"1.2\" upper=\"-2.5\"",
        ),
        "base_link",
        "tool0",
    );
    assert!(
        e.contains("joint `joint_3`") && e.contains("lower must be below upper"),
        "{e}"
    );
    let e = import_error(
        &text.replace("<axis xyz=\"0 0 -1\"/>", "<axis xyz=\"0 0 0\"/>"),
        "base_link",
        "tool0",
    );
    assert!(
        e.contains("joint `joint_6`") && e.contains("zero vector"),
        "{e}"
    );
    // A revolute joint without limits, a floating joint, an undefined link.
    let no_limit = text.replace(
        "<limit lower=\"-1.5\" upper=\"1.7\" effort=\"100\" velocity=\"2\"/>",
        "",
    );
    let e = import_error(&no_limit, "base_link", "tool0");
    assert!(e.contains("joint `joint_2`") && e.contains("<limit"), "{e}");
    let floating = text.replace(
        "<joint name=\"world_to_base\" type=\"fixed\">",
        "<joint name=\"world_to_base\" type=\"floating\">",
    );
    let e = import_error(&floating, "world", "tool0");
    assert!(
        e.contains("joint `world_to_base`") && e.contains("floating"),
        "{e}"
    );
    let e = import_error(
        &text.replace("<child link=\"link_4\"/>", "<child link=\"link_44\"/>"),
        "base_link",
        "tool0",
    );
    assert!(
        e.contains("joint `joint_4`") && e.contains("`link_44` is not defined"),
        "{e}"
    );
}

#[test]
fn the_commands_fail_with_the_file_in_the_message() {
    let urdf = data("arm6.urdf");
    let out = robcal(&[
        "import",
        "urdf",
        urdf.to_str().unwrap(),
        "--base",
        "base_link",
        "--tip",
        "finger_right",
    ]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("arm6.urdf")
            && stderr.contains("finger_right_joint")
            && stderr.contains("mimic"),
        "{stderr}"
    );
    let puma = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/robots/puma560.toml");
    let out = robcal(&[
        "export",
        "urdf",
        "--robot",
        puma.to_str().unwrap(),
        "--urdf",
        urdf.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("puma560.toml") && stderr.contains("not imported"),
        "{stderr}"
    );
}

#[test]
fn a_tool_point_that_is_not_three_lengths_is_refused() {
    let urdf = data("arm6.urdf");
    for (tool, expected) in [
        ("40,-30", "`40,-30` has 2 value(s), expected X,Y,Z (mm)"),
        ("40,x,120", "Y = `x` is not a number (mm)"),
        ("40,-30,1e6", "Z is 1000000.0, expected a finite length"),
    ] {
        let out = robcal(&[
            "import",
            "urdf",
            urdf.to_str().unwrap(),
            "--base",
            "base_link",
            "--tip",
            "tool0",
            "--tool",
            tool,
        ]);
        assert!(!out.status.success(), "{tool}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("--tool") && stderr.contains(expected),
            "{tool}: {stderr}"
        );
    }
}

#[test]
fn export_refuses_names_it_would_add_and_a_moving_joint_above_the_base() {
    let (text, urdf) = parse("arm6.urdf");
    let model = import(&urdf, "base_link", "tool0", ErrorRule::Full, None)
        .unwrap()
        .model;
    // A link of the name the measuring frame gets, but not an earlier export's.
    let taken = text.replace(
        "<link name=\"finger_left\"/>",
        "<link name=\"finger_left\"/>\n  <link name=\"measuring_frame\"/>",
    );
    let u = Urdf::parse(&taken, "taken.urdf").unwrap();
    let e = format!("{:#}", export(&taken, &u, &model, "m.toml").unwrap_err());
    assert!(
        e.contains("taken.urdf") && e.contains("link `measuring_frame`") && e.contains("rename"),
        "{e}"
    );
    // A joint of the tool point's name that is not the tip → tool_point joint.
    let taken = text.replace(
        "<joint name=\"finger_left_joint\"",
        "<joint name=\"tool_point_joint\"",
    );
    let u = Urdf::parse(&taken, "taken.urdf").unwrap();
    let e = format!("{:#}", export(&taken, &u, &model, "m.toml").unwrap_err());
    assert!(
        e.starts_with("taken.urdf:") && e.contains("joint `tool_point_joint` is a prismatic joint"),
        "{e}"
    );
    // A chain from link_1: the base hangs below joint_1, which moves.
    let part = import(&urdf, "link_1", "tool0", ErrorRule::Full, None).unwrap();
    let e = format!(
        "{:#}",
        export(&text, &urdf, &part.model, "part.toml").unwrap_err()
    );
    assert!(
        e.contains("joint `joint_1` above the base link `link_1` is revolute"),
        "{e}"
    );
}
