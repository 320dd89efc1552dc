//! The virtual cell is calibratable: a plain Gauss–Newton identification on its data brings
//! the mean position error from the paper's ~1.5 mm to ≤ 0.3 mm, i.e. the non-geometric
//! effects and the noise are small enough for the calibration job to reach the paper's result.

use nalgebra::{DMatrix, DVector, Point3};
use robcal_sdk::kinematics::identifiability::minimal_set;
use robcal_sdk::kinematics::registration::{kabsch, mean_distance};
use robcal_sdk::kinematics::{Chain, intrinsic_xyz_from_rotation};
use robcal_sdk::{MeasurementDevice, RobotController};
use robcal_virtual_cell::joint_sets::{CubeLayout, cube_joints, random_joints};
use robcal_virtual_cell::{VirtualArm, VirtualController};

fn acquire(
    ctrl: &mut VirtualController,
    arm: &mut VirtualArm,
    joints: &[Vec<f64>],
) -> (Vec<Vec<f64>>, Vec<Point3<f64>>) {
    let mapping = ctrl.cell().with(|c| c.mapping().clone()).unwrap();
    joints
        .iter()
        .map(|q| {
            ctrl.move_joints(&mapping.to_controller(q)).unwrap();
            let reported = mapping.to_model(&ctrl.joints().unwrap());
            (reported, arm.measure().unwrap().position)
        })
        .unzip()
}

fn mean_error(chain: &Chain, delta: &[f64], q: &[Vec<f64>], m: &[Point3<f64>]) -> f64 {
    q.iter()
        .zip(m)
        .map(|(q, m)| (chain.forward(q, delta).translation.vector - m.coords).norm())
        .sum::<f64>()
        / q.len() as f64
}

#[test]
fn gauss_newton_on_virtual_cell_data_reaches_the_papers_accuracy() {
    let mut ctrl = VirtualController::from_settings("cell = \"calibration\"").unwrap();
    let mut arm = VirtualArm::from_settings("cell = \"calibration\"").unwrap();
    let model = ctrl.cell().with(|c| c.robot().nominal().clone()).unwrap();
    let chain = model.chain().clone();
    let names: Vec<String> = chain
        .error_parameters()
        .into_iter()
        .map(|p| p.name)
        .collect();

    // Calibrate on poses spread over the middle of the joint ranges, validate on the cube.
    let limits = chain.joint_limits();
    let calibration: Vec<Vec<f64>> = random_joints(&chain, 80, 11)
        .into_iter()
        .map(|q| {
            q.iter()
                .zip(&limits)
                .map(|(v, (lo, hi))| 0.5 * (lo + hi) + 0.5 * (v - 0.5 * (lo + hi)))
                .collect()
        })
        .collect();
    let centre: Vec<f64> = [0.0f64, 20.0, 20.0, 0.0, 50.0, 0.0]
        .iter()
        .map(|d| d.to_radians())
        .collect();
    let validation = cube_joints(&chain, &centre, 600.0, CubeLayout::Grid27).unwrap();
    let (q_cal, m_cal) = acquire(&mut ctrl, &mut arm, &calibration);
    let (q_val, m_val) = acquire(&mut ctrl, &mut arm, &validation);

    // Seed the base link from a rigid registration: B = Tx·Ty·Tz·Rx·Ry·Rz.
    let nominal: Vec<Point3<f64>> = q_cal
        .iter()
        .map(|q| Point3::from(chain.forward(q, &[]).translation.vector))
        .collect();
    let base = kabsch(&nominal, &m_cal).unwrap();
    let [a, b, c] = intrinsic_xyz_from_rotation(&base.rotation);
    let t = base.translation.vector;
    let mut delta = vec![0.0; names.len()];
    for (name, value) in [
        ("B.Tx", t.x),
        ("B.Ty", t.y),
        ("B.Tz", t.z),
        ("B.Rx", a),
        ("B.Ry", b),
        ("B.Rz", c),
    ] {
        delta[names.iter().position(|n| n == name).unwrap()] = value;
    }

    let val_nominal: Vec<Point3<f64>> = q_val
        .iter()
        .map(|q| Point3::from(chain.forward(q, &[]).translation.vector))
        .collect();
    let before = mean_distance(&kabsch(&val_nominal, &m_val).unwrap(), &val_nominal, &m_val);

    // Position Jacobian stacked over the calibration poses.
    let stack = |delta: &[f64]| {
        let mut j = DMatrix::zeros(3 * q_cal.len(), names.len());
        let mut r = DVector::zeros(3 * q_cal.len());
        for (i, (q, m)) in q_cal.iter().zip(&m_cal).enumerate() {
            let (pose, jac) = chain.parameter_jacobian(q, delta);
            let e = m.coords - pose.translation.vector;
            for row in 0..3 {
                r[3 * i + row] = e[row];
                for col in 0..names.len() {
                    j[(3 * i + row, col)] = jac[(row, col)];
                }
            }
        }
        (j, r)
    };
    let (kept, dropped) = minimal_set(&stack(&delta).0, &names);
    println!("dropped as unidentifiable: {dropped:?}");
    for _ in 0..10 {
        let (j, r) = stack(&delta);
        let step = j
            .select_columns(&kept)
            .svd(true, true)
            .solve(&r, 1e-12)
            .unwrap();
        for (k, &col) in kept.iter().enumerate() {
            delta[col] += step[k];
        }
    }
    let fitted = mean_error(&chain, &delta, &q_cal, &m_cal);
    let after = mean_error(&chain, &delta, &q_val, &m_val);
    println!(
        "validation cube: {before:.3} mm nominal (base fitted) → {after:.3} mm calibrated \
         (calibration poses {fitted:.3} mm)"
    );
    assert!(before >= 1.4, "nominal error {before} mm");
    assert!(after <= 0.3, "calibrated error {after} mm");
}
