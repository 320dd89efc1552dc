//! ArapController ↔ ArapServer over real pseudo-terminals.

mod common;

use std::time::{Duration, Instant};

use common::{FAST_LINK, LINK, Sim, client_settings, fake_tcp};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use robcal_irb2000_link::arap::{ArapController, ArapControllerSettings};
use robcal_sdk::{Error, RobotController};
use robcal_serial_link::{FaultSettings, FaultyStream, PortSettings, SerialStream};

fn deg(v: &[f64]) -> Vec<f64> {
    v.iter().map(|d| d.to_radians()).collect()
}

#[test]
fn every_message_round_trips() {
    let sim = Sim::start(LINK);
    let mut c = ArapController::from_settings(&client_settings(&sim.path, LINK, "")).unwrap();

    assert_eq!(c.joints().unwrap(), vec![0.0; 6]);
    let target = deg(&[30.0, -20.0, 15.0, 45.0, 60.0, -90.0]);
    c.move_joints(&target).unwrap();
    let back = c.joints().unwrap();
    for (a, b) in target.iter().zip(&back) {
        assert!(
            (a - b).abs().to_degrees() <= 0.0005 + 1e-12,
            "joint {a} came back as {b}"
        );
    }
    let tcp = c.tcp().unwrap();
    let want = fake_tcp(&sim.cell.lock().unwrap().joints);
    assert!(
        (tcp.translation.vector - want.translation.vector)
            .abs()
            .max()
            <= 0.0625 + 1e-9,
        "{tcp} vs {want}"
    );
    assert!(tcp.rotation.angle_to(&want.rotation) < 1e-6);

    let pose = Isometry3::from_parts(
        Translation3::new(530.7249, 377.1248, 1559.142),
        UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3),
    );
    c.move_linear(&pose).unwrap();
    let tcp = c.tcp().unwrap();
    assert!(
        (tcp.translation.vector - pose.translation.vector)
            .abs()
            .max()
            <= 0.0625 + 1e-9
    );

    sim.cell.lock().unwrap().errors = vec![20, 999];
    let status = c.status().unwrap();
    assert!(status.ready);
    assert_eq!(
        status.errors,
        vec!["motors-off".to_string(), "error-999".to_string()]
    );
    let summary = sim.stop();
    assert_eq!(summary.requests, 7);
    assert_eq!(summary.link.failed_attempts, 0);
}

#[test]
fn controller_error_codes_are_reported_by_name() {
    let sim = Sim::start(LINK);
    sim.cell.lock().unwrap().limit = 1.0; // the controller's own limit is tighter than the client's
    let mut c = ArapController::from_settings(&client_settings(&sim.path, LINK, "")).unwrap();
    let err = c
        .move_joints(&deg(&[80.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("refused move_joints: joint-limit (code 10)"),
        "{err}"
    );
    let err = c
        .move_linear(&Isometry3::translation(5000.0, 0.0, 0.0))
        .unwrap_err()
        .to_string();
    assert!(err.contains("unreachable"), "{err}");
    // A refusal is a known outcome: the next move goes ahead.
    c.move_joints(&deg(&[10.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
        .unwrap();
    sim.stop();
}

#[test]
fn target_outside_the_limits_is_refused_with_nothing_sent() {
    let (master, path, _slave) = SerialStream::pty_pair().unwrap();
    let mut c = ArapController::from_settings(&client_settings(&path, FAST_LINK, "")).unwrap();
    let err = c
        .move_joints(&deg(&[0.0, 0.0, 171.0, 0.0, 0.0, 0.0]))
        .unwrap_err();
    assert!(matches!(err, Error::Invalid(_)), "{err}");
    assert!(
        err.to_string()
            .contains("joint 3 target 171.0000 deg is outside its limits"),
        "{err}"
    );
    let err = c.move_joints(&[0.0; 5]).unwrap_err().to_string();
    assert!(err.contains("5 values"), "{err}");
    let err = c
        .move_joints(&[f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(err.contains("outside its limits"), "{err}");
    std::thread::sleep(Duration::from_millis(50));
    assert_eq!(master.pending().unwrap(), 0, "bytes reached the controller");
}

#[test]
fn a_silent_controller_is_reported_with_the_port_after_the_retries() {
    // Nobody serves the master end: every bid goes unanswered.
    let (_master, path, _slave) = SerialStream::pty_pair().unwrap();
    let mut c = ArapController::from_settings(&client_settings(&path, FAST_LINK, "")).unwrap();
    let t = Instant::now();
    let err = c.joints().unwrap_err();
    let took = t.elapsed();
    let msg = err.to_string();
    assert!(matches!(err, Error::Device(_)));
    assert!(
        msg.contains(&path) && msg.contains("read_joints after 3 attempts"),
        "{msg}"
    );
    // 3 requests × 7 bids × 100 ms acknowledgement timeout.
    assert!(
        took >= Duration::from_millis(2100),
        "gave up after {took:?}"
    );
    assert!(took < Duration::from_millis(6000), "took {took:?}");
}

#[test]
fn a_lost_move_reply_blocks_moves_until_the_status_is_read() {
    // The controller ignores requests 2..=4: the move's three attempts all go unanswered.
    let sim = Sim::start(&format!(
        "{FAST_LINK}[faults]\nsilent_after = 1\nsilent_requests = 3\n"
    ));
    let mut c = ArapController::from_settings(&client_settings(&sim.path, FAST_LINK, "")).unwrap();
    c.joints().unwrap();
    let target = deg(&[5.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let err = c.move_joints(&target).unwrap_err().to_string();
    assert!(
        err.contains("did not answer move_joints after 3 attempts"),
        "{err}"
    );
    assert!(c.move_outcome_unknown());
    let err = c.move_joints(&target).unwrap_err().to_string();
    assert!(err.contains("read the status before moving again"), "{err}");
    c.status().unwrap();
    assert!(!c.move_outcome_unknown());
    c.move_joints(&target).unwrap();
    sim.stop();
}

#[test]
fn a_controller_that_hangs_up_is_reported_with_the_port() {
    let sim = Sim::start(&format!("{FAST_LINK}[faults]\ndisconnect_after = 2\n"));
    let mut c = ArapController::from_settings(&client_settings(&sim.path, FAST_LINK, "")).unwrap();
    c.joints().unwrap();
    c.tcp().unwrap();
    let err = c.status().unwrap_err().to_string();
    assert!(err.contains(&sim.path), "{err}");
    assert!(sim.stop().disconnected);
}

/// 1 % corrupted bytes and 1 % dropped frames in both directions, a few hundred exchanges.
///
/// With the CRC-16 block check: the XOR BCC of the default profile lets through a block with
/// two flips of the same bit (see `xor_bcc_misses_double_flips` in `adlp10_blocks.rs`), which
/// would make this test fail on wrong values now and then.
#[test]
fn survives_one_percent_corruption_and_drops_both_ways() {
    let faults = "[faults]\nseed = 2026\ncorrupt_probability = 0.01\ndrop_probability = 0.01\n";
    let link = format!("{FAST_LINK}block_check = \"crc16\"\n");
    let sim = Sim::start(&format!("{link}{faults}"));
    let settings =
        ArapControllerSettings::from_toml(&client_settings(&sim.path, &link, "")).unwrap();
    let port = PortSettings::new(&sim.path).open().unwrap();
    let client_faults = FaultSettings {
        seed: 2027,
        corrupt_probability: 0.01,
        drop_probability: 0.01,
        ..Default::default()
    };
    let mut c =
        ArapController::over_stream(Box::new(FaultyStream::new(port, &client_faults)), &settings)
            .unwrap();
    let t = Instant::now();
    let n = 300;
    let mut moves = 0;
    for i in 0..n {
        let a = (i as f64 * 0.37).sin() * 100.0;
        match i % 4 {
            0 => {
                let target = deg(&[a, -a / 2.0, a / 3.0, a / 4.0, -a, a / 5.0]);
                c.move_joints(&target).unwrap();
                moves += 1;
                let back = c.joints().unwrap();
                assert!(
                    back.iter().zip(&target).all(|(x, y)| (x - y).abs() < 1e-5),
                    "exchange {i}"
                );
            }
            1 => {
                c.tcp().unwrap();
            }
            2 => {
                let pose = Isometry3::translation(800.0 + a, a, 1200.0);
                c.move_linear(&pose).unwrap();
                moves += 1;
                let tcp = c.tcp().unwrap();
                assert!(
                    (tcp.translation.vector - pose.translation.vector)
                        .abs()
                        .max()
                        <= 0.0625 + 1e-9
                );
            }
            _ => assert!(c.status().unwrap().errors.is_empty()),
        }
    }
    let took = t.elapsed();
    let stats = c.link_stats();
    let executed = sim.cell.lock().unwrap().moves_executed;
    let summary = sim.stop();
    eprintln!(
        "{n} operations in {took:.2?}: client link {stats:?}; server {} requests, {} repeats, link {:?}",
        summary.requests, summary.repeats, summary.link
    );
    assert!(
        stats.failed_attempts + summary.link.failed_attempts > 10,
        "faults should have forced retries"
    );
    // Repeated move requests were answered from memory, never executed twice.
    assert_eq!(executed, moves);
}

#[test]
fn settings_errors_name_the_field() {
    let err =
        ArapController::from_settings("joint_limits = [[-1, 1]]\n[port]\npath = \"/dev/null\"\n")
            .unwrap_err()
            .to_string();
    assert!(err.contains("joint_limits: expected 6"), "{err}");
    let err = ArapController::from_settings(&format!("{}\nbogus = 1\n", common::LIMITS))
        .unwrap_err()
        .to_string();
    assert!(err.contains("bogus"), "{err}");
    let err = ArapController::from_settings(
        &client_settings("/dev/null", FAST_LINK, "").replace("retries = 6", "retries = -1"),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("retries"), "{err}");
    let err = ArapController::from_settings(&client_settings("/dev/robcal-missing", FAST_LINK, ""))
        .unwrap_err()
        .to_string();
    assert!(err.contains("/dev/robcal-missing"), "{err}");
}

#[test]
fn late_answers_within_the_timeouts_still_arrive() {
    // Every frame the controller sends (acknowledgements included) is 40 ms late.
    let sim = Sim::start(&format!("{LINK}[faults]\ndelay_ms = 40\n"));
    let mut c = ArapController::from_settings(&client_settings(&sim.path, LINK, "")).unwrap();
    let t = Instant::now();
    for _ in 0..5 {
        c.joints().unwrap();
    }
    // Per exchange the controller sends DLE, DLE, its bid and its block: at least 4 × 40 ms.
    let took = t.elapsed();
    assert!(took >= Duration::from_millis(5 * 160), "took {took:?}");
    assert_eq!(sim.stop().link.failed_attempts, 0);
}

#[test]
fn the_session_trace_records_every_byte() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("irb2000.trace");
    let sim = Sim::start(LINK);
    let extra = format!("trace_file = \"{}\"", trace.display());
    let mut c = ArapController::from_settings(&client_settings(&sim.path, LINK, &extra)).unwrap();
    c.joints().unwrap();
    drop(c);
    sim.stop();
    let text = std::fs::read_to_string(&trace).unwrap();
    assert!(text.starts_with("# robcal serial trace of /dev/"), "{text}");
    // Merge consecutive lines of one direction: how reads are grouped depends on timing.
    let mut turns: Vec<(String, String)> = Vec::new();
    for line in text.lines().skip(1) {
        let mut parts = line.splitn(3, ' ');
        let (_time, dir, hex) = (
            parts.next().unwrap(),
            parts.next().unwrap(),
            parts.next().unwrap_or(""),
        );
        match turns.last_mut() {
            Some((d, h)) if d == dir => *h = format!("{h} {hex}"),
            _ => turns.push((dir.to_string(), hex.to_string())),
        }
    }
    let reply = format!("81 01 00 00{} 10 03 93", " 00".repeat(24));
    let want = [
        (">", "02"),             // bid
        ("<", "10"),             // controller ready
        (">", "01 01 10 03 13"), // read_joints, seq 1, DLE ETX, XOR BCC
        ("<", "10 02"),          // block acknowledged; the controller bids for its reply
        (">", "10"),             // computer ready
        ("<", reply.as_str()),   // six zero joints, result 0
        (">", "10"),             // reply acknowledged
    ];
    let got: Vec<(&str, &str)> = turns
        .iter()
        .map(|(d, h)| (d.as_str(), h.as_str()))
        .collect();
    assert_eq!(got, want, "{text}");
}
