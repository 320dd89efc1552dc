//! Tests of the robot TOML: the shipped models, round trips and one test per kind of error.

use nalgebra::{Point3, Vector3};

use super::*;

const IRB2000: &str = include_str!("../../../configs/robots/irb2000.toml");
const PUMA560: &str = include_str!("../../../configs/robots/puma560.toml");
const SCARA: &str = include_str!("../../../configs/robots/scara.toml");
const R2000IC: &str = include_str!("../../../configs/robots/fanuc-r2000ic-165f.toml");

fn irb2000() -> RobotModelFile {
    RobotModelFile::from_toml(IRB2000, "irb2000.toml").unwrap()
}

#[test]
fn irb2000_file_matches_table_1() {
    let m = irb2000();
    assert_eq!(m.name(), "ABB IRB2000");
    let names = m.parameter_names();
    let expected = [
        "B.Tx", "B.Ty", "B.Tz", "B.Rx", "B.Ry", "B.Rz", "1.Tz", "1.Tx", "1.Rx", "2.Rz", "2.Tx",
        "2.Rx", "2.Ry", "3.Rz", "3.Tz", "3.Tx", "3.Rx", "4.Rz", "4.Tz", "4.Rx", "5.Rz", "5.Rx",
        "6.Tx", "6.Ty", "6.Tz",
    ];
    assert_eq!(names, expected);
    assert_eq!(m.chain().joint_count(), 6);
    assert!(m.mapping().is_identity());
    // The same chain as the one built in code from Table 1 (names of link 6's joint step aside).
    let code = crate::kinematics::tests::irb2000();
    for (a, b) in m.chain().links.iter().zip(&code.links) {
        assert_eq!(
            a.joint.as_ref().map(|j| (j.kind, j.step)),
            b.joint.as_ref().map(|j| (j.kind, j.step))
        );
        let fa: Vec<_> = a.steps.iter().map(|s| (s.kind, s.identify)).collect();
        let fb: Vec<_> = b.steps.iter().map(|s| (s.kind, s.identify)).collect();
        if a.name != "0" {
            assert_eq!(fa, fb, "link {}", a.name);
        }
    }
}

/// The FANUC model against a walk of the ROS-Industrial description's joints
/// (fanuc_r2000ic_support, r2000ic165f: origins and axes of joint_1..joint_6 from its world
/// frame `base`, then tool0 at rpy (π, −π/2, 0)), at controller joints mapped by J3 → J2 + J3.
#[test]
fn fanuc_r2000ic_file_walks_like_the_ros_industrial_description() {
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3 as V};
    let m = RobotModelFile::from_toml(R2000IC, "fanuc-r2000ic-165f.toml").unwrap();
    assert_eq!(m.parameter_names().len(), 30);
    let joints: [([f64; 3], V<f64>); 6] = [
        ([0.0, 0.0, 0.0], V::z()),
        ([312.0, 0.0, 0.0], V::y()),
        ([0.0, 0.0, 1075.0], -V::y()),
        ([0.0, 0.0, 225.0], -V::x()),
        ([1280.0, 0.0, 0.0], -V::y()),
        ([215.0, 0.0, 0.0], -V::x()),
    ];
    let tool0 =
        UnitQuaternion::from_euler_angles(std::f64::consts::PI, -std::f64::consts::FRAC_PI_2, 0.0);
    let walk = |q: &[f64]| -> Isometry3<f64> {
        let mut pose = Isometry3::identity();
        for ((origin, axis), qi) in joints.iter().zip(q) {
            pose *= Isometry3::from_parts(
                Translation3::new(origin[0], origin[1], origin[2]),
                UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(*axis), *qi),
            );
        }
        pose * tool0
    };
    let controller = [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [30.0, -20.0, 15.0, 45.0, 60.0, -90.0],
        [-120.0, 50.0, -50.0, -300.0, 110.0, 250.0],
        [47.0, -30.0, 30.0, 0.0, 0.0, 0.0],
    ];
    for c in controller {
        let c: Vec<f64> = c.iter().map(|d: &f64| d.to_radians()).collect();
        let q = m.mapping().to_model(&c);
        assert!((q[2] - (c[1] + c[2])).abs() < 1e-15);
        let got = m.chain().forward(&q, &[]);
        let want = walk(&q);
        let d = (got.translation.vector - want.translation.vector).norm();
        assert!(d < 1e-9, "{c:?}: {d} mm");
        assert!(got.rotation.angle_to(&want.rotation) < 1e-12, "{c:?}");
    }
    // q = 0: the faceplate where FANUC's world frame puts it.
    let p0 = m.chain().forward(&[0.0; 6], &[]).translation.vector;
    assert!((p0 - V::new(1807.0, 0.0, 1300.0)).norm() < 1e-9, "{p0}");
}

#[test]
fn irb2000_file_check_poses() {
    let chain = irb2000().chain().clone();
    let p0 = chain.forward(&[0.0; 6], &[]);
    assert!((p0.translation.vector - Vector3::new(950.0, 0.0, 1585.0)).norm() < 1e-3);
    assert!(p0.rotation.angle() < 1e-9);
    let q: Vec<f64> = [30.0f64, -20.0, 15.0, 45.0, 60.0, -90.0]
        .iter()
        .map(|d| d.to_radians())
        .collect();
    let p = chain.forward(&q, &[]).translation.vector;
    assert!(
        (p - Vector3::new(530.7249, 377.1248, 1559.1420)).norm() < 1e-3,
        "{p}"
    );
}

#[test]
fn shipped_models_round_trip_through_to_toml() {
    for (text, name) in [
        (IRB2000, "irb2000.toml"),
        (PUMA560, "puma560.toml"),
        (SCARA, "scara.toml"),
        (R2000IC, "fanuc-r2000ic-165f.toml"),
    ] {
        let m = RobotModelFile::from_toml(text, name).unwrap();
        let written = m.to_toml();
        let back = RobotModelFile::from_toml(&written, "written.toml")
            .unwrap_or_else(|e| panic!("{e}\n{written}"));
        assert_eq!(back, m, "{name}");
    }
}

#[test]
fn with_delta_folds_values_and_round_trips() {
    let m = irb2000();
    let n = m.parameter_names().len();
    let delta: Vec<f64> = (0..n).map(|i| 0.001 * (i as f64 + 1.0)).collect();
    let q = [0.1, -0.2, 0.3, 0.4, -0.5, 0.6];
    let expected = m.chain().forward(&q, &delta);
    let calibrated = m.with_delta(&delta);
    let got = calibrated.chain().forward(&q, &[]);
    assert!((got.translation.vector - expected.translation.vector).norm() < 1e-9);
    let back = RobotModelFile::from_toml(&calibrated.to_toml(), "calibrated.toml").unwrap();
    let again = back.chain().forward(&q, &[]);
    assert!((again.translation.vector - expected.translation.vector).norm() < 1e-9);
    // δ of 2.Tx (index 10) was 0.011 mm on 710 mm.
    assert!((back.links()[3].steps[1].value - 710.011).abs() < 1e-9);
}

#[test]
fn with_identified_replaces_the_flags() {
    let m = irb2000();
    let names: Vec<String> = ["1.Rz", "2.Tx", "6.theta"].map(String::from).to_vec();
    let sub = m.with_identified(&names).unwrap();
    assert_eq!(sub.parameter_names(), names);
    let err = m.with_identified(&["2.Tq".to_string()]).unwrap_err();
    assert!(
        err.to_string().contains("no parameter named `2.Tq`"),
        "{err}"
    );
}

#[test]
fn bounds_are_converted_and_default_to_infinite() {
    let m = RobotModelFile::from_toml(PUMA560, "puma560.toml").unwrap();
    let names = m.parameter_names();
    let bounds = m.bounds();
    assert_eq!(bounds.len(), names.len());
    let at = |n: &str| bounds[names.iter().position(|x| x == n).unwrap()];
    assert_eq!(at("2.Tx"), (-2.0, 2.0));
    let (lo, hi) = at("2.Ry");
    assert!((lo + 0.5f64.to_radians()).abs() < 1e-15 && (hi - 0.5f64.to_radians()).abs() < 1e-15);
    assert_eq!(at("B.Tx"), (f64::NEG_INFINITY, f64::INFINITY));
}

#[test]
fn scara_mapping_and_prismatic_joint() {
    let m = RobotModelFile::from_toml(SCARA, "scara.toml").unwrap();
    assert_eq!(
        m.chain().joint_kinds(),
        [
            JointKind::Revolute,
            JointKind::Revolute,
            JointKind::Prismatic,
            JointKind::Revolute
        ]
    );
    let ctrl = [0.1, 0.2, -50.0, 0.3];
    let model = m.mapping().to_model(&ctrl);
    assert_eq!(model, [0.1, 0.2, 50.0, 0.3]);
    let back = m.mapping().to_controller(&model);
    assert!(back.iter().zip(ctrl).all(|(a, b)| (a - b).abs() < 1e-12));
    // The quill moves the TCP along the (downward) z axis, 1 mm per mm.
    let a = m
        .chain()
        .forward(&[0.0, 0.0, 10.0, 0.0], &[])
        .translation
        .vector;
    let b = m
        .chain()
        .forward(&[0.0, 0.0, 60.0, 0.0], &[])
        .translation
        .vector;
    assert!(((a - b).norm() - 50.0).abs() < 1e-9);
}

#[test]
fn coupling_mapping_for_a_parallelogram() {
    let text = IRB2000.to_owned()
        + "\n[mapping]\nsign = [1, 1, 1, -1, 1, 1]\noffset = [0, 0, 90, 0, 0, 0]\n\
           coupling = [[1,0,0,0,0,0],[0,1,0,0,0,0],[0,-1,1,0,0,0],[0,0,0,1,0,0],[0,0,0,0,1,0],[0,0,0,0,0,1]]\n";
    let m = RobotModelFile::from_toml(&text, "p.toml").unwrap();
    let ctrl = [0.1, 0.2, 0.5, 0.3, 0.4, 0.6];
    let q = m.mapping().to_model(&ctrl);
    let expected = [
        0.1,
        0.2,
        0.5 - 0.2 + std::f64::consts::FRAC_PI_2,
        -0.3,
        0.4,
        0.6,
    ];
    assert!(
        q.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-12),
        "{q:?}"
    );
    let back = m.mapping().to_controller(&q);
    assert!(back.iter().zip(ctrl).all(|(a, b)| (a - b).abs() < 1e-12));
    let again = RobotModelFile::from_toml(&m.to_toml(), "w.toml").unwrap();
    assert_eq!(again.mapping(), m.mapping());
}

/// Parses `text`, expects an error, and checks its position and message.
fn expect_error(text: &str, line: usize, column: usize, words: &[&str]) {
    let err =
        RobotModelFile::from_toml(text, "bad.toml").expect_err("the model should be rejected");
    let shown = err.to_string();
    assert_eq!(
        (err.file.as_str(), err.line, err.column),
        ("bad.toml", line, column),
        "{shown}"
    );
    assert!(
        shown.starts_with(&format!("bad.toml:{line}:{column}: ")),
        "{shown}"
    );
    for w in words {
        assert!(shown.contains(w), "`{shown}` does not mention `{w}`");
    }
}

const HEAD: &str = "name = \"t\"\n[[links]]\nname = \"1\"\n";

#[test]
fn error_unknown_step_kind() {
    let text = format!(
        "{HEAD}convention = \"steps\"\nsteps = [{{ kind = \"Qz\", value = 1.0 }}]\njoint = {{ kind = \"revolute\", limits = [0, 1] }}\n"
    );
    expect_error(
        &text,
        5,
        19,
        &["unknown step kind `Qz`", "Tx, Ty, Tz, Rx, Ry, Rz"],
    );
}

#[test]
fn error_duplicate_parameter_name() {
    let text = format!(
        "{HEAD}convention = \"steps\"\nsteps = [\n  {{ kind = \"Rz\", value = 0.0 }},\n  {{ kind = \"Rz\", value = 1.0 }},\n]\njoint = {{ kind = \"revolute\", limits = [0, 1] }}\n"
    );
    expect_error(&text, 7, 3, &["duplicate parameter name `1.Rz`", "name = "]);
}

#[test]
fn error_duplicate_link_name() {
    let text = format!(
        "{HEAD}convention = \"dh\"\ntheta = 0\nd = 0\nl = 0\nalpha = 0\njoint = {{ kind = \"revolute\", limits = [0, 1] }}\n[[links]]\nname = \"1\"\nconvention = \"frame\"\n"
    );
    expect_error(&text, 11, 8, &["duplicate link name `1`"]);
}

#[test]
fn error_missing_joint() {
    let text = format!("{HEAD}convention = \"frame\"\nTz = 5\n");
    expect_error(&text, 2, 1, &["no joint"]);
    // A joint on a step the link does not have.
    let text = format!(
        "{HEAD}convention = \"frame\"\njoint = {{ kind = \"revolute\", step = \"theta\", limits = [0, 1] }}\n"
    );
    expect_error(&text, 5, 37, &["no step `theta`", "Tx"]);
    // A prismatic joint where there is no Tz to add to.
    let text = format!(
        "{HEAD}convention = \"hm\"\ntheta = 0\nl = 0\nalpha = 0\nbeta = 0\njoint = {{ kind = \"prismatic\", limits = [0, 1] }}\n"
    );
    expect_error(&text, 9, 9, &["no Tz step", "prismatic"]);
}

#[test]
fn error_limits_reversed() {
    let text = format!(
        "{HEAD}convention = \"frame\"\njoint = {{ kind = \"revolute\", limits = [90, -90] }}\n"
    );
    expect_error(
        &text,
        5,
        39,
        &["joint limits reversed", "lower 90", "upper -90", "deg"],
    );
}

#[test]
fn error_unknown_key() {
    let text = format!("{HEAD}convention = \"dh\"\ntheta = 0\nd = 0\nlength = 3\n");
    expect_error(&text, 7, 1, &["unknown field `length`"]);
    // A key of another convention.
    let text = format!("{HEAD}convention = \"dh\"\ntheta = 0\nd = 0\nl = 0\nalpha = 0\nbeta = 1\n");
    expect_error(
        &text,
        9,
        8,
        &[
            "`beta` does not belong to a `dh` link",
            "theta, d, l, alpha",
        ],
    );
}

#[test]
fn error_wrong_type() {
    let text = format!("{HEAD}convention = \"dh\"\ntheta = 0\nd = \"750\"\n");
    expect_error(&text, 6, 5, &["invalid type", "string"]);
}

#[test]
fn error_missing_dh_parameter() {
    let text = format!(
        "{HEAD}convention = \"dh\"\ntheta = 0\nd = 0\nl = 0\njoint = {{ kind = \"revolute\", limits = [0, 1] }}\n"
    );
    expect_error(&text, 2, 1, &["needs `alpha` (deg)"]);
}

#[test]
fn error_unknown_convention_and_identify_label() {
    let text = format!("{HEAD}convention = \"craig\"\n");
    expect_error(&text, 4, 14, &["unknown convention `craig`", "\"dh\""]);
    let text = format!(
        "{HEAD}convention = \"dh\"\ntheta = 0\nd = 0\nl = 0\nalpha = 0\nidentify = [\"d\", \"a\"]\n"
    );
    expect_error(&text, 9, 18, &["no step `a`", "d (Tz)"]);
}

#[test]
fn error_mapping_of_wrong_size() {
    let text = format!(
        "{HEAD}convention = \"frame\"\njoint = {{ kind = \"revolute\", step = \"Rz\", limits = [0, 1] }}\n[mapping]\nsign = [1, -1]\n"
    );
    expect_error(&text, 7, 8, &["`sign` has 2 values", "1 joints"]);
}

#[test]
fn error_syntax() {
    expect_error("name = \"t\"\nlinks = [\n", 2, 10, &["unclosed array"]);
}

#[test]
fn toml_only_robots_jacobians_match_central_differences() {
    for (text, name, seed) in [(PUMA560, "puma560.toml", 31), (SCARA, "scara.toml", 32)] {
        let m = RobotModelFile::from_toml(text, name).unwrap();
        crate::kinematics::tests::check_jacobians(m.chain(), seed);
    }
}

#[test]
fn irb2000_file_jacobians_match_central_differences() {
    crate::kinematics::tests::check_jacobians(irb2000().chain(), 33);
}

#[test]
fn controller_frame_round_trips_and_is_absent_from_nominal_models() {
    assert!(irb2000().controller_frame().is_none());
    let text = format!(
        "{IRB2000}\n[controller_frame]\nposition = [2000.0, 300.5, -400.0]\nangles = [0.1, -0.2, 45.0]\n"
    );
    let m = RobotModelFile::from_toml(&text, "cal.toml").unwrap();
    let f = *m.controller_frame().unwrap();
    assert_eq!(f.position, [2000.0, 300.5, -400.0]);
    assert_eq!(f.angles, [0.1, -0.2, 45.0]);
    let back = RobotModelFile::from_toml(&m.to_toml(), "back.toml").unwrap();
    assert_eq!(back, m);
    assert!(!m.position_only());
    let marked = m.with_position_only(true);
    let back = RobotModelFile::from_toml(&marked.to_toml(), "back.toml").unwrap();
    assert!(back.position_only());
    assert_eq!(back, marked);
    // Carried through a calibration's δ.
    let zeros = vec![0.0; m.chain().error_parameter_count()];
    assert_eq!(m.with_delta(&zeros).controller_frame(), Some(&f));
    // The isometry and back.
    let iso = f.isometry();
    assert!((iso.translation.vector - Vector3::new(2000.0, 300.5, -400.0)).norm() < 1e-12);
    let again = ControllerFrame::from_isometry(&iso);
    for (a, b) in again.angles.iter().zip(f.angles) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
}

/// A `[calibrated_range]` of the IRB2000 (deg, mm).
const RANGE: &str = "\n[controller_frame]\nposition = [2000.0, 0.0, 0.0]\nangles = [0.0, 0.0, 90.0]\n\n[calibrated_range]\njoints = [[-30.0, 30.0], [-10.5, 20.0], [-5.0, 5.0], [-90.0, 90.0], [20.0, 80.0], [-45.0, 45.0]]\ntcp_min = [800.0, -300.0, 600.0]\ntcp_max = [1400.0, 300.0, 1200.0]\n";

#[test]
fn calibrated_range_round_trips_and_flags_what_lies_outside() {
    assert!(irb2000().calibrated_range().is_none());
    let m = RobotModelFile::from_toml(&format!("{IRB2000}{RANGE}"), "cal.toml").unwrap();
    let range = m.calibrated_range().unwrap().clone();
    assert_eq!(range.joints[1], [-10.5, 20.0]);
    assert_eq!(range.tcp_max, [1400.0, 300.0, 1200.0]);
    let back = RobotModelFile::from_toml(&m.to_toml(), "back.toml").unwrap();
    assert_eq!(back, m);
    let zeros = vec![0.0; m.chain().error_parameter_count()];
    assert_eq!(m.with_delta(&zeros).calibrated_range(), Some(&range));
    assert!(m.with_calibrated_range(None).calibrated_range().is_none());

    // Joints in rad; the TCP in the measuring frame, where the controller frame is 2 m along
    // x, turned 90° about z: controller (1000, 0, 900) is measuring (2000, 1000, 900).
    let inside = [0.0, 0.0, 0.0, 0.0, 0.5, 0.0];
    let tcp = Point3::new(2000.0, 1000.0, 900.0);
    assert!(
        m.outside_calibrated_range(Some(&inside), Some(&tcp))
            .is_empty()
    );
    // An end of a range is inside.
    let edge = [0.0, 20f64.to_radians(), 0.0, 0.0, 0.5, 0.0];
    assert!(m.outside_calibrated_range(Some(&edge), None).is_empty());
    let outside = [0.0, 25f64.to_radians(), 0.0, 0.0, 0.2, 0.0];
    let far = Point3::new(2000.0 + 350.0, 1000.0, 1300.0);
    let found = m.outside_calibrated_range(Some(&outside), Some(&far));
    let text = describe_excesses(&found);
    assert_eq!(
        text,
        "model joint 2 = 25.000 deg outside [-10.500, 20.000]; \
         model joint 5 = 11.459 deg outside [20.000, 80.000]; \
         TCP y = -350.0 mm outside [-300.0, 300.0]; TCP z = 1300.0 mm outside [600.0, 1200.0]"
    );
    // A nominal model records no range: nothing is flagged.
    assert!(
        irb2000()
            .outside_calibrated_range(Some(&outside), Some(&far))
            .is_empty()
    );

    // The range of a set of points: joints in rad, TCP in mm.
    let of = CalibratedRange::of(
        &m.chain().joint_kinds(),
        [&inside[..], &outside[..]],
        [Point3::new(1.0, 5.0, -2.0), Point3::new(3.0, -1.0, 4.0)],
    )
    .unwrap();
    // Ends rounded outwards to 1e-6, a degree round trip's residue taken as none.
    assert_eq!(of.joints[1], [0.0, 25.0]);
    assert_eq!(of.joints[4], [11.459155, 28.64789]);
    assert_eq!(
        (of.tcp_min, of.tcp_max),
        ([1.0, -1.0, -2.0], [3.0, 5.0, 4.0])
    );
    assert!(CalibratedRange::of(&[], std::iter::empty(), std::iter::empty()).is_none());
}

#[test]
fn calibrated_range_errors_are_positioned() {
    let line = IRB2000.lines().count() + 7;
    let with = |from: &str, to: &str| format!("{IRB2000}{}", RANGE.replace(from, to));
    expect_error(
        &with("[-5.0, 5.0], ", ""),
        line,
        10,
        &["calibrated_range `joints` has 5 ranges, the model 6 joints"],
    );
    expect_error(
        &with("[-10.5, 20.0]", "[20.0, -10.5]"),
        line,
        26,
        &["joints` of joint 2", "lowest ≤ highest", "[20.0, -10.5]"],
    );
    expect_error(
        &with(
            "tcp_min = [800.0, -300.0, 600.0]",
            "tcp_min = [800.0, -300.0]",
        ),
        line + 1,
        11,
        &["`tcp_min` must be three finite numbers"],
    );
    expect_error(
        &with("tcp_max = [1400.0, 300.0", "tcp_max = [1400.0, -400.0"),
        line + 2,
        11,
        &["`tcp_max` y = -400 is below `tcp_min` y = -300"],
    );
    expect_error(
        &with("tcp_max", "tcp_top"),
        line + 2,
        1,
        &["unknown field `tcp_top`"],
    );
}

#[test]
fn controller_frame_of_the_wrong_size_is_positioned() {
    let text =
        format!("{IRB2000}\n[controller_frame]\nposition = [1.0, 2.0]\nangles = [0, 0, 0]\n");
    let err = RobotModelFile::from_toml(&text, "cal.toml")
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("cal.toml:"), "{err}");
    assert!(
        err.contains("controller_frame `position` must be three finite numbers"),
        "{err}"
    );
    let text = format!("{IRB2000}\n[controller_frame]\nposition = [1.0, 2.0, 3.0]\n");
    let err = RobotModelFile::from_toml(&text, "cal.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("angles"), "{err}");
}

#[test]
fn huge_or_non_finite_numbers_are_refused_with_their_line() {
    let err = |text: &str| {
        RobotModelFile::from_toml(text, "irb2000.toml")
            .unwrap_err()
            .to_string()
    };
    let e = err(&IRB2000.replacen("d = 750.0", "d = 1e300", 1));
    assert!(
        e.contains("irb2000.toml:") && e.contains("1e300") && e.contains("100000"),
        "{e}"
    );
    let e = err(&IRB2000.replacen("d = 750.0", "d = nan", 1));
    assert!(e.contains("NaN") && e.contains("finite"), "{e}");
    let e = err(&SCARA.replace("sign = [1, 1, -1, 1]", "offset = [0, nan, 0, 0]"));
    assert!(e.contains("mapping `offset`") && e.contains("NaN"), "{e}");
    let e = err(&SCARA.replace("limits = [-130.0, 130.0]", "limits = [-inf, 130.0]"));
    assert!(e.contains("joint limits") && e.contains("finite"), "{e}");
}

#[test]
fn non_finite_jacobian_is_read_as_nothing_identifiable() {
    use crate::kinematics::identifiability::{analyze, minimal_set};
    let mut j = nalgebra::DMatrix::from_element(6, 2, 1.0);
    j[(0, 0)] = f64::NAN;
    j[(1, 1)] = f64::INFINITY;
    let names = vec!["a".to_string(), "b".to_string()];
    let report = analyze(&j, &names);
    assert_eq!(report.rank, 0);
    assert_eq!(minimal_set(&j, &names).0, Vec::<usize>::new());
}

#[test]
fn priors_per_step_per_link_and_by_kind_round_trip() {
    let text = "name = \"p\"\n[priors]\nlength = 0.5\nangle = 0.1\n\
        [[links]]\nname = \"B\"\nconvention = \"frame\"\nidentify = [\"Tx\", \"Rz\"]\n\
        [[links]]\nname = \"1\"\nconvention = \"dh\"\ntheta = 0.0\nd = 100.0\nl = 10.0\nalpha = 0.0\n\
        identify = [\"d\", \"l\", \"alpha\"]\npriors = { d = 2.0 }\njoint = { kind = \"revolute\", limits = [-90, 90] }\n\
        [[links]]\nname = \"T\"\nconvention = \"steps\"\n\
        steps = [{ kind = \"Tz\", value = 50.0, identify = true, prior = 3.0 }, { kind = \"Rx\", value = 0.0, identify = true }]\n";
    let m = RobotModelFile::from_toml(text, "p.toml").unwrap();
    let p = m.prior_sigmas();
    // B.Tx, B.Rz (base: no default), 1.d (own), 1.l (length default), 1.alpha (angle
    // default, rad), T.Tz (own), T.Rx (angle default).
    assert_eq!(p.len(), 7);
    assert_eq!((p[0], p[1]), (None, None));
    assert_eq!((p[2], p[3], p[5]), (Some(2.0), Some(0.5), Some(3.0)));
    assert!((p[4].unwrap() - 0.1f64.to_radians()).abs() < 1e-15);
    assert!((p[6].unwrap() - 0.1f64.to_radians()).abs() < 1e-15);
    let again = RobotModelFile::from_toml(&m.to_toml(), "w.toml").unwrap();
    assert_eq!(again.prior_sigmas(), p);
    assert_eq!(again.prior_defaults(), m.prior_defaults());
}

#[test]
fn error_prior_not_positive() {
    let text = format!(
        "{HEAD}convention = \"steps\"\nsteps = [{{ kind = \"Rz\", value = 0.0, identify = true, prior = -1.0 }}]\njoint = {{ kind = \"revolute\", limits = [0, 1] }}\n"
    );
    let err = RobotModelFile::from_toml(&text, "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("bad.toml:5:") && err.contains("prior σ is -1") && err.contains("deg"),
        "{err}"
    );
    let text = "name = \"t\"\n[priors]\nlength = 0.0\n[[links]]\nname = \"1\"\nconvention = \"steps\"\nsteps = [{ kind = \"Rz\", value = 0.0 }]\njoint = { kind = \"revolute\", limits = [0, 1] }\n";
    let err = RobotModelFile::from_toml(text, "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("bad.toml:3:") && err.contains("mm"),
        "{err}"
    );
}

#[test]
fn masses_payload_and_compliance_round_trip_and_predict_the_same() {
    let text = IRB2000
        .replacen(
            "name = \"ABB IRB2000\"",
            "name = \"ABB IRB2000\"\ngravity = [0.1, 0.0, -9.8]",
            1,
        )
        .replacen(
            "\n[[links]]",
            "\n[payload]\nkg = 20.0\ncom = [0.0, 5.0, 40.0]\n[priors]\ncompliance = 1e-6\n[[links]]",
            1,
        );
    let m = RobotModelFile::from_toml(&text, "irb2000.toml").unwrap();
    assert_eq!(m.compliance_names(), ["2.c", "3.c"]);
    let m = m.with_compliance(&["2".into(), "3".into()], None).unwrap();
    let names = m.parameter_names();
    assert_eq!(&names[25..], ["2.c", "3.c"]);
    assert_eq!(m.prior_sigmas()[25..], [Some(1e-6), Some(1e-6)]);
    assert_eq!(m.bounds().len(), 27);
    let mut delta = vec![0.0; 27];
    delta[10] = 0.4; // 2.Tx (mm)
    delta[25] = 4e-7;
    delta[26] = 2.5e-7;
    let calibrated = m.with_delta(&delta);
    let text = calibrated.to_toml();
    assert!(
        text.contains("mass = { kg = 40.0, com = [0.0, 0.0, 0.0] }"),
        "{text}"
    );
    assert!(
        text.contains("compliance = { value = 4e-7, identify = true }"),
        "{text}"
    );
    let again = RobotModelFile::from_toml(&text, "calibrated.toml").unwrap();
    assert_eq!(again, calibrated);
    assert_eq!(again.payload().unwrap().com, [0.0, 5.0, 40.0]);
    assert_eq!(again.gravity(), [0.1, 0.0, -9.8]);
    let q = [0.3, -0.4, 0.5, 0.2, -0.7, 1.0];
    let a = again.chain().position(&q, &[]);
    let b = m.chain().position(&q, &delta);
    let rigid = m
        .without_compliance_identified()
        .chain()
        .position(&q, &delta[..25]);
    assert!((a - b).norm() < 1e-9, "{a} vs {b}");
    // The compliance is in the prediction: the loaded arm sags by more than 0.1 mm here.
    assert!((a - rigid).norm() > 0.1, "{}", (a - rigid).norm());
    // Geometric-only refits keep the compliance's value and drop its parameter.
    assert_eq!(
        again
            .without_compliance_identified()
            .parameter_names()
            .len(),
        25
    );
}

#[test]
fn compliance_on_a_link_without_a_revolute_joint_is_refused() {
    let err = irb2000()
        .with_compliance(&["B".into()], Some(1e-6))
        .unwrap_err();
    assert!(
        err.to_string().contains("link `B` has no revolute joint"),
        "{err}"
    );
    let err = irb2000()
        .with_compliance(&["9".into()], Some(1e-6))
        .unwrap_err();
    assert!(err.to_string().contains("no link named `9`"), "{err}");
}

#[test]
fn error_bad_mass_entries() {
    let joint = "joint = { kind = \"revolute\", limits = [0, 1] }";
    let link =
        format!("{HEAD}convention = \"dh\"\ntheta = 0.0\nd = 0.0\nl = 0.0\nalpha = 0.0\n{joint}\n");
    expect_error(
        &format!("{link}mass = {{ kg = -3.0 }}\n"),
        10,
        15,
        &["link `1` mass `kg`", "-3.0", "expected a finite mass", "kg"],
    );
    expect_error(
        &format!("{link}mass = {{ kg = 3.0, com = [1.0, 2.0] }}\n"),
        10,
        26,
        &["link `1` mass `com`", "three finite numbers", "mm"],
    );
    expect_error(
        &format!("{link}mass = {{ kg = 3.0, centre = [1.0, 2.0, 3.0] }}\n"),
        10,
        20,
        &["unknown field `centre`", "kg", "com"],
    );
    expect_error(
        &format!("{link}mass = {{ com = [1.0, 2.0, 3.0] }}\n"),
        10,
        8,
        &["missing field `kg`"],
    );
    expect_error(
        &format!("{link}compliance = {{ value = 1e3 }}\n"),
        10,
        24,
        &["compliance `value`", "rad/(N·m)"],
    );
    expect_error(
        &format!("{link}compliance = {{ value = 0.0, prior = -1.0 }}\n"),
        10,
        37,
        &["prior σ", "rad/(N·m)"],
    );
    expect_error(
        &format!(
            "{HEAD}convention = \"frame\"\ncompliance = {{ value = 0.0 }}\n[[links]]\nname = \"2\"\nconvention = \"dh\"\ntheta = 0.0\nd = 0.0\nl = 0.0\nalpha = 0.0\n{joint}\n"
        ),
        5,
        14,
        &["link `1` compliance", "revolute joint"],
    );
    expect_error(
        &format!("gravity = [0.0, -9.81]\n{link}"),
        1,
        11,
        &["`gravity`", "three finite numbers", "m/s²"],
    );
    expect_error(
        &format!("{link}[payload]\nkg = \"heavy\"\n"),
        11,
        6,
        &["invalid type", "expected f64"],
    );
}

/// The IRB2000 with a `representatives` line inserted after its name.
fn irb2000_preferring(list: &str) -> String {
    IRB2000.replacen(
        "name = \"ABB IRB2000\"\n",
        &format!("name = \"ABB IRB2000\"\nrepresentatives = {list}\n"),
        1,
    )
}

#[test]
fn representatives_order_the_parameters_and_round_trip() {
    let m = irb2000();
    let names = m.parameter_names();
    let named =
        |order: Vec<usize>| -> Vec<String> { order.iter().map(|&i| names[i].clone()).collect() };
    // Default: tool point, joint offsets, link parameters, base.
    let default = named(m.representative_order());
    assert_eq!(&default[..3], ["6.Tx", "6.Ty", "6.Tz"]);
    assert_eq!(&default[3..7], ["2.Rz", "3.Rz", "4.Rz", "5.Rz"]);
    assert_eq!(
        &default[19..],
        ["B.Tx", "B.Ty", "B.Tz", "B.Rx", "B.Ry", "B.Rz"]
    );
    assert_eq!(default.len(), names.len());
    // Stated: the listed first, a `<link>.*` entry in chain order, the rest as by default.
    let text = irb2000_preferring("[\"B.*\", \"1.Tz\"]");
    let stated = RobotModelFile::from_toml(&text, "p.toml").unwrap();
    let order = named(stated.representative_order());
    assert_eq!(
        &order[..8],
        [
            "B.Tx", "B.Ty", "B.Tz", "B.Rx", "B.Ry", "B.Rz", "1.Tz", "6.Tx"
        ]
    );
    assert_eq!(order.len(), names.len());
    let again = RobotModelFile::from_toml(&stated.to_toml(), "w.toml").unwrap();
    assert_eq!(again.representatives(), ["B.*", "1.Tz"]);
    assert_eq!(again.representative_order(), stated.representative_order());
}

#[test]
fn error_representatives_unknown_or_twice() {
    expect_error(
        &irb2000_preferring("[\"6.Tx\", \"7.*\"]"),
        19,
        28,
        &["representatives", "`7.*`", "<link>.*"],
    );
    expect_error(
        &irb2000_preferring("[\"6.Tq\"]"),
        19,
        20,
        &["representatives", "`6.Tq`", "6.Tz"],
    );
    expect_error(
        &irb2000_preferring("[\"6.Tx\", \"6.Tx\"]"),
        19,
        28,
        &["listed twice"],
    );
}
