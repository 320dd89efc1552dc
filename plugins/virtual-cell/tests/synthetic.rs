//! Synthetic measurements, joint sets and the rigid fit, without a cell.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use robcal_sdk::Error;
use robcal_sdk::kinematics::registration::{kabsch, mean_distance};
use robcal_sdk::kinematics::{Chain, JointKind};
use robcal_virtual_cell::synthetic::{
    ControllerTcp, CubeLayout, Scenario, cube_joints, cube_points, random_joints, to_csv,
};
use robcal_virtual_cell::{ControllerSettings, ErrorSigma, SimulatedRobot, draw_errors};

fn chain() -> Chain {
    ControllerSettings::default()
        .robot_model()
        .unwrap()
        .chain()
        .clone()
}

fn scenario(seed: u64) -> Scenario {
    let base = ControllerSettings::default().base.isometry();
    let mut s = Scenario::with_random_errors(
        chain(),
        ErrorSigma {
            length: 0.5,
            angle: 0.25f64.to_radians(),
        },
        3,
        base,
    );
    s.seed = seed;
    s
}

#[test]
fn rows_are_reproducible_and_seeded() {
    let joints = random_joints(&chain(), 50, 1);
    let a = scenario(7).generate(&joints).unwrap();
    assert_eq!(a, scenario(7).generate(&joints).unwrap());
    assert_ne!(a, scenario(8).generate(&joints).unwrap());
    assert_eq!(a.len(), 50);
    assert!(a.iter().zip(&joints).all(|(r, q)| &r.q == q));
}

#[test]
fn noise_matches_sigma_and_the_truth_matches_the_simulated_robot() {
    let joints = random_joints(&chain(), 4000, 2);
    let s = scenario(1);
    let rows = s.generate(&joints).unwrap();
    // The exact truth, computed through SimulatedRobot (rigid) rather than the scenario.
    let robot = SimulatedRobot::new(
        ControllerSettings::default().robot_model().unwrap(),
        s.delta.clone(),
        s.base,
        robcal_virtual_cell::GravityCompliance::rigid(),
    )
    .unwrap();
    let mut sum_sq = Vector3::zeros();
    let mut sum = Vector3::zeros();
    for row in &rows {
        let e = row.measured.coords - robot.true_tcp(&row.q).translation.vector;
        sum += e;
        sum_sq += e.component_mul(&e);
    }
    let n = rows.len() as f64;
    for axis in 0..3 {
        let mean = sum[axis] / n;
        let sd = (sum_sq[axis] / n - mean * mean).sqrt();
        assert!(
            mean.abs() < 4.0 * s.noise_sigma / n.sqrt(),
            "axis {axis}: bias {mean}"
        );
        assert!(
            (sd / s.noise_sigma - 1.0).abs() < 0.05,
            "axis {axis}: σ {sd}"
        );
    }
    // Without noise the rows are the truth itself.
    let mut exact = s.clone();
    exact.noise_sigma = 0.0;
    for row in exact.generate(&joints[..20]).unwrap() {
        let truth = robot.true_tcp(&row.q).translation.vector;
        assert!((row.measured.coords - truth).norm() < 1e-9);
    }
}

#[test]
fn controller_tcp_and_orientation_are_optional_columns() {
    let joints = random_joints(&chain(), 30, 4);
    let mut s = scenario(2);
    let controller = ControllerSettings::default().robot_model().unwrap();
    s.controller = Some(ControllerTcp {
        chain: controller.chain().clone(),
        resolution: 0.125,
    });
    s.orientation_sigma = Some(1e-4);
    let rows = s.generate(&joints).unwrap();
    let truth = s.chain.with_delta(&s.delta);
    for row in &rows {
        let tcp = row.controller_tcp.unwrap();
        let exact = controller.chain().forward(&row.q, &[]).translation.vector;
        assert!((tcp.coords - exact).amax() <= 0.0625 + 1e-9);
        assert!(
            tcp.iter()
                .all(|c| ((c / 0.125) - (c / 0.125).round()).abs() < 1e-9)
        );
        let r = row.orientation.unwrap();
        let angle = r.angle_to(&(s.base * truth.forward(&row.q, &[])).rotation);
        assert!(angle > 0.0 && angle < 1e-3, "orientation noise {angle} rad");
    }
    let kinds = chain().joint_kinds();
    let csv = to_csv(&rows, &kinds).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "q1,q2,q3,q4,q5,q6,x,y,z,tcp_x,tcp_y,tcp_z,rx,ry,rz"
    );
    let first: Vec<f64> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(first.len(), 15);
    assert!(
        (first[0] - rows[0].q[0].to_degrees()).abs() < 1e-9,
        "joints in degrees"
    );
    assert_eq!(first[6], rows[0].measured.x);
    assert_eq!(csv.lines().count(), 31);
    assert!(kinds.iter().all(|k| *k == JointKind::Revolute));
}

#[test]
fn wrong_input_is_an_error_not_a_panic() {
    let err = scenario(0).generate(&[vec![0.0; 5]]).unwrap_err();
    assert!(
        matches!(err, Error::Invalid(_)) && err.to_string().contains("row 1"),
        "{err}"
    );
    let mut s = scenario(0);
    s.delta.pop();
    assert!(s.generate(&[vec![0.0; 6]]).is_err());
}

#[test]
fn cubes_have_the_papers_layouts() {
    let c = Point3::new(1000.0, 0.0, 1000.0);
    let grid = cube_points(&c, 600.0, CubeLayout::Grid27);
    assert_eq!(grid.len(), 27);
    let centroid: Vector3<f64> = grid.iter().map(|p| p.coords).sum::<Vector3<f64>>() / 27.0;
    assert!((centroid - c.coords).norm() < 1e-9);
    let corners = grid
        .iter()
        .filter(|p| ((*p - c).norm() - 300.0 * 3f64.sqrt()).abs() < 1e-9);
    assert_eq!(corners.count(), 8);
    let edges = cube_points(&c, 600.0, CubeLayout::EdgeMidpoints12);
    assert_eq!(edges.len(), 12);
    assert!(
        edges
            .iter()
            .all(|p| ((p - c).norm() - 300.0 * 2f64.sqrt()).abs() < 1e-9)
    );
}

#[test]
fn cube_joints_put_the_nominal_tcp_on_the_cube() {
    let chain = chain();
    let centre: Vec<f64> = [0.0f64, 20.0, 20.0, 0.0, 50.0, 0.0]
        .iter()
        .map(|d| d.to_radians())
        .collect();
    let joints = cube_joints(&chain, &centre, 400.0, CubeLayout::Grid27).unwrap();
    let c = chain.forward(&centre, &[]);
    let points = cube_points(
        &Point3::from(c.translation.vector),
        400.0,
        CubeLayout::Grid27,
    );
    let limits = chain.joint_limits();
    for (q, p) in joints.iter().zip(&points) {
        let pose = chain.forward(q, &[]);
        assert!((pose.translation.vector - p.coords).norm() < 1e-3);
        assert!(pose.rotation.angle_to(&c.rotation) < 1e-6);
        assert!(
            q.iter()
                .zip(&limits)
                .all(|(v, (lo, hi))| lo <= v && v <= hi)
        );
    }
    let err = cube_joints(&chain, &centre, 20_000.0, CubeLayout::EdgeMidpoints12).unwrap_err();
    assert!(err.to_string().contains("no joint solution"), "{err}");
}

#[test]
fn random_joints_stay_within_limits() {
    let chain = chain();
    let a = random_joints(&chain, 500, 9);
    assert_eq!(a, random_joints(&chain, 500, 9));
    let limits = chain.joint_limits();
    for q in &a {
        assert!(
            q.iter()
                .zip(&limits)
                .all(|(v, (lo, hi))| lo <= v && v <= hi)
        );
    }
    // They spread over the range, not a corner of it.
    let spread = a.iter().map(|q| q[0]).fold(f64::MIN, f64::max)
        - a.iter().map(|q| q[0]).fold(f64::MAX, f64::min);
    assert!(spread > 0.9 * (limits[0].1 - limits[0].0));
}

#[test]
fn true_errors_follow_their_sigmas_and_spare_the_base() {
    let chain = chain();
    let parameters = chain.error_parameters();
    let sigma = ErrorSigma {
        length: 0.5,
        angle: 0.001,
    };
    let (mut lengths, mut angles) = (Vec::new(), Vec::new());
    for seed in 0..400 {
        let delta = draw_errors(&chain, sigma, seed);
        for (p, d) in parameters.iter().zip(&delta) {
            if p.link == 0 {
                assert_eq!(*d, 0.0, "{} is a base parameter", p.name);
            } else if p.kind.is_rotation() {
                angles.push(*d);
            } else {
                lengths.push(*d);
            }
        }
    }
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    assert!(
        (rms(&lengths) / 0.5 - 1.0).abs() < 0.08,
        "length σ {}",
        rms(&lengths)
    );
    assert!(
        (rms(&angles) / 0.001 - 1.0).abs() < 0.08,
        "angle σ {}",
        rms(&angles)
    );
}

#[test]
fn kabsch_recovers_a_rigid_transform() {
    let t = Isometry3::from_parts(
        Translation3::new(2000.0, -300.0, 40.0),
        UnitQuaternion::from_euler_angles(0.1, -0.2, 2.3),
    );
    let from: Vec<Point3<f64>> = (0..20)
        .map(|i| {
            let x = i as f64;
            Point3::new(100.0 * x.sin(), 50.0 * x.cos() + x, 10.0 * x)
        })
        .collect();
    let to: Vec<Point3<f64>> = from.iter().map(|p| t * p).collect();
    let fit = kabsch(&from, &to).unwrap();
    assert!((fit.translation.vector - t.translation.vector).norm() < 1e-8);
    assert!(fit.rotation.angle_to(&t.rotation) < 1e-10);
    assert!(mean_distance(&fit, &from, &to) < 1e-8);
    let line: Vec<Point3<f64>> = (0..5).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect();
    assert!(matches!(kabsch(&line, &line), Err(Error::Numerical(_))));
    assert!(matches!(
        kabsch(&from[..3], &to[..4]),
        Err(Error::Invalid(_))
    ));
}
