//! Cost of synthetic data and of one virtual-cell acquisition step.
//!
//! `cargo bench -p robcal-virtual-cell --bench synthetic`

use criterion::{Criterion, criterion_group, criterion_main};
use robcal_sdk::{MeasurementDevice, RobotController};
use robcal_virtual_cell::synthetic::{Scenario, random_joints};
use robcal_virtual_cell::{ControllerSettings, SimulatedRobot, VirtualArm, VirtualController};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let robot = SimulatedRobot::from_settings(&ControllerSettings::default()).unwrap();
    let scenario = Scenario::from_robot(&robot);
    let joints = random_joints(robot.nominal().chain(), 1000, 1);
    c.bench_function("synthetic rows, 1000 IRB2000 poses", |b| {
        b.iter(|| black_box(scenario.generate(black_box(&joints)).unwrap()))
    });

    let mut controller = VirtualController::from_settings("cell = \"bench\"").unwrap();
    let mut arm = VirtualArm::from_settings("cell = \"bench\"").unwrap();
    let mut i = 0;
    c.bench_function("virtual cell: move, joints, tcp, measure", |b| {
        b.iter(|| {
            i = (i + 1) % joints.len();
            controller.move_joints(&joints[i]).unwrap();
            black_box(controller.joints().unwrap());
            black_box(controller.tcp().unwrap());
            black_box(arm.measure().unwrap())
        })
    });
}

criterion_group!(group, benches);
criterion_main!(group);
