//! LeicaTracker ↔ EmsconServer over real loopback sockets.

use std::net::TcpListener;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use robcal_leica_emscon::link::{EmsconServer, EmsconServerSettings, ErrorModel, Station};
use robcal_leica_emscon::{LeicaTracker, RobcalPlugin};
use robcal_sdk::MeasurementDevice;

/// The true reflector pose of pose `i` in the cell frame: 2–6 m from the tracker.
fn truth(i: usize) -> Isometry3<f64> {
    let t = i as f64;
    Isometry3::from_parts(
        Translation3::new(
            -1500.0 + (t * 0.37).sin() * 800.0,
            300.0 + t * 9.5,
            800.0 - (t * 0.21).cos() * 400.0,
        ),
        UnitQuaternion::from_euler_angles(0.01 * t, -0.4 + 0.004 * t, 0.8 - 0.015 * t),
    )
}

fn station() -> Station {
    Station {
        position_mm: [2500.0, -400.0, 200.0],
        rotation_deg: [0.0, 0.0, 170.0],
    }
}

/// The reflector pose `i` in the tracker frame.
fn in_tracker(i: usize) -> Isometry3<f64> {
    station().pose().inverse() * truth(i)
}

struct Cell {
    pose: Arc<AtomicUsize>,
    server: EmsconServer,
}

fn cell(settings: EmsconServerSettings) -> Cell {
    let pose = Arc::new(AtomicUsize::new(0));
    let p = pose.clone();
    let server =
        EmsconServer::start(&settings, move || Ok(truth(p.load(Ordering::SeqCst)))).unwrap();
    Cell { pose, server }
}

fn exact() -> EmsconServerSettings {
    EmsconServerSettings {
        station: station(),
        noise: ErrorModel::EXACT,
        ..Default::default()
    }
}

fn client(endpoint: &str, extra: &str) -> String {
    let (host, port) = endpoint.rsplit_once(':').unwrap();
    let reply = if extra.contains("reply_timeout_ms") {
        ""
    } else {
        "reply_timeout_ms = 400\n"
    };
    format!(
        "host = \"{host}\"\nport = {port}\nconnect_timeout_ms = 500\n{reply}\
         busy_wait_ms = 10\n{extra}\n[stationary]\nmeasure_time_ms = 100\n"
    )
}

#[test]
fn measures_the_reflector_in_the_tracker_frame() {
    let cell = cell(exact());
    let mut tracker = LeicaTracker::from_settings(&client(cell.server.endpoint(), "")).unwrap();
    for i in [0, 7, 30] {
        cell.pose.store(i, Ordering::SeqCst);
        let m = tracker.measure().unwrap();
        let want = Point3::from(in_tracker(i).translation.vector);
        assert!(
            (m.position - want).norm() < 1e-9,
            "pose {i}: {} vs {want}",
            m.position
        );
        assert_eq!(m.orientation, None);
        // The exact model states no σ: the configured one is reported.
        assert_eq!(m.uncertainty, 0.015);
    }
    let s = cell.server.stop().unwrap();
    assert_eq!((s.connections, s.results), (1, 3));
}

#[test]
fn stated_uncertainty_comes_from_the_tracker() {
    let cell = cell(EmsconServerSettings {
        station: station(),
        seed: 5,
        ..Default::default()
    });
    let mut tracker = LeicaTracker::from_settings(&client(cell.server.endpoint(), "")).unwrap();
    cell.pose.store(3, Ordering::SeqCst);
    let m = tracker.measure().unwrap();
    let d = in_tracker(3).translation.vector.norm();
    let model = ErrorModel::default();
    let sigma = (2.0 * model.lateral_sigma(d).powi(2) + model.distance_sigma(d).powi(2)).sqrt();
    assert!(
        (m.uncertainty - sigma).abs() < 1e-6 * sigma.max(1e-3),
        "{} vs {sigma}",
        m.uncertainty
    );
    let err = (m.position - Point3::from(in_tracker(3).translation.vector)).norm();
    assert!(
        err > 0.0 && err < 6.0 * sigma,
        "error {err} mm, σ {sigma} mm"
    );
}

#[test]
fn every_pose_measured_once_through_beam_breaks_a_dropped_connection_and_garbage() {
    let mut settings = exact();
    settings.faults.seed = 11;
    settings.faults.beam_break_share = 0.05;
    settings.faults.beam_break_requests = 3;
    settings.faults.disconnect_at = vec![120];
    settings.faults.garbage_share = 0.01;
    settings.faults.late_share = 0.02;
    settings.faults.late_ms = 30;
    let cell = cell(settings);
    let mut tracker = LeicaTracker::from_settings(&client(cell.server.endpoint(), "")).unwrap();
    let poses = 120;
    let start = Instant::now();
    let mut measured = Vec::new();
    for i in 0..poses {
        cell.pose.store(i, Ordering::SeqCst);
        measured.push(
            tracker
                .measure()
                .unwrap_or_else(|e| panic!("pose {i}: {e}"))
                .position,
        );
    }
    assert!(
        start.elapsed() < Duration::from_secs(20),
        "{:?}",
        start.elapsed()
    );
    // Each measurement is the true position of its own pose: none stale, none guessed.
    for (i, m) in measured.iter().enumerate() {
        let want = Point3::from(in_tracker(i).translation.vector);
        assert!((m - want).norm() < 1e-9, "pose {i}: {m} vs {want}");
    }
    let s = cell.server.stop().unwrap();
    assert_eq!(s.poses, poses as u64, "{s:?}");
    assert!(
        s.beam_breaks >= 3 && s.beam_breaks.is_multiple_of(3),
        "{s:?}"
    );
    assert_eq!(s.disconnects, 1, "{s:?}");
    assert!(s.garbage >= 1, "{s:?}");
    assert!(s.late >= 1, "{s:?}");
    // A reconnection per drop and per garbage packet, and no more.
    assert_eq!(s.connections, 1 + s.disconnects + s.garbage, "{s:?}");
    // Results lost with a garbage answer were measured again, nothing else twice.
    assert!(
        s.results >= poses as u64 && s.results <= poses as u64 + s.garbage,
        "{s:?}"
    );
}

#[test]
fn a_silent_tracker_is_named_after_the_retries() {
    // Connections complete in the kernel's backlog, but nothing ever answers.
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let endpoint = listener.local_addr().unwrap().to_string();
    let start = Instant::now();
    let e =
        LeicaTracker::from_settings(&client(&endpoint, "reconnects = 2\nreply_timeout_ms = 150"))
            .unwrap_err()
            .to_string();
    let took = start.elapsed();
    assert!(e.contains(&endpoint), "{e}");
    assert!(
        e.contains("3 connections") && e.contains("no answer"),
        "{e}"
    );
    assert!(
        took >= Duration::from_millis(450) && took < Duration::from_secs(3),
        "{took:?}"
    );
    drop(listener);
}

#[test]
fn a_tracker_falling_silent_mid_session_is_reported_not_guessed() {
    let mut settings = exact();
    settings.faults.silent_after = 9;
    let cell = cell(settings);
    let mut tracker = LeicaTracker::from_settings(&client(
        cell.server.endpoint(),
        "reconnects = 1\nreply_timeout_ms = 150",
    ))
    .unwrap();
    let mut ok = 0;
    let start = Instant::now();
    let err = loop {
        cell.pose.store(ok, Ordering::SeqCst);
        match tracker.measure() {
            Ok(m) => {
                assert!(
                    (m.position - Point3::from(in_tracker(ok).translation.vector)).norm() < 1e-9
                );
                ok += 1;
                assert!(ok < 10, "the tracker never fell silent");
            }
            Err(e) => break e.to_string(),
        }
    };
    assert!(start.elapsed() < Duration::from_secs(3));
    assert!(err.contains(cell.server.endpoint()), "{err}");
    assert!(err.contains("2 connections"), "{err}");
    let s = cell.server.stop().unwrap();
    assert!(s.ignored >= 2, "{s:?}");
}

#[test]
fn six_dof_results_carry_the_orientation() {
    let mut settings = exact();
    settings.probe_6dof = true;
    let cell = cell(settings);
    let mut tracker =
        LeicaTracker::from_settings(&client(cell.server.endpoint(), "six_dof = true")).unwrap();
    for i in [2, 40] {
        cell.pose.store(i, Ordering::SeqCst);
        let r = tracker.read().unwrap();
        let want = in_tracker(i);
        assert!((r.position - Point3::from(want.translation.vector)).norm() < 1e-9);
        let (q, sigma_deg) = r.orientation.expect("6-DoF orientation");
        assert!(q.angle_to(&want.rotation) < 1e-9, "pose {i}");
        assert_eq!(sigma_deg, 0.0);
        let m = tracker.measure().unwrap();
        assert!(m.orientation.unwrap().angle_to(&want.rotation) < 1e-9);
    }
}

#[test]
fn six_dof_on_a_reflector_only_tracker_is_refused_by_name() {
    let cell = cell(exact());
    let e = LeicaTracker::from_settings(&client(cell.server.endpoint(), "six_dof = true"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("6-DoF mode not allowed") && e.contains(cell.server.endpoint()),
        "{e}"
    );
}

#[test]
fn measuring_near_the_expected_position_points_the_beam_first() {
    let cell = cell(exact());
    let mut tracker = LeicaTracker::from_settings(&client(cell.server.endpoint(), "")).unwrap();
    cell.pose.store(5, Ordering::SeqCst);
    let want = Point3::from(in_tracker(5).translation.vector);
    let r = tracker
        .read_near(Some(want + Vector3::new(3.0, -2.0, 1.0)))
        .unwrap();
    assert!((r.position - want).norm() < 1e-9);
    // A prediction far off: the beam finds nothing there and the tracker searches.
    cell.pose.store(6, Ordering::SeqCst);
    let want = Point3::from(in_tracker(6).translation.vector);
    let r = tracker
        .read_near(Some(want + Vector3::new(300.0, 0.0, 0.0)))
        .unwrap();
    assert!((r.position - want).norm() < 1e-9);
    let s = cell.server.stop().unwrap();
    assert_eq!(s.results, 2);
    // 5 setup + Initialize, then GoPosition + StartMeasurement, GoPosition + Find + Start.
    assert_eq!(s.requests, 6 + 2 + 3, "{s:?}");
}

#[test]
fn a_trace_records_every_packet() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tracker.trace");
    let cell = cell(exact());
    let extra = format!("trace_file = \"{}\"", path.display());
    let mut tracker = LeicaTracker::from_settings(&client(cell.server.endpoint(), &extra)).unwrap();
    tracker.measure().unwrap();
    drop(tracker);
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(
        lines[0].starts_with(&format!("# robcal tcp trace of {}", cell.server.endpoint())),
        "{text}"
    );
    // SetUnits first: 32 bytes, command 5, units mm (1), deg (1), °C (0), mbar (0), RH (0).
    let set_units = lines.iter().find(|l| l.contains(" > ")).unwrap();
    assert!(
        set_units.ends_with(" > 20 00 00 00 00 00 00 00 05 00 00 00 01 00 00 00 01 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00"),
        "{text}"
    );
    assert!(
        text.contains(" > 0c 00 00 00 00 00 00 00 07 00 00 00"),
        "Initialize: {text}"
    );
    // The 156-byte single result (0x9c) was read.
    assert!(
        text.lines()
            .any(|l| l.contains(" < 9c 00 00 00 02 00 00 00")),
        "{text}"
    );
}

#[test]
fn the_plugin_exports_the_device() {
    let cell = cell(exact());
    let plugin = robcal_sdk::testing::InProcess::<RobcalPlugin>::new().unwrap();
    let mut device = plugin
        .create::<dyn robcal_sdk::MeasurementDevice>(
            "leica-emscon",
            &client(cell.server.endpoint(), ""),
        )
        .unwrap();
    cell.pose.store(1, Ordering::SeqCst);
    let m = device.measure().unwrap();
    assert!((m.position - Point3::from(in_tracker(1).translation.vector)).norm() < 1e-9);
    let e = plugin
        .create::<dyn robcal_sdk::MeasurementDevice>("leica-emscon", "port = 700")
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("missing field `host`"), "{e}");
}
