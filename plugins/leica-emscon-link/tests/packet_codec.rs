//! Round trips of every packet used, their sizes, decoding errors, and arbitrary bytes.

use proptest::prelude::*;
use robcal_leica_emscon_link::*;

fn commands() -> Vec<Command> {
    vec![
        Command::Initialize,
        Command::SetUnits(Units::ROBCAL),
        Command::SetUnits(Units {
            length: LengthUnit::Inch,
            angle: AngleUnit::Gon,
            temperature: TemperatureUnit::Fahrenheit,
            pressure: PressureUnit::InHg,
            humidity: HumidityUnit::RelativeHumidity,
        }),
        Command::SetCoordinateSystemType(CoordinateSystem::Rhr),
        Command::SetEnvironmentParams(Environment {
            temperature_c: 21.5,
            pressure_mbar: 998.0,
            humidity_percent: 40.0,
        }),
        Command::SetMeasurementMode(MeasMode::SixDofStationary),
        Command::SetStationaryModeParams(StationaryMode {
            measure_time_ms: 2500,
            use_adm: true,
        }),
        Command::FindReflector {
            approx_distance: 3456.5,
        },
        Command::GoPosition {
            position: [1.5, -2.25, 3000.0],
            use_adm: true,
        },
        Command::StartMeasurement,
        Command::GoAndMeasure {
            position: [-100.0, 200.0, 300.0],
        },
    ]
}

fn replies() -> Vec<Reply> {
    vec![
        Reply::Answer {
            command: CommandId::StartMeasurement,
            status: ResultStatus::NO_STATIONARY_RESULT,
        },
        Reply::Error {
            command: 49,
            status: ResultStatus::NOT_READY,
        },
        Reply::SingleMeasResult(SingleMeasResult {
            status: ResultStatus::ALL_OK,
            meas_mode: MeasMode::Stationary,
            try_mode: false,
            position: [1000.25, -20.5, 300.125],
            std: [0.001, 0.002, 0.003],
            std_total: 0.004,
            pointing_error: [0.0, 0.1, 0.2],
            apriori_std: [0.01, 0.02, 0.03],
            apriori_std_total: 0.04,
            temperature: 20.0,
            pressure: 1013.25,
            humidity: 50.0,
        }),
        Reply::ProbeStationaryResult(Box::new(ProbeStationaryResult {
            status: ResultStatus::ALL_OK,
            meas_mode: MeasMode::SixDofStationary,
            try_mode: true,
            trigger_status: 1,
            rotation_status: 0x0001_2345,
            probe_id: 7,
            field_number: 2,
            tip_status: 0,
            tip_adapter_id: 3,
            tip_adapter_interface: 4,
            position: [1.0, 2.0, 3.0],
            std_position: [0.1, 0.2, 0.3, 0.4],
            covar_position: [0.01, 0.02, 0.03],
            apriori_std_position: [0.5, 0.6, 0.7, 0.8],
            apriori_covar_position: [0.04, 0.05, 0.06],
            quaternion: [0.5, 0.5, 0.5, 0.5],
            rotation_angles: [10.0, 20.0, 30.0],
            std_rotation: [0.01, 0.02, 0.03, 0.04],
            covar_rotation: [0.001, 0.002, 0.003],
            apriori_std_rotation: [0.05, 0.06, 0.07, 0.08],
            apriori_covar_rotation: [0.004, 0.005, 0.006],
            temperature: 19.5,
            pressure: 1001.0,
            humidity: 33.0,
        })),
        Reply::ReflectorPosition {
            status: ResultStatus::ALL_OK,
            position: [4.0, 5.0, 6.0],
        },
        Reply::SystemStatusChange(27),
    ]
}

#[test]
fn every_command_round_trips_at_its_size() {
    for c in commands() {
        let bytes = c.encode();
        assert_eq!(bytes.len(), Command::packet_len(c.id()), "{c:?}");
        assert_eq!(
            u32::from_le_bytes(bytes[..4].try_into().unwrap()) as usize,
            bytes.len()
        );
        assert_eq!(Command::decode(&bytes).unwrap(), c);
    }
}

#[test]
fn every_reply_round_trips_at_its_size() {
    let sizes = [16, 16, 156, 376, 36, 12];
    for (r, size) in replies().into_iter().zip(sizes) {
        let bytes = r.encode();
        assert_eq!(bytes.len(), size, "{r:?}");
        assert_eq!(Reply::decode(&bytes).unwrap(), r);
    }
}

#[test]
fn layout_matches_the_c_structs() {
    // InitializeCT: lPacketSize 12, ES_DT_Command, ES_C_Initialize.
    assert_eq!(
        Command::Initialize.encode(),
        [12, 0, 0, 0, 0, 0, 0, 0, 7, 0, 0, 0]
    );
    // GoPositionCT: header, command 55, three doubles from byte 12, bUseADM at byte 36.
    let b = Command::GoPosition {
        position: [1.0, 2.0, 3.0],
        use_adm: true,
    }
    .encode();
    assert_eq!(&b[8..12], &55u32.to_le_bytes());
    assert_eq!(&b[12..20], &1.0f64.to_le_bytes());
    assert_eq!(&b[28..36], &3.0f64.to_le_bytes());
    assert_eq!(&b[36..40], &1u32.to_le_bytes());
    // SingleMeasResultT: status at 8, measMode 12, bIsTryMode 16, dVal1 at 20 (4-byte packing).
    let Reply::SingleMeasResult(m) = &replies()[2] else {
        unreachable!()
    };
    let b = Reply::SingleMeasResult(m.clone()).encode();
    assert_eq!(&b[4..8], &2u32.to_le_bytes());
    assert_eq!(&b[20..28], &1000.25f64.to_le_bytes());
    assert_eq!(&b[124..132], &0.04f64.to_le_bytes(), "dAprioriStdTotal");
    // ProbeStationaryResultT: dPosition1 at 48, dQuaternion0 at 48 + 17·8.
    let b = replies()[3].encode();
    assert_eq!(&b[48..56], &1.0f64.to_le_bytes());
    assert_eq!(&b[184..192], &0.5f64.to_le_bytes());
}

#[test]
fn errors_name_the_offset_and_what_was_expected() {
    let e = Reply::decode(&[1, 2, 3]).unwrap_err();
    assert_eq!(e.offset, 0);
    assert!(e.to_string().contains("8-byte packet header"), "{e}");

    let mut b = Command::Initialize.encode();
    b[0] = 40;
    let e = Command::decode(&b).unwrap_err();
    assert_eq!(e.offset, 0);
    assert!(e.to_string().contains("packet size 12"), "{e}");

    let mut b = Reply::SystemStatusChange(1).encode();
    b[4] = 99;
    let e = Reply::decode(&b).unwrap_err();
    assert_eq!((e.offset, e.found.as_str()), (4, "99"), "{e}");

    let mut b = Command::SetUnits(Units::ROBCAL).encode();
    b[16] = 9; // angle unit
    let e = Command::decode(&b).unwrap_err();
    assert_eq!(e.offset, 16);
    assert!(e.expected.contains("angle unit: one of 0, 1, 2"), "{e}");

    let mut b = replies()[2].encode();
    b[16] = 2; // bIsTryMode
    assert_eq!(Reply::decode(&b).unwrap_err().offset, 16);
    b[16] = 0;
    b[20..28].copy_from_slice(&f64::NAN.to_le_bytes());
    let e = Reply::decode(&b).unwrap_err();
    assert_eq!(e.offset, 20);
    assert!(e.expected.contains("finite"), "{e}");

    let b = Reply::Answer {
        command: CommandId::Initialize,
        status: ResultStatus::ALL_OK,
    }
    .encode();
    let e = Reply::decode(&b[..15]).unwrap_err();
    assert_eq!(e.offset, 0, "{e}");
    // A command answer (RT) is not a command (CT): same type, other layout.
    assert!(Command::decode(&b).is_err());
}

proptest! {
    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        if let Ok(r) = Reply::decode(&bytes) {
            prop_assert_eq!(r.encode(), bytes.clone());
        }
        if let Ok(c) = Command::decode(&bytes) {
            prop_assert_eq!(c.encode(), bytes);
        }
    }

    #[test]
    fn damaged_packets_never_panic(
        which in 0usize..17,
        at in any::<prop::sample::Index>(),
        byte in any::<u8>(),
        cut in any::<prop::sample::Index>(),
    ) {
        let all: Vec<Vec<u8>> = commands().iter().map(Command::encode)
            .chain(replies().iter().map(Reply::encode)).collect();
        let mut b = all[which].clone();
        let i = at.index(b.len());
        b[i] = byte;
        let _ = Reply::decode(&b);
        let _ = Command::decode(&b);
        let n = cut.index(b.len() + 1);
        let _ = Reply::decode(&b[..n]);
        let _ = Command::decode(&b[..n]);
    }
}
