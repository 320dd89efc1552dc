//! The real ARAP and ROMER client plugins against the virtual cell, over pseudo-terminals.
//! (The serial simulators are always built; `cargo test -p robcal-virtual-cell --test serial`.)

use robcal_irb2000_link::arap::ArapController;
use robcal_romer_link::RomerArm;
use robcal_sdk::testing::InProcess;
use robcal_sdk::{MeasurementDevice, Result, RobotController, Simulator};
use robcal_virtual_cell::{ArmSettings, CellHandle, RobcalPlugin, VirtualArm};

/// Fast link timing for tests, the same on both ends (the client's table).
const FAST_LINK: &str = "[link]\nchar_timeout_ms = 30\nack_timeout_ms = 100\nretries = 6\n";
/// The same timing in a simulator's settings.
const FAST_SERVER_LINK: &str =
    "[server.link]\nchar_timeout_ms = 30\nack_timeout_ms = 100\nretries = 6\n";

/// Simulator `name` of the plugin, through its ABI entry points as the host creates it.
fn simulator(name: &str, settings: &str) -> Result<Box<dyn Simulator>> {
    InProcess::<RobcalPlugin>::new()?.create::<dyn Simulator>(name, settings)
}

/// The ARAP and ROMER simulators serving cell `cell`.
struct Simulators {
    arap: Box<dyn Simulator>,
    romer: Box<dyn Simulator>,
}

impl Simulators {
    fn arap_path(&self) -> String {
        self.arap.endpoint().unwrap()
    }

    fn romer_path(&self) -> String {
        self.romer.endpoint().unwrap()
    }

    fn stop(mut self) -> Result<()> {
        self.arap.stop()?;
        self.romer.stop()
    }
}

fn deg(v: &[f64]) -> Vec<f64> {
    v.iter().map(|d| d.to_radians()).collect()
}

fn start(name: &str) -> Simulators {
    let cell = format!("[settings]\ncell = \"{name}\"\n");
    Simulators {
        arap: simulator("arap", &format!("{cell}{FAST_SERVER_LINK}")).unwrap(),
        romer: simulator("romer", &cell).unwrap(),
    }
}

fn arap_client(path: &str) -> ArapController {
    // The client's own limits are wider than the robot's, so the controller has to refuse.
    let settings = format!(
        "joint_limits = [[-179, 179], [-170, 170], [-170, 170], [-200, 200], [-170, 170], [-300, 300]]\n\
         request_retries = 2\nreply_timeout_ms = 1000\nmove_timeout_ms = 3000\n\
         [port]\npath = \"{path}\"\n{FAST_LINK}"
    );
    ArapController::from_settings(&settings).unwrap()
}

#[test]
fn the_arap_client_drives_the_virtual_controller() {
    let sim = start("serial-arap");
    let cell = CellHandle::attach("serial-arap", "test").unwrap();
    let mut client = arap_client(&sim.arap_path());
    let target = deg(&[12.3456, 20.0, 15.0, -30.0, 50.0, 10.0]);
    client.move_joints(&target).unwrap();
    let joints = client.joints().unwrap();
    let reported = cell.with(|c| c.reported_joints()).unwrap();
    for (a, b) in joints.iter().zip(&reported) {
        // ARAP carries 0.001° per bit, the encoder resolution: nothing is lost.
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
    let tcp = client.tcp().unwrap();
    let want = cell.with(|c| c.controller_tcp()).unwrap();
    assert!((tcp.translation.vector - want.translation.vector).amax() <= 0.0625 + 1e-9);

    // The robot's joint 3 stops at 65°: the controller refuses, by name.
    let err = client
        .move_joints(&deg(&[0.0, 0.0, 100.0, 0.0, 0.0, 0.0]))
        .unwrap_err()
        .to_string();
    assert!(err.contains("joint-limit"), "{err}");
    assert_eq!(
        client.status().unwrap().errors,
        vec!["joint-limit".to_string()]
    );
    let err = client
        .move_linear(&(nalgebra::Translation3::new(9000.0, 0.0, 0.0) * tcp))
        .unwrap_err()
        .to_string();
    assert!(err.contains("unreachable"), "{err}");

    let goal = nalgebra::Translation3::new(40.0, 30.0, -20.0) * tcp;
    client.move_linear(&goal).unwrap();
    let reached = client.tcp().unwrap();
    assert!((reached.translation.vector - goal.translation.vector).amax() <= 0.2);
    assert!(client.status().unwrap().errors.is_empty());
    drop(client);
    sim.stop().unwrap();
}

#[test]
fn the_romer_client_reads_the_virtual_arm() {
    let sim = start("serial-romer");
    let cell = CellHandle::attach("serial-romer", "test").unwrap();
    cell.with(|c| c.move_model_joints(&deg(&[5.0, 20.0, 20.0, 0.0, 50.0, 0.0])))
        .unwrap()
        .unwrap();
    // A second arm on the same cell and seed draws the same noise as the served one.
    let mut local = VirtualArm::new(&ArmSettings {
        cell: "serial-romer".into(),
        ..ArmSettings::default()
    })
    .unwrap();
    let settings = format!(
        "reply_timeout_ms = 1000\nchar_timeout_ms = 50\n[port]\npath = \"{}\"\n",
        sim.romer_path()
    );
    let mut client = RomerArm::from_settings(&settings).unwrap();
    for _ in 0..5 {
        let served = client.measure().unwrap();
        let expected = local.measure().unwrap();
        // The record carries four decimals (half a unit: 0.00005 mm).
        assert!(
            (served.position - expected.position).amax() <= 0.00005 + 1e-9,
            "{} vs {}",
            served.position,
            expected.position
        );
        assert_eq!(served.uncertainty, 0.087);
    }
    drop(client);
    sim.stop().unwrap();
}

#[test]
fn bad_simulator_settings_are_errors() {
    let err = simulator("arap", "[settings]\ncell = \"serial-bad\"\nsed = 1")
        .err()
        .expect("refused");
    assert!(err.to_string().contains("sed"), "{err}");
    let err = simulator(
        "arap",
        "[settings]\ncell = \"serial-bad\"\n[server.link]\nretries = \"x\"",
    )
    .err()
    .expect("refused");
    assert!(err.to_string().contains("retries"), "{err}");
    let err = simulator("romer", "plugin = \"romer\"")
        .err()
        .expect("refused");
    assert!(err.to_string().contains("`virtual-arm` only"), "{err}");
    let err = simulator(
        "arap",
        "[settings]\ncell = \"serial-bad\"\n[receive_faults]\ncorrupt_probability = 1.5",
    )
    .err()
    .expect("refused");
    assert!(
        err.to_string().contains("receive_faults") && err.to_string().contains("1.5"),
        "{err}"
    );
}
