//! ARAP codec properties: round trips over arbitrary profiles, arbitrary bytes never panic.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use proptest::prelude::*;
use robcal_irb2000_link::arap::{
    ArapCodec, ArapProfile, ByteOrder, MessageKind, NumberFormat, Reply, ReplyBody, Request,
    StatusReport,
};

fn order() -> impl Strategy<Value = ByteOrder> {
    prop_oneof![Just(ByteOrder::Big), Just(ByteOrder::Little)]
}

/// Profiles whose formats carry at least ±1000 deg, ±10 m and a unit quaternion.
fn profile() -> impl Strategy<Value = ArapProfile> {
    (
        order(),
        prop_oneof![Just(4u8), Just(8u8)],
        prop_oneof![Just(0.001), Just(0.01), Just(1e-4)],
        prop_oneof![Just(0.125), Just(0.01), Just(0.001)],
        1usize..=8,
    )
        .prop_map(
            |(byte_order, width, joint_scale, pos_scale, joints)| ArapProfile {
                joint_count: joints,
                byte_order,
                joint: NumberFormat {
                    width,
                    scale: joint_scale,
                },
                position: NumberFormat {
                    width,
                    scale: pos_scale,
                },
                quaternion: NumberFormat { width, scale: 1e-9 },
                ..Default::default()
            },
        )
}

fn pose() -> impl Strategy<Value = Isometry3<f64>> {
    (
        -1e4..1e4f64,
        -1e4..1e4f64,
        -1e4..1e4f64,
        -3.1..3.1f64,
        -1.5..1.5f64,
        -3.1..3.1f64,
    )
        .prop_map(|(x, y, z, r, p, w)| {
            Isometry3::from_parts(
                Translation3::new(x, y, z),
                UnitQuaternion::from_euler_angles(r, p, w),
            )
        })
}

fn joints(n: usize) -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec((-1000.0..1000.0f64).prop_map(f64::to_radians), n)
}

fn close_pose(a: &Isometry3<f64>, b: &Isometry3<f64>, step: f64) -> bool {
    (a.translation.vector - b.translation.vector).abs().max() <= step / 2.0 + 1e-9
        && a.rotation.angle_to(&b.rotation) < 1e-7
}

fn close_joints(a: &[f64], b: &[f64], step_deg: f64) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs().to_degrees() <= step_deg / 2.0 + 1e-9)
}

proptest! {
    #![proptest_config(ProptestConfig { failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn requests_round_trip(p in profile(), seq in any::<u8>(), which in 0..5usize, target in pose(), q in joints(8)) {
        let codec = ArapCodec::new(p.clone());
        let q = q[..p.joint_count].to_vec();
        let request = match which {
            0 => Request::ReadJoints,
            1 => Request::ReadTcp,
            2 => Request::ReadStatus,
            3 => Request::MoveJoints(q.clone()),
            _ => Request::MoveLinear(target),
        };
        let bytes = codec.encode_request(seq, &request).unwrap();
        let (s, back) = codec.decode_request(&bytes).unwrap();
        prop_assert_eq!(s, seq);
        match (&request, &back) {
            (Request::MoveJoints(a), Request::MoveJoints(b)) => prop_assert!(close_joints(a, b, p.joint.scale)),
            (Request::MoveLinear(a), Request::MoveLinear(b)) => prop_assert!(close_pose(a, b, p.position.scale)),
            _ => prop_assert_eq!(&request, &back),
        }
        // What was decoded encodes to the same bytes: the wire form is a fixed point (poses up
        // to a last-bit rounding of the re-normalised quaternion).
        let again = codec.encode_request(seq, &back).unwrap();
        if let Request::MoveLinear(b) = &back {
            let (_, Request::MoveLinear(c)) = codec.decode_request(&again).unwrap() else { unreachable!() };
            prop_assert!(close_pose(b, &c, 1e-9));
        } else {
            prop_assert_eq!(again, bytes);
        }
    }

    #[test]
    fn replies_round_trip(p in profile(), seq in any::<u8>(), which in 0..6usize, tcp in pose(), q in joints(8),
                          ready in any::<bool>(), errors in proptest::collection::vec(1u16.., 0..20), code in 1u16..) {
        let codec = ArapCodec::new(p.clone());
        let q = q[..p.joint_count].to_vec();
        let reply = match which {
            0 => Reply { kind: MessageKind::ReadJoints, body: ReplyBody::Joints(q) },
            1 => Reply { kind: MessageKind::ReadTcp, body: ReplyBody::Tcp(tcp) },
            2 => Reply { kind: MessageKind::MoveJoints, body: ReplyBody::Done },
            3 => Reply { kind: MessageKind::MoveLinear, body: ReplyBody::Done },
            4 => Reply { kind: MessageKind::ReadStatus, body: ReplyBody::Status(StatusReport { ready, errors }) },
            _ => Reply { kind: MessageKind::ReadTcp, body: ReplyBody::Rejected(code) },
        };
        let bytes = codec.encode_reply(seq, &reply).unwrap();
        let (s, back) = codec.decode_reply(&bytes).unwrap();
        prop_assert_eq!(s, seq);
        prop_assert_eq!(back.kind, reply.kind);
        match (&reply.body, &back.body) {
            (ReplyBody::Joints(a), ReplyBody::Joints(b)) => prop_assert!(close_joints(a, b, p.joint.scale)),
            (ReplyBody::Tcp(a), ReplyBody::Tcp(b)) => prop_assert!(close_pose(a, b, p.position.scale)),
            _ => prop_assert_eq!(&reply, &back),
        }
        let again = codec.encode_reply(seq, &back).unwrap();
        if let ReplyBody::Tcp(b) = &back.body {
            let (_, Reply { body: ReplyBody::Tcp(c), .. }) = codec.decode_reply(&again).unwrap() else { unreachable!() };
            prop_assert!(close_pose(b, &c, 1e-9));
        } else {
            prop_assert_eq!(again, bytes);
        }
    }

    #[test]
    fn arbitrary_bytes_never_panic(p in profile(), bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
        let codec = ArapCodec::new(p);
        let _ = codec.decode_request(&bytes);
        let _ = codec.decode_reply(&bytes);
    }

    #[test]
    fn out_of_range_values_are_errors_not_panics(v in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(1e300), Just(-1e300)]) {
        let codec = ArapCodec::new(ArapProfile::default());
        prop_assert!(codec.encode_request(0, &Request::MoveJoints(vec![v; 6])).is_err());
        let pose = Isometry3::translation(v, 0.0, 0.0);
        prop_assert!(codec.encode_request(0, &Request::MoveLinear(pose)).is_err());
    }
}
