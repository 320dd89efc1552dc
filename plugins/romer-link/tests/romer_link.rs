//! RomerArm ↔ RomerServer over real pseudo-terminals.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use nalgebra::{Point3, UnitQuaternion};
use robcal_romer_link::{
    RomerArm, RomerArmSettings, RomerBackend, RomerServeSummary, RomerServer, RomerServerSettings,
};
use robcal_sdk::{Error, Measurement, MeasurementDevice};
use robcal_serial_link::{FaultSettings, FaultyStream, PortSettings, SerialStream, TTYPort};

/// Measures a point that moves on every call; the test knows the sequence.
struct Probe(Arc<Mutex<u64>>);

fn nth_point(i: u64) -> (Point3<f64>, UnitQuaternion<f64>) {
    let t = i as f64;
    (
        Point3::new(
            900.0 + (t * 0.7).sin() * 300.0,
            -250.0 + t * 1.25,
            1500.0 - (t * 0.3).cos() * 100.0,
        ),
        UnitQuaternion::from_euler_angles(0.01 * t, -0.5 + 0.003 * t, 1.0 - 0.02 * t),
    )
}

impl RomerBackend for Probe {
    fn measure(&mut self) -> robcal_sdk::Result<Measurement> {
        let mut n = self.0.lock().unwrap();
        let (position, q) = nth_point(*n);
        *n += 1;
        Ok(Measurement {
            position,
            orientation: Some(q),
            uncertainty: 0.0,
            orientation_sigma: None,
        })
    }
}

struct Sim {
    path: String,
    count: Arc<Mutex<u64>>,
    stop: Arc<AtomicBool>,
    handle: thread::JoinHandle<robcal_sdk::Result<RomerServeSummary>>,
    _slave: TTYPort,
}

fn start(settings: &str) -> Sim {
    let settings = RomerServerSettings::from_toml(settings).unwrap();
    let (master, path, slave) = SerialStream::pty_pair().unwrap();
    let count = Arc::new(Mutex::new(0));
    let mut server = RomerServer::new(master, &settings, Probe(count.clone())).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    let handle = thread::spawn(move || server.serve_until(&s2));
    Sim {
        path,
        count,
        stop,
        handle,
        _slave: slave,
    }
}

impl Sim {
    fn stop(self) -> RomerServeSummary {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().unwrap().unwrap()
    }
}

fn arm_settings(path: &str, extra: &str, format: &str) -> String {
    format!(
        "reply_timeout_ms = 300\nchar_timeout_ms = 50\n{extra}\n[port]\npath = \"{path}\"\n[format]\n{format}\n"
    )
}

fn assert_close(m: &Measurement, i: u64, tol_mm: f64) {
    let (p, q) = nth_point(i);
    assert!(
        (m.position - p).abs().max() <= tol_mm,
        "point {i}: {} vs {p}",
        m.position
    );
    let angle = m.orientation.expect("orientation").angle_to(&q);
    assert!(
        angle < 1e-5f64.max(2e-4f64.to_radians()),
        "point {i}: orientation off by {angle} rad"
    );
}

#[test]
fn requested_records_round_trip() {
    let sim = start("");
    let mut arm = RomerArm::from_settings(&arm_settings(&sim.path, "", "")).unwrap();
    for i in 0..20 {
        let m = arm.measure().unwrap();
        assert_eq!(m.uncertainty, 0.087);
        // Four decimals: half a unit in the last place.
        assert_close(&m, i, 0.00005 + 1e-9);
    }
    let s = sim.stop();
    assert_eq!((s.requests, s.records), (20, 20));
}

#[test]
fn button_records_arrive_on_press() {
    let sim = start(
        "button_period_ms = 40\n[format]\ntrigger = \"button\"\nfields = [\"x\", \"y\", \"z\", \"button\"]\n",
    );
    let mut arm = RomerArm::from_settings(&arm_settings(
        &sim.path,
        "button_timeout_ms = 1000",
        "trigger = \"button\"\nfields = [\"x\", \"y\", \"z\", \"button\"]",
    ))
    .unwrap();
    let mut last = None;
    for _ in 0..5 {
        let m = arm.measure().unwrap();
        assert_eq!(m.orientation, None);
        let pressed = *sim.count.lock().unwrap();
        // The record is one of the presses so far, and newer than the last one taken.
        let i = (0..pressed)
            .find(|i| (nth_point(*i).0 - m.position).abs().max() < 1e-4)
            .expect("a pressed point");
        assert!(last.is_none_or(|l| i > l), "press {i} after {last:?}");
        last = Some(i);
    }
    sim.stop();
}

#[test]
fn silent_arm_is_reported_with_the_port_after_the_retries() {
    let (_master, path, _slave) = SerialStream::pty_pair().unwrap();
    let mut arm = RomerArm::from_settings(&arm_settings(&path, "retries = 3", "")).unwrap();
    let t = Instant::now();
    let err = arm.measure().unwrap_err();
    assert!(matches!(err, Error::Device(_)));
    let msg = err.to_string();
    assert!(
        msg.contains(&path) && msg.contains("after 4 requests"),
        "{msg}"
    );
    assert!(
        t.elapsed() >= Duration::from_millis(1200),
        "4 × 300 ms, took {:?}",
        t.elapsed()
    );
}

#[test]
fn ignored_requests_are_retried_and_a_hang_up_is_reported() {
    let sim = start("[faults]\nsilent_after = 1\nsilent_requests = 2\ndisconnect_after = 4\n");
    let mut arm = RomerArm::from_settings(&arm_settings(&sim.path, "retries = 2", "")).unwrap();
    assert_close(&arm.measure().unwrap(), 0, 1e-4);
    // Requests 2 and 3 are ignored; the third attempt (request 4) is answered.
    assert_close(&arm.measure().unwrap(), 1, 1e-4);
    // Request 5 makes the arm hang up.
    let err = arm.measure().unwrap_err().to_string();
    assert!(err.contains(&sim.path), "{err}");
    let s = sim.stop();
    assert!(s.disconnected);
    assert_eq!(s.ignored, 2);
}

/// 1 % corrupted bytes and 1 % dropped records/requests in both directions, CRC-16 checked.
#[test]
fn survives_one_percent_corruption_and_drops_both_ways() {
    let format = "checksum = \"crc16\"";
    let sim = start(&format!(
        "[format]\n{format}\n[faults]\nseed = 5\ncorrupt_probability = 0.01\ndrop_probability = 0.01\n"
    ));
    // At 1 % per byte about 45 % of the 60-byte records arrive damaged, so allow many retries.
    let settings =
        RomerArmSettings::from_toml(&arm_settings(&sim.path, "retries = 15", format)).unwrap();
    let port = PortSettings::new(&sim.path).open().unwrap();
    let faults = FaultSettings {
        seed: 6,
        corrupt_probability: 0.01,
        drop_probability: 0.01,
        ..Default::default()
    };
    let mut arm =
        RomerArm::over_stream(Box::new(FaultyStream::new(port, &faults)), &settings).unwrap();
    let n = 300;
    let t = Instant::now();
    for _ in 0..n {
        let m = arm.measure().unwrap();
        // Retried requests are measured again: the answer is the latest point the arm measured.
        let latest = *sim.count.lock().unwrap() - 1;
        assert_close(&m, latest, 0.00005 + 1e-9);
    }
    let took = t.elapsed();
    let s = sim.stop();
    eprintln!(
        "{n} measurements in {took:.2?}: {} requests served, {} records sent",
        s.requests, s.records
    );
    assert!(
        s.requests > n as u64,
        "the faults should have forced retries"
    );
}

#[test]
fn settings_errors_name_the_field() {
    let e = RomerArm::from_settings(
        "[port]\npath = \"/dev/null\"\n[format]\nfields = [\"x\", \"y\"]\n",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("format.fields: Z is missing"), "{e}");
    let e = RomerArm::from_settings("uncertainty = 0.1\n[port]\npath = \"/dev/null\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("uncertainty"), "{e}");
    let e = RomerArm::from_settings("[port]\npath = \"/dev/robcal-missing\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("/dev/robcal-missing"), "{e}");
}
