//! Command packets (`…CT`, client to tracker) and their ids.

use crate::params::{
    AngleUnit, CoordinateSystem, Environment, HumidityUnit, LengthUnit, MeasMode, PressureUnit,
    StationaryMode, TemperatureUnit, Units,
};
use crate::wire::{PacketError, Reader, Writer, code_enum, expect_len, header};

/// `ES_DT_Command`: the data type of commands and of their answers.
pub const DT_COMMAND: u32 = 0;

code_enum! {
    /// `ES_Command`: the commands robcal sends.
    pub enum CommandId {
        SetUnits = 5,
        Initialize = 7,
        SetEnvironmentParams = 20,
        SetMeasurementMode = 24,
        SetCoordinateSystemType = 26,
        SetStationaryModeParams = 28,
        StartMeasurement = 49,
        GoPosition = 55,
        FindReflector = 63,
        GoAndMeasure = 135,
    }
}

/// A command packet. Positions are in the tracker's frame and in the units set (mm).
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// `InitializeCT`: home the axes and set the interferometer.
    Initialize,
    /// `SetUnitsCT`.
    SetUnits(Units),
    /// `SetCoordinateSystemTypeCT`.
    SetCoordinateSystemType(CoordinateSystem),
    /// `SetEnvironmentParamsCT` (°C, mbar, % in the units set).
    SetEnvironmentParams(Environment),
    /// `SetMeasurementModeCT`.
    SetMeasurementMode(MeasMode),
    /// `SetStationaryModeParamsCT`.
    SetStationaryModeParams(StationaryMode),
    /// `FindReflectorCT`: search for a reflector about `approx_distance` away (mm).
    FindReflector {
        /// Approximate distance of the reflector (mm).
        approx_distance: f64,
    },
    /// `GoPositionCT`: point the beam at a position (mm).
    GoPosition {
        /// Where to point (mm).
        position: [f64; 3],
        /// Set the distance with the ADM there (`bUseADM`).
        use_adm: bool,
    },
    /// `StartMeasurementCT`: one measurement in the current mode.
    StartMeasurement,
    /// `GoAndMeasureCT`: point at a position (mm) and measure there.
    GoAndMeasure {
        /// Where to point (mm).
        position: [f64; 3],
    },
}

impl Command {
    /// The command's id.
    pub fn id(&self) -> CommandId {
        match self {
            Command::Initialize => CommandId::Initialize,
            Command::SetUnits(_) => CommandId::SetUnits,
            Command::SetCoordinateSystemType(_) => CommandId::SetCoordinateSystemType,
            Command::SetEnvironmentParams(_) => CommandId::SetEnvironmentParams,
            Command::SetMeasurementMode(_) => CommandId::SetMeasurementMode,
            Command::SetStationaryModeParams(_) => CommandId::SetStationaryModeParams,
            Command::FindReflector { .. } => CommandId::FindReflector,
            Command::GoPosition { .. } => CommandId::GoPosition,
            Command::StartMeasurement => CommandId::StartMeasurement,
            Command::GoAndMeasure { .. } => CommandId::GoAndMeasure,
        }
    }

    /// The packet's bytes.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = Writer::packet(DT_COMMAND);
        w.u32(self.id().code());
        match self {
            Command::Initialize | Command::StartMeasurement => {}
            Command::SetUnits(u) => {
                w.u32(u.length.code());
                w.u32(u.angle.code());
                w.u32(u.temperature.code());
                w.u32(u.pressure.code());
                w.u32(u.humidity.code());
            }
            Command::SetCoordinateSystemType(c) => w.u32(c.code()),
            Command::SetEnvironmentParams(e) => {
                w.f64s(&[e.temperature_c, e.pressure_mbar, e.humidity_percent])
            }
            Command::SetMeasurementMode(m) => w.u32(m.code()),
            Command::SetStationaryModeParams(s) => {
                w.u32(s.measure_time_ms);
                w.bool(s.use_adm);
            }
            Command::FindReflector { approx_distance } => w.f64(*approx_distance),
            Command::GoPosition { position, use_adm } => {
                w.f64s(position);
                w.bool(*use_adm);
            }
            Command::GoAndMeasure { position } => w.f64s(position),
        }
        w.finish()
    }

    /// Packet size of each command (bytes).
    pub fn packet_len(id: CommandId) -> usize {
        12 + match id {
            CommandId::Initialize | CommandId::StartMeasurement => 0,
            CommandId::SetUnits => 20,
            CommandId::SetCoordinateSystemType | CommandId::SetMeasurementMode => 4,
            CommandId::SetEnvironmentParams | CommandId::GoAndMeasure => 24,
            CommandId::SetStationaryModeParams | CommandId::FindReflector => 8,
            CommandId::GoPosition => 28,
        }
    }

    /// Decodes one whole command packet.
    pub fn decode(bytes: &[u8]) -> Result<Command, PacketError> {
        let data_type = header(bytes)?;
        if data_type != DT_COMMAND {
            return Err(PacketError::new(
                4,
                format!("packet type {DT_COMMAND} (ES_DT_Command)"),
                data_type.to_string(),
            ));
        }
        let mut r = Reader::new(bytes);
        r.u32("packet size")?;
        r.u32("packet type")?;
        let id = r.code("command", CommandId::from_code, &CommandId::expected())?;
        expect_len(bytes, Self::packet_len(id), &format!("command {id:?}"))?;
        let command = match id {
            CommandId::Initialize => Command::Initialize,
            CommandId::StartMeasurement => Command::StartMeasurement,
            CommandId::SetUnits => Command::SetUnits(Units {
                length: r.code(
                    "length unit",
                    LengthUnit::from_code,
                    &LengthUnit::expected(),
                )?,
                angle: r.code("angle unit", AngleUnit::from_code, &AngleUnit::expected())?,
                temperature: r.code(
                    "temperature unit",
                    TemperatureUnit::from_code,
                    &TemperatureUnit::expected(),
                )?,
                pressure: r.code(
                    "pressure unit",
                    PressureUnit::from_code,
                    &PressureUnit::expected(),
                )?,
                humidity: r.code(
                    "humidity unit",
                    HumidityUnit::from_code,
                    &HumidityUnit::expected(),
                )?,
            }),
            CommandId::SetCoordinateSystemType => Command::SetCoordinateSystemType(r.code(
                "coordinate system type",
                CoordinateSystem::from_code,
                &CoordinateSystem::expected(),
            )?),
            CommandId::SetEnvironmentParams => Command::SetEnvironmentParams(Environment {
                temperature_c: r.f64("temperature")?,
                pressure_mbar: r.f64("pressure")?,
                humidity_percent: r.f64("humidity")?,
            }),
            CommandId::SetMeasurementMode => Command::SetMeasurementMode(r.code(
                "measurement mode",
                MeasMode::from_code,
                &MeasMode::expected(),
            )?),
            CommandId::SetStationaryModeParams => {
                Command::SetStationaryModeParams(StationaryMode {
                    measure_time_ms: r.u32("measurement time")?,
                    use_adm: r.bool("use ADM")?,
                })
            }
            CommandId::FindReflector => Command::FindReflector {
                approx_distance: r.f64("approximate distance")?,
            },
            CommandId::GoPosition => Command::GoPosition {
                position: r.f64s("position")?,
                use_adm: r.bool("use ADM")?,
            },
            CommandId::GoAndMeasure => Command::GoAndMeasure {
                position: r.f64s("position")?,
            },
        };
        debug_assert_eq!(r.offset(), bytes.len());
        Ok(command)
    }
}
