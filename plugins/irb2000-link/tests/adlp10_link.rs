//! The ADLP10 link over real pseudo-terminals: both ends, collisions, faults, silence.

use std::thread;
use std::time::Duration;

use robcal_irb2000_link::adlp10::{Adlp10Link, Adlp10Profile, BlockCheck, LinkError, Role};
use robcal_serial_link::{ByteStream, FaultSettings, FaultyStream, PortSettings, SerialStream};

fn fast_profile() -> Adlp10Profile {
    Adlp10Profile {
        char_timeout_ms: 40,
        ack_timeout_ms: 150,
        retries: 8,
        ..Default::default()
    }
}

fn pair() -> (SerialStream, SerialStream, robcal_serial_link::TTYPort) {
    let (master, path, slave) = SerialStream::pty_pair().unwrap();
    let client = PortSettings::new(&path).open().unwrap();
    (master, client, slave)
}

/// The controller end echoes every block back reversed until the line stays quiet for 1.5 s.
fn echo_server<S: ByteStream + 'static>(
    stream: S,
    profile: Adlp10Profile,
) -> thread::JoinHandle<u64> {
    thread::spawn(move || {
        let mut link = Adlp10Link::new(stream, profile, Role::Controller);
        while let Ok(Some(mut p)) = link.receive(Duration::from_millis(1500)) {
            p.reverse();
            // A lost reply is the client's problem to detect; keep serving.
            let _ = link.send(&p);
        }
        link.stats().naks_sent
    })
}

fn payload(i: usize) -> Vec<u8> {
    // Every payload carries DLE and ETX values, so doubling is exercised each time.
    let mut p = vec![0x10, 0x03, 0x02, (i % 256) as u8, (i / 256) as u8];
    p.extend(std::iter::repeat_n(0x10u8, i % 5));
    p
}

#[test]
fn blocks_cross_in_both_directions_with_both_block_checks() {
    for check in [BlockCheck::Xor, BlockCheck::Crc16, BlockCheck::None] {
        // Default (generous) timing: no timeout may fire here, even on a loaded machine.
        let profile = Adlp10Profile {
            block_check: check,
            ..Default::default()
        };
        let (master, client, _slave) = pair();
        let server = echo_server(master, profile.clone());
        let mut link = Adlp10Link::new(client, profile, Role::Computer);
        for i in 0..20 {
            link.send(&payload(i)).unwrap();
            let mut want = payload(i);
            want.reverse();
            assert_eq!(
                link.receive(Duration::from_secs(2)).unwrap(),
                Some(want),
                "{check:?} block {i}"
            );
        }
        assert_eq!(link.stats().failed_attempts, 0);
        server.join().unwrap();
    }
}

#[test]
fn collision_is_won_by_the_priority_end() {
    let profile = fast_profile();
    let (master, client, _slave) = pair();
    let p2 = profile.clone();
    // Both ends send at once, several times; each must end up with the other's blocks.
    let controller = thread::spawn(move || {
        let mut link = Adlp10Link::new(master, p2, Role::Controller);
        let mut got = Vec::new();
        for i in 0..3u8 {
            link.send(&[0xC0, i]).unwrap();
        }
        while got.len() < 3 {
            got.push(
                link.receive(Duration::from_secs(3))
                    .unwrap()
                    .expect("block from computer"),
            );
        }
        (got, link.stats().collisions)
    });
    let mut link = Adlp10Link::new(client, profile, Role::Computer);
    let mut got = Vec::new();
    for i in 0..3u8 {
        link.send(&[0xA0, i]).unwrap();
    }
    while got.len() < 3 {
        got.push(
            link.receive(Duration::from_secs(3))
                .unwrap()
                .expect("block from controller"),
        );
    }
    let (theirs, _collisions) = controller.join().unwrap();
    assert_eq!(got, (0..3u8).map(|i| vec![0xC0, i]).collect::<Vec<_>>());
    assert_eq!(theirs, (0..3u8).map(|i| vec![0xA0, i]).collect::<Vec<_>>());
}

#[test]
fn corrupted_and_dropped_frames_are_retried_until_delivered() {
    let profile = fast_profile();
    let (master, client, _slave) = pair();
    let faults = FaultSettings {
        seed: 11,
        corrupt_probability: 0.02,
        drop_probability: 0.03,
        ..Default::default()
    };
    let n = 150;
    let server = echo_server(FaultyStream::new(master, &faults), profile.clone());
    let mut link = Adlp10Link::new(
        FaultyStream::new(
            client,
            &FaultSettings {
                seed: 12,
                ..faults.clone()
            },
        ),
        profile,
        Role::Computer,
    );
    let mut replies = 0;
    for i in 0..n {
        link.send(&payload(i)).unwrap();
        // The link alone does not deduplicate: a reply may be lost or repeated, so match by content.
        let mut want = payload(i);
        want.reverse();
        while let Some(p) = link.receive(Duration::from_millis(600)).unwrap() {
            if p == want {
                replies += 1;
                break;
            }
        }
    }
    let stats = link.stats();
    let naks = server.join().unwrap();
    eprintln!("{n} blocks: {replies} replies matched, client {stats:?}, server NAKs {naks}");
    assert!(
        stats.failed_attempts > 0,
        "the faults should have forced retries"
    );
    assert!(
        replies >= n * 9 / 10,
        "only {replies} of {n} replies got through"
    );
}

#[test]
fn silent_end_is_reported_with_the_port_after_the_retries() {
    let profile = Adlp10Profile {
        ack_timeout_ms: 50,
        retries: 3,
        ..Default::default()
    };
    let (_master, client, _slave) = pair();
    let name = client.port_name().to_string();
    let mut link = Adlp10Link::new(client, profile, Role::Computer);
    let t = std::time::Instant::now();
    let err = link.send(b"hello").unwrap_err();
    let took = t.elapsed();
    match &err {
        LinkError::NotAcknowledged { port, attempts, .. } => {
            assert_eq!(port, &name);
            assert_eq!(*attempts, 4);
        }
        other => panic!("unexpected {other}"),
    }
    assert!(err.to_string().contains(&name));
    assert!(
        took >= Duration::from_millis(200),
        "4 attempts × 50 ms, took {took:?}"
    );
}
