//! `ES_ResultStatus`: the status of every answer, and the named errors robcal acts on.

/// An `ES_ResultStatus` code as the tracker sent it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ResultStatus(pub u32);

/// Codes and names of `ES_ResultStatus` (emScon TPI/SDK 3.6, public copies of
/// `ES_C_API_Def.h`). Codes above 10000 are `ES_API_ERROR_OFFSET + n`.
const NAMES: &[(u32, &str)] = &[
    (0, "AllOK"),
    (1, "ServerBusy"),
    (2, "NotImplemented"),
    (3, "WrongParameter"),
    (4, "WrongParameter1"),
    (5, "WrongParameter2"),
    (6, "WrongParameter3"),
    (7, "WrongParameter4"),
    (8, "WrongParameter5"),
    (9, "WrongParameter6"),
    (10, "WrongParameter7"),
    (11, "Parameter1OutOfRangeOK"),
    (12, "Parameter1OutOfRangeNOK"),
    (13, "Parameter2OutOfRangeOK"),
    (14, "Parameter2OutOfRangeNOK"),
    (15, "Parameter3OutOfRangeOK"),
    (16, "Parameter3OutOfRangeNOK"),
    (17, "Parameter4OutOfRangeOK"),
    (18, "Parameter4OutOfRangeNOK"),
    (19, "Parameter5OutOfRangeOK"),
    (20, "Parameter5OutOfRangeNOK"),
    (21, "Parameter6OutOfRangeOK"),
    (22, "Parameter6OutOfRangeNOK"),
    (23, "WrongCurrentReflector"),
    (26, "NoTPFound"),
    (27, "NoWeathermonitorFound"),
    (28, "NoLastMeasuredPoint"),
    (30, "NoAdm"),
    (35, "UsageConflict"),
    (36, "Unknown"),
    (37, "NoDistanceSet"),
    (38, "NoTrackerConnected"),
    (39, "TrackerNotInitialized"),
    (57, "MeteoDataOutOfRange"),
    (59, "InternalProcessActive"),
    (92, "6DModeNotAllowed"),
    (93, "Bad6DResult"),
    (98, "InvalidInputData"),
    (10004, "MeasurementStatusNotReady"),
    (10005, "ADMStartUpBusy"),
    (10009, "NoStationaryResult"),
    (10010, "SensorNotLeveled"),
    (10011, "MultiConnectionsNotAllowed"),
    (10012, "SensorNotWarmedUp"),
    (10013, "SensorNotStable"),
    (10014, "SystemNotReadyForMeasurement"),
];

impl ResultStatus {
    /// `ES_RS_AllOK`.
    pub const ALL_OK: ResultStatus = ResultStatus(0);
    /// `ES_RS_ServerBusy`: a command is still pending.
    pub const SERVER_BUSY: ResultStatus = ResultStatus(1);
    /// `ES_RS_NotImplemented`.
    pub const NOT_IMPLEMENTED: ResultStatus = ResultStatus(2);
    /// `ES_RS_TrackerNotInitialized`.
    pub const NOT_INITIALIZED: ResultStatus = ResultStatus(39);
    /// `ES_RS_6DModeNotAllowed`.
    pub const SIX_DOF_NOT_ALLOWED: ResultStatus = ResultStatus(92);
    /// `ES_RS_MeasurementStatusNotReady`: no reflector locked on (see [`TrackerError::ReflectorLost`]).
    pub const NOT_READY: ResultStatus = ResultStatus(10004);
    /// `ES_RS_NoStationaryResult`: the averaging did not complete (see [`TrackerError::BeamBroken`]).
    pub const NO_STATIONARY_RESULT: ResultStatus = ResultStatus(10009);

    /// `ES_RS_WrongParameter<n>` for parameter `n` (1–7).
    pub fn wrong_parameter(n: u32) -> ResultStatus {
        ResultStatus(3 + n.clamp(1, 7))
    }

    /// `ES_RS_Parameter<n>OutOfRangeNOK` for parameter `n` (1–6).
    pub fn out_of_range(n: u32) -> ResultStatus {
        ResultStatus(10 + 2 * n.clamp(1, 6))
    }

    /// `true` for `ES_RS_AllOK` and the "out of range but accepted" codes.
    pub fn is_ok(self) -> bool {
        self.0 == 0 || ((11..=21).contains(&self.0) && self.0 % 2 == 1)
    }

    /// Leica's name of the code, without the `ES_RS_` prefix, when it is one robcal knows.
    pub fn name(self) -> Option<&'static str> {
        NAMES.iter().find(|(c, _)| *c == self.0).map(|(_, n)| *n)
    }

    /// The named error of a status that is not OK.
    pub fn error(self) -> Option<TrackerError> {
        if self.is_ok() {
            return None;
        }
        Some(match self.0 {
            1 | 59 | 10005 => TrackerError::Busy(self),
            39 => TrackerError::NotInitialised,
            12 | 14 | 16 | 18 | 20 | 22 => TrackerError::OutOfRange {
                parameter: (self.0 - 10) / 2,
            },
            10004 => TrackerError::ReflectorLost,
            10009 => TrackerError::BeamBroken,
            10012..=10014 => TrackerError::NotStable(self),
            26 | 38 => TrackerError::NoTracker,
            93 => TrackerError::Bad6DResult,
            92 => TrackerError::SixDofNotAllowed,
            _ => TrackerError::Rejected(self),
        })
    }
}

impl std::fmt::Display for ResultStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.name() {
            Some(n) => write!(f, "{} (ES_RS_{n})", self.0),
            None => write!(f, "{} (unknown status)", self.0),
        }
    }
}

/// What went wrong, by the tracker's own status code.
///
/// The situations behind `ReflectorLost` and `BeamBroken` (which code the server answers when
/// no reflector is locked on, and when the beam breaks during averaging) are a
/// **reconstruction** to check against a capture; see `docs/tracker.md`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum TrackerError {
    /// The server is still busy with an earlier command (retry after a wait).
    #[error("tracker busy: {0}")]
    Busy(ResultStatus),
    /// The tracker has not been initialised (send Initialize).
    #[error("tracker not initialised (ES_RS_TrackerNotInitialized)")]
    NotInitialised,
    /// A parameter lies outside what the tracker accepts, e.g. a target beyond its range.
    #[error("parameter {parameter} out of range")]
    OutOfRange {
        /// Which parameter (1-based).
        parameter: u32,
    },
    /// No reflector is locked on: the beam was lost, or a search found nothing.
    #[error("reflector lost: no reflector locked on (ES_RS_MeasurementStatusNotReady)")]
    ReflectorLost,
    /// The beam broke while the tracker averaged.
    #[error("beam broken during the measurement (ES_RS_NoStationaryResult)")]
    BeamBroken,
    /// The sensor is warming up, not stable or not ready yet (retry after a wait).
    #[error("tracker not ready: {0}")]
    NotStable(ResultStatus),
    /// The server has no tracker connected.
    #[error("no tracker connected to the emScon server")]
    NoTracker,
    /// The 6-DoF probe gave no valid orientation.
    #[error("bad 6-DoF result (ES_RS_Bad6DResult)")]
    Bad6DResult,
    /// 6-DoF measurement is not possible with this tracker or probe.
    #[error("6-DoF mode not allowed (ES_RS_6DModeNotAllowed)")]
    SixDofNotAllowed,
    /// Any other refusal.
    #[error("command rejected: {0}")]
    Rejected(ResultStatus),
}

impl TrackerError {
    /// `true` when repeating the request may succeed (after a search for the reflector, or a
    /// wait).
    pub fn is_retryable(&self) -> bool {
        matches!(
            self,
            TrackerError::Busy(_)
                | TrackerError::ReflectorLost
                | TrackerError::BeamBroken
                | TrackerError::NotStable(_)
                | TrackerError::NotInitialised
                | TrackerError::Bad6DResult
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_map_to_named_errors() {
        assert_eq!(ResultStatus::ALL_OK.error(), None);
        assert_eq!(ResultStatus(13).error(), None, "out of range but accepted");
        assert_eq!(
            ResultStatus::SERVER_BUSY.error(),
            Some(TrackerError::Busy(ResultStatus(1)))
        );
        assert_eq!(
            ResultStatus::NOT_INITIALIZED.error(),
            Some(TrackerError::NotInitialised)
        );
        assert_eq!(
            ResultStatus::out_of_range(3).error(),
            Some(TrackerError::OutOfRange { parameter: 3 })
        );
        assert_eq!(
            ResultStatus::NOT_READY.error(),
            Some(TrackerError::ReflectorLost)
        );
        assert_eq!(
            ResultStatus::NO_STATIONARY_RESULT.error(),
            Some(TrackerError::BeamBroken)
        );
        assert_eq!(ResultStatus(38).error(), Some(TrackerError::NoTracker));
        assert!(!TrackerError::NoTracker.is_retryable());
        assert!(TrackerError::BeamBroken.is_retryable());
        assert_eq!(ResultStatus::wrong_parameter(2), ResultStatus(5));
    }

    #[test]
    fn display_names_the_code() {
        assert_eq!(
            ResultStatus(10009).to_string(),
            "10009 (ES_RS_NoStationaryResult)"
        );
        assert_eq!(ResultStatus(4242).to_string(), "4242 (unknown status)");
    }
}
