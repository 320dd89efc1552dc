//! ROMER record codec properties: round trips over arbitrary formats, arbitrary bytes never panic.

use nalgebra::Point3;
use proptest::prelude::*;
use robcal_romer_link::{
    AngleUnit, Checksum, Field, LengthUnit, RecordCodec, RecordFormat, RomerRecord,
};

fn format() -> impl Strategy<Value = RecordFormat> {
    (
        any::<bool>(),
        any::<bool>(),
        prop_oneof![Just(" "), Just(","), Just(";"), Just("\t"), Just(" , ")],
        prop_oneof![Just("\r\n"), Just("\n"), Just("\r")],
        2usize..7,
        prop_oneof![Just(LengthUnit::Mm), Just(LengthUnit::In)],
        prop_oneof![Just(AngleUnit::Deg), Just(AngleUnit::Rad)],
        prop_oneof![
            Just(Checksum::None),
            Just(Checksum::Xor),
            Just(Checksum::Crc16)
        ],
        any::<proptest::sample::Index>(),
    )
        .prop_map(
            |(angles, button, sep, term, decimals, length_unit, angle_unit, checksum, at)| {
                let mut fields = vec![Field::X, Field::Y, Field::Z];
                if angles {
                    fields.extend([Field::A, Field::B, Field::C]);
                }
                if button {
                    // The button field anywhere in the record.
                    let i = at.index(fields.len() + 1);
                    fields.insert(i, Field::Button);
                }
                RecordFormat {
                    fields,
                    separator: sep.into(),
                    terminator: term.into(),
                    decimals,
                    length_unit,
                    angle_unit,
                    checksum,
                    ..Default::default()
                }
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig { failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn records_round_trip(f in format(), xyz in proptest::array::uniform3(-5000.0..5000.0f64),
                          abc in proptest::array::uniform3(-3.0..3.0f64), pressed in any::<bool>()) {
        f.validate().unwrap();
        let codec = RecordCodec::new(f.clone());
        let r = RomerRecord {
            position: Point3::from(xyz),
            angles: f.has_angles().then_some(abc),
            button: f.has_button().then_some(pressed),
        };
        let bytes = codec.encode(&r).unwrap();
        prop_assert!(bytes.ends_with(f.terminator.as_bytes()));
        let body = &bytes[..bytes.len() - f.terminator.len()];
        let back = codec.decode(body).unwrap();
        let half = 0.5 * 10f64.powi(-(f.decimals as i32));
        prop_assert!((back.position - r.position).abs().max() <= half * f.length_unit.mm() + 1e-9);
        if let (Some(a), Some(b)) = (r.angles, back.angles) {
            for i in 0..3 {
                prop_assert!((a[i] - b[i]).abs() <= half * f.angle_unit.rad() + 1e-12);
            }
        }
        prop_assert_eq!(back.angles.is_some(), r.angles.is_some());
        prop_assert_eq!(back.button, r.button);
        // The decoded record is a fixed point of the wire form.
        prop_assert_eq!(codec.encode(&back).unwrap(), bytes);
    }

    #[test]
    fn arbitrary_bytes_never_panic(f in format(), bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        let _ = RecordCodec::new(f).decode(&bytes);
    }

    #[test]
    fn arbitrary_text_never_panics(f in format(), text in "[0-9 .,;*+eE\\-A-F\t]{0,120}") {
        let _ = RecordCodec::new(f).decode(text.as_bytes());
    }
}
