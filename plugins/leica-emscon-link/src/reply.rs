//! What the tracker sends: command answers (`…RT`), errors, results and status changes.

use crate::command::{CommandId, DT_COMMAND};
use crate::params::MeasMode;
use crate::status::ResultStatus;
use crate::wire::{PacketError, Reader, Writer, expect_len, header};

/// `ES_DT_Error`.
pub const DT_ERROR: u32 = 1;
/// `ES_DT_SingleMeasResult`.
pub const DT_SINGLE_MEAS_RESULT: u32 = 2;
/// `ES_DT_StationaryProbeMeasResult`.
pub const DT_STATIONARY_PROBE_MEAS_RESULT: u32 = 4;
/// `ES_DT_ReflectorPosResult`.
pub const DT_REFLECTOR_POS_RESULT: u32 = 7;
/// `ES_DT_SystemStatusChange`.
pub const DT_SYSTEM_STATUS_CHANGE: u32 = 8;

/// `SingleMeasResultT`: a 3-DoF stationary result (156 bytes). Lengths in mm, angles in deg,
/// air in °C, mbar and % as set with `SetUnits`.
#[derive(Debug, Clone, PartialEq)]
pub struct SingleMeasResult {
    /// Status of the result.
    pub status: ResultStatus,
    /// Mode it was measured in.
    pub meas_mode: MeasMode,
    /// Measured in try mode.
    pub try_mode: bool,
    /// Reflector position (mm).
    pub position: [f64; 3],
    /// Standard deviations of the averaging, per coordinate (mm).
    pub std: [f64; 3],
    /// Total standard deviation of the averaging (mm).
    pub std_total: f64,
    /// Pointing errors (mm).
    pub pointing_error: [f64; 3],
    /// A-priori standard deviations from the tracker's accuracy model, per coordinate (mm).
    pub apriori_std: [f64; 3],
    /// A-priori total standard deviation (mm).
    pub apriori_std_total: f64,
    /// Air temperature used (°C).
    pub temperature: f64,
    /// Air pressure used (mbar).
    pub pressure: f64,
    /// Relative humidity used (%).
    pub humidity: f64,
}

/// `ProbeStationaryResultT`: a 6-DoF stationary result (376 bytes). Lengths in mm, angles in
/// deg; the quaternion is (q0, q1, q2, q3) with q0 the scalar part.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeStationaryResult {
    /// Status of the result.
    pub status: ResultStatus,
    /// Mode it was measured in.
    pub meas_mode: MeasMode,
    /// Measured in try mode.
    pub try_mode: bool,
    /// `ES_TriggerStatus` of the probe button.
    pub trigger_status: u32,
    /// `lRotationStatus` bit field.
    pub rotation_status: i32,
    /// Internal probe id.
    pub probe_id: i32,
    /// Field number.
    pub field_number: i32,
    /// `ES_MeasurementTipStatus`.
    pub tip_status: u32,
    /// Internal tip adapter id.
    pub tip_adapter_id: i32,
    /// Tip adapter interface.
    pub tip_adapter_interface: i32,
    /// Tip position (mm).
    pub position: [f64; 3],
    /// Position standard deviations: x, y, z, total (mm).
    pub std_position: [f64; 4],
    /// Position covariances 12, 13, 23 (mm²).
    pub covar_position: [f64; 3],
    /// A-priori position standard deviations: x, y, z, total (mm).
    pub apriori_std_position: [f64; 4],
    /// A-priori position covariances 12, 13, 23 (mm²).
    pub apriori_covar_position: [f64; 3],
    /// Orientation quaternion q0 (scalar), q1, q2, q3.
    pub quaternion: [f64; 4],
    /// Orientation as rotation angles X, Y, Z (deg).
    pub rotation_angles: [f64; 3],
    /// Rotation-angle standard deviations: X, Y, Z, total (deg).
    pub std_rotation: [f64; 4],
    /// Rotation-angle covariances XY, XZ, YZ (deg²).
    pub covar_rotation: [f64; 3],
    /// A-priori rotation-angle standard deviations: X, Y, Z, total (deg).
    pub apriori_std_rotation: [f64; 4],
    /// A-priori rotation-angle covariances XY, XZ, YZ (deg²).
    pub apriori_covar_rotation: [f64; 3],
    /// Air temperature used (°C).
    pub temperature: f64,
    /// Air pressure used (mbar).
    pub pressure: f64,
    /// Relative humidity used (%).
    pub humidity: f64,
}

/// A packet from the tracker.
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    /// `BasicCommandRT` (type `ES_DT_Command`): the answer to a command without payload.
    Answer {
        /// The command answered.
        command: CommandId,
        /// Its status.
        status: ResultStatus,
    },
    /// `ErrorResponseT` (type `ES_DT_Error`). The command code is kept raw: the server may name
    /// a command robcal never sends.
    Error {
        /// Code of the command that failed.
        command: u32,
        /// Why.
        status: ResultStatus,
    },
    /// A 3-DoF stationary result.
    SingleMeasResult(SingleMeasResult),
    /// A 6-DoF stationary result.
    ProbeStationaryResult(Box<ProbeStationaryResult>),
    /// `ReflectorPosResultT`: the position of a locked-on reflector, sent unasked when enabled (mm).
    ReflectorPosition {
        /// Its status.
        status: ResultStatus,
        /// Position (mm).
        position: [f64; 3],
    },
    /// `SystemStatusChangeT`: an `ES_SystemStatusChange` code, sent unasked.
    SystemStatusChange(u32),
}

/// Packet sizes (bytes).
pub const ANSWER_LEN: usize = 16;
/// `SingleMeasResultT`.
pub const SINGLE_MEAS_RESULT_LEN: usize = 156;
/// `ProbeStationaryResultT`.
pub const PROBE_STATIONARY_RESULT_LEN: usize = 376;
/// `ReflectorPosResultT`.
pub const REFLECTOR_POS_RESULT_LEN: usize = 36;
/// `SystemStatusChangeT`.
pub const SYSTEM_STATUS_CHANGE_LEN: usize = 12;

impl Reply {
    /// The packet's bytes.
    pub fn encode(&self) -> Vec<u8> {
        match self {
            Reply::Answer { command, status } => {
                let mut w = Writer::packet(DT_COMMAND);
                w.u32(command.code());
                w.u32(status.0);
                w.finish()
            }
            Reply::Error { command, status } => {
                let mut w = Writer::packet(DT_ERROR);
                w.u32(*command);
                w.u32(status.0);
                w.finish()
            }
            Reply::SingleMeasResult(m) => {
                let mut w = Writer::packet(DT_SINGLE_MEAS_RESULT);
                w.u32(m.status.0);
                w.u32(m.meas_mode.code());
                w.bool(m.try_mode);
                w.f64s(&m.position);
                w.f64s(&m.std);
                w.f64(m.std_total);
                w.f64s(&m.pointing_error);
                w.f64s(&m.apriori_std);
                w.f64(m.apriori_std_total);
                w.f64s(&[m.temperature, m.pressure, m.humidity]);
                w.finish()
            }
            Reply::ProbeStationaryResult(m) => {
                let mut w = Writer::packet(DT_STATIONARY_PROBE_MEAS_RESULT);
                w.u32(m.status.0);
                w.u32(m.meas_mode.code());
                w.bool(m.try_mode);
                w.u32(m.trigger_status);
                w.i32(m.rotation_status);
                w.i32(m.probe_id);
                w.i32(m.field_number);
                w.u32(m.tip_status);
                w.i32(m.tip_adapter_id);
                w.i32(m.tip_adapter_interface);
                w.f64s(&m.position);
                w.f64s(&m.std_position);
                w.f64s(&m.covar_position);
                w.f64s(&m.apriori_std_position);
                w.f64s(&m.apriori_covar_position);
                w.f64s(&m.quaternion);
                w.f64s(&m.rotation_angles);
                w.f64s(&m.std_rotation);
                w.f64s(&m.covar_rotation);
                w.f64s(&m.apriori_std_rotation);
                w.f64s(&m.apriori_covar_rotation);
                w.f64s(&[m.temperature, m.pressure, m.humidity]);
                w.finish()
            }
            Reply::ReflectorPosition { status, position } => {
                let mut w = Writer::packet(DT_REFLECTOR_POS_RESULT);
                w.u32(status.0);
                w.f64s(position);
                w.finish()
            }
            Reply::SystemStatusChange(code) => {
                let mut w = Writer::packet(DT_SYSTEM_STATUS_CHANGE);
                w.u32(*code);
                w.finish()
            }
        }
    }

    /// Decodes one whole packet from the tracker.
    pub fn decode(bytes: &[u8]) -> Result<Reply, PacketError> {
        let data_type = header(bytes)?;
        let mut r = Reader::new(bytes);
        r.u32("packet size")?;
        r.u32("packet type")?;
        let reply = match data_type {
            DT_COMMAND => {
                expect_len(bytes, ANSWER_LEN, "a command answer (type 0)")?;
                Reply::Answer {
                    command: r.code("command", CommandId::from_code, &CommandId::expected())?,
                    status: ResultStatus(r.u32("status")?),
                }
            }
            DT_ERROR => {
                expect_len(bytes, ANSWER_LEN, "an error response (type 1)")?;
                Reply::Error {
                    command: r.u32("command")?,
                    status: ResultStatus(r.u32("status")?),
                }
            }
            DT_SINGLE_MEAS_RESULT => {
                expect_len(
                    bytes,
                    SINGLE_MEAS_RESULT_LEN,
                    "a single-measurement result (type 2)",
                )?;
                Reply::SingleMeasResult(SingleMeasResult {
                    status: ResultStatus(r.u32("status")?),
                    meas_mode: r.code(
                        "measurement mode",
                        MeasMode::from_code,
                        &MeasMode::expected(),
                    )?,
                    try_mode: r.bool("try mode")?,
                    position: r.f64s("position")?,
                    std: r.f64s("standard deviation")?,
                    std_total: r.f64("total standard deviation")?,
                    pointing_error: r.f64s("pointing error")?,
                    apriori_std: r.f64s("a-priori standard deviation")?,
                    apriori_std_total: r.f64("a-priori total standard deviation")?,
                    temperature: r.f64("temperature")?,
                    pressure: r.f64("pressure")?,
                    humidity: r.f64("humidity")?,
                })
            }
            DT_STATIONARY_PROBE_MEAS_RESULT => {
                expect_len(
                    bytes,
                    PROBE_STATIONARY_RESULT_LEN,
                    "a 6-DoF stationary result (type 4)",
                )?;
                Reply::ProbeStationaryResult(Box::new(ProbeStationaryResult {
                    status: ResultStatus(r.u32("status")?),
                    meas_mode: r.code(
                        "measurement mode",
                        MeasMode::from_code,
                        &MeasMode::expected(),
                    )?,
                    try_mode: r.bool("try mode")?,
                    trigger_status: r.u32("trigger status")?,
                    rotation_status: r.i32("rotation status")?,
                    probe_id: r.i32("probe id")?,
                    field_number: r.i32("field number")?,
                    tip_status: r.u32("tip status")?,
                    tip_adapter_id: r.i32("tip adapter id")?,
                    tip_adapter_interface: r.i32("tip adapter interface")?,
                    position: r.f64s("position")?,
                    std_position: r.f64s("position standard deviation")?,
                    covar_position: r.f64s("position covariance")?,
                    apriori_std_position: r.f64s("a-priori position standard deviation")?,
                    apriori_covar_position: r.f64s("a-priori position covariance")?,
                    quaternion: r.f64s("quaternion")?,
                    rotation_angles: r.f64s("rotation angle")?,
                    std_rotation: r.f64s("rotation standard deviation")?,
                    covar_rotation: r.f64s("rotation covariance")?,
                    apriori_std_rotation: r.f64s("a-priori rotation standard deviation")?,
                    apriori_covar_rotation: r.f64s("a-priori rotation covariance")?,
                    temperature: r.f64("temperature")?,
                    pressure: r.f64("pressure")?,
                    humidity: r.f64("humidity")?,
                }))
            }
            DT_REFLECTOR_POS_RESULT => {
                expect_len(
                    bytes,
                    REFLECTOR_POS_RESULT_LEN,
                    "a reflector position (type 7)",
                )?;
                Reply::ReflectorPosition {
                    status: ResultStatus(r.u32("status")?),
                    position: r.f64s("position")?,
                }
            }
            DT_SYSTEM_STATUS_CHANGE => {
                expect_len(
                    bytes,
                    SYSTEM_STATUS_CHANGE_LEN,
                    "a system status change (type 8)",
                )?;
                Reply::SystemStatusChange(r.u32("system status change")?)
            }
            other => {
                return Err(PacketError::new(
                    4,
                    "packet type 0, 1, 2, 4, 7 or 8 (command answer, error, single result, \
                     6-DoF result, reflector position, status change)",
                    other.to_string(),
                ));
            }
        };
        debug_assert_eq!(r.offset(), bytes.len());
        Ok(reply)
    }
}
