//! A simulated controller backend and pty plumbing shared by the ARAP tests.
#![allow(dead_code)]

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread;

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use robcal_irb2000_link::arap::{
    ArapServer, ArapServerSettings, ControllerBackend, ErrorCode, ServeSummary, StatusReport,
    error_codes,
};
use robcal_serial_link::{SerialStream, TTYPort};

/// What the simulated controller did, shared with the test.
#[derive(Debug, Default)]
pub struct Cell {
    pub joints: Vec<f64>,
    pub tcp: Option<Isometry3<f64>>,
    pub moves_executed: usize,
    pub errors: Vec<u16>,
    /// Joint limit the controller itself enforces (rad, symmetric).
    pub limit: f64,
}

/// A backend whose "kinematics" is a simple invertible map, enough to check the link.
pub struct SimBackend(pub Arc<Mutex<Cell>>);

pub fn fake_tcp(q: &[f64]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(900.0 + 100.0 * q[0], 50.0 * q[1], 1500.0 + 25.0 * q[2]),
        UnitQuaternion::from_euler_angles(q[3], q[4], q[5]),
    )
}

impl ControllerBackend for SimBackend {
    fn joints(&mut self) -> Result<Vec<f64>, ErrorCode> {
        Ok(self.0.lock().unwrap().joints.clone())
    }
    fn tcp(&mut self) -> Result<Isometry3<f64>, ErrorCode> {
        let c = self.0.lock().unwrap();
        Ok(c.tcp.unwrap_or_else(|| fake_tcp(&c.joints)))
    }
    fn move_joints(&mut self, target: &[f64]) -> Result<(), ErrorCode> {
        let mut c = self.0.lock().unwrap();
        if target.iter().any(|q| q.abs() > c.limit) {
            return Err(ErrorCode(error_codes::JOINT_LIMIT));
        }
        c.joints = target.to_vec();
        c.tcp = None;
        c.moves_executed += 1;
        Ok(())
    }
    fn move_linear(&mut self, target: &Isometry3<f64>) -> Result<(), ErrorCode> {
        let mut c = self.0.lock().unwrap();
        if target.translation.vector.norm() > 3000.0 {
            return Err(ErrorCode(error_codes::UNREACHABLE));
        }
        c.tcp = Some(*target);
        c.moves_executed += 1;
        Ok(())
    }
    fn status(&mut self) -> StatusReport {
        let c = self.0.lock().unwrap();
        StatusReport {
            ready: true,
            errors: c.errors.clone(),
        }
    }
}

/// A running simulated controller on the master end of a pty pair.
pub struct Sim {
    pub path: String,
    pub cell: Arc<Mutex<Cell>>,
    stop: Arc<AtomicBool>,
    handle: Option<thread::JoinHandle<robcal_sdk::Result<ServeSummary>>>,
    _slave: TTYPort,
}

impl Sim {
    pub fn start(settings: &str) -> Sim {
        let settings = ArapServerSettings::from_toml(settings).unwrap();
        let (master, path, slave) = SerialStream::pty_pair().unwrap();
        let cell = Arc::new(Mutex::new(Cell {
            joints: vec![0.0; 6],
            limit: 3.0,
            ..Default::default()
        }));
        let mut server = ArapServer::new(master, &settings, SimBackend(cell.clone())).unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let s2 = stop.clone();
        let handle = thread::spawn(move || server.serve_until(&s2));
        Sim {
            path,
            cell,
            stop,
            handle: Some(handle),
            _slave: slave,
        }
    }

    pub fn stop(mut self) -> ServeSummary {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.take().unwrap().join().unwrap().unwrap()
    }
}

/// Link timing for tests where no timeout should ever fire: generous, so a loaded machine
/// does not turn scheduling delays into retries.
pub const LINK: &str = "[link]\nchar_timeout_ms = 200\nack_timeout_ms = 1000\nretries = 6\n";

/// Fast link timing for tests that provoke timeouts (faults, silence).
pub const FAST_LINK: &str = "[link]\nchar_timeout_ms = 30\nack_timeout_ms = 100\nretries = 6\n";

pub const LIMITS: &str = "joint_limits = [[-170, 170], [-170, 170], [-170, 170], [-170, 170], [-170, 170], [-170, 170]]\n";

/// Client settings on `path` with `link` timing (a `[link]` table) and `extra` top-level keys.
pub fn client_settings(path: &str, link: &str, extra: &str) -> String {
    format!(
        "{LIMITS}request_retries = 2\nreply_timeout_ms = 500\nmove_timeout_ms = 2000\n{extra}\n[port]\npath = \"{path}\"\n{link}"
    )
}
