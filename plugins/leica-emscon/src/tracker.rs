//! `LeicaTracker`: the measuring side, a [`MeasurementDevice`] over emScon TCP/IP.

use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

use nalgebra::{Point3, Quaternion, UnitQuaternion};
use robcal_leica_emscon_link::{
    Command, CoordinateSystem, FrameError, MeasMode, PacketReader, PacketTrace, Reply,
    TrackerError, Units, write_packet,
};
use robcal_sdk::{Error, Measurement, MeasurementDevice, Result};

use crate::settings::LeicaTrackerSettings;

/// One reading of the tracker, in the tracker's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerReading {
    /// Reflector or probe-tip position (mm).
    pub position: Point3<f64>,
    /// Stated position σ (mm): the tracker's a-priori total σ, or the configured one.
    pub position_sigma: f64,
    /// Probe orientation and its stated σ per axis (deg), in 6-DoF mode.
    pub orientation: Option<(UnitQuaternion<f64>, f64)>,
}

/// Why one request failed.
enum Failure {
    /// The connection is lost, silent or out of step: reconnect and redo.
    Link(String),
    /// The tracker refused, with a status.
    Tracker(TrackerError),
    /// Nothing to retry.
    Fatal(Error),
}

struct Connection {
    stream: TcpStream,
    reader: PacketReader,
}

/// A Leica laser tracker behind an emScon server.
pub struct LeicaTracker {
    settings: LeicaTrackerSettings,
    endpoint: String,
    conn: Option<Connection>,
    trace: Option<PacketTrace>,
    last_distance: Option<f64>,
}

impl std::fmt::Debug for LeicaTracker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LeicaTracker")
            .field("endpoint", &self.endpoint)
            .finish_non_exhaustive()
    }
}

impl LeicaTracker {
    /// Connects, sets the units, air, coordinate system and mode, and initialises when the
    /// settings say so.
    pub fn from_settings(settings_toml: &str) -> Result<Self> {
        Self::new(&LeicaTrackerSettings::from_toml(settings_toml)?)
    }

    /// As [`LeicaTracker::from_settings`], from parsed settings.
    pub fn new(settings: &LeicaTrackerSettings) -> Result<Self> {
        settings.validate()?;
        let endpoint = settings.endpoint();
        let trace = match &settings.trace_file {
            Some(path) => Some(
                PacketTrace::to_file(path, &endpoint)
                    .map_err(|e| Error::Config(format!("trace_file: {e}")))?,
            ),
            None => None,
        };
        let mut tracker = LeicaTracker {
            settings: settings.clone(),
            endpoint,
            conn: None,
            trace,
            last_distance: None,
        };
        if settings.initialize {
            tracker.initialize()?;
        } else {
            // Any command opens the connection and sends the settings.
            if let Err(e) = tracker.call(&Command::SetUnits(Units::ROBCAL), false)? {
                return Err(tracker.device_error(format!("SetUnits: {e}")));
            }
        }
        Ok(tracker)
    }

    /// `host:port` of the emScon server.
    pub fn endpoint(&self) -> &str {
        &self.endpoint
    }

    fn device_error(&self, what: impl std::fmt::Display) -> Error {
        Error::Device(format!("Leica tracker at {}: {what}", self.endpoint))
    }

    /// Sends Initialize (homes the tracker; slow on a real one).
    pub fn initialize(&mut self) -> Result<()> {
        match self.call(&Command::Initialize, false)? {
            Ok(_) => Ok(()),
            Err(e) => Err(self.device_error(format!("Initialize: {e}"))),
        }
    }

    /// Measures the reflector where it stands, searching for it when the beam is not locked.
    pub fn read(&mut self) -> Result<TrackerReading> {
        self.read_near(None)
    }

    /// Points the beam at `expected` (mm, tracker frame) first, when given, then measures.
    pub fn read_near(&mut self, expected: Option<Point3<f64>>) -> Result<TrackerReading> {
        let attempts = self.settings.retries + 1;
        let mut search = false;
        let mut last = String::from("no attempt");
        for attempt in 0..attempts {
            if attempt == 0
                && let Some(p) = expected
            {
                let go = Command::GoPosition {
                    position: p.coords.into(),
                    use_adm: true,
                };
                if let Err(e) = self.call(&go, false)? {
                    self.settle(&e, "GoPosition", &mut search)?;
                }
            }
            if search {
                let approx_distance = expected
                    .map(|p| p.coords.norm())
                    .or(self.last_distance)
                    .unwrap_or(self.settings.search_distance_mm);
                match self.call(&Command::FindReflector { approx_distance }, false)? {
                    Ok(_) => search = false,
                    Err(e) => {
                        self.settle(&e, "FindReflector", &mut search)?;
                        last = format!("FindReflector: {e}");
                        continue;
                    }
                }
            }
            match self.call(&Command::StartMeasurement, true)? {
                Ok(Some(reply)) => {
                    let reading = self.reading(reply)?;
                    self.last_distance = Some(reading.position.coords.norm());
                    return Ok(reading);
                }
                Ok(None) => last = "StartMeasurement: answer without a result".into(),
                Err(e) => {
                    self.settle(&e, "StartMeasurement", &mut search)?;
                    last = format!("StartMeasurement: {e}");
                }
            }
        }
        Err(self.device_error(format!("no measurement after {attempts} attempts: {last}")))
    }

    /// Prepares the next attempt after a refusal, or gives up on one not worth retrying.
    fn settle(&mut self, e: &TrackerError, what: &str, search: &mut bool) -> Result<()> {
        match e {
            TrackerError::ReflectorLost | TrackerError::BeamBroken | TrackerError::Bad6DResult => {
                *search = true;
            }
            TrackerError::Busy(_) | TrackerError::NotStable(_) => {
                std::thread::sleep(Duration::from_millis(self.settings.busy_wait_ms));
            }
            TrackerError::NotInitialised => self.initialize()?,
            _ => return Err(self.device_error(format!("{what}: {e}"))),
        }
        Ok(())
    }

    fn reading(&self, reply: Reply) -> Result<TrackerReading> {
        let sigma = |s: f64| {
            if s > 0.0 {
                s
            } else {
                self.settings.uncertainty_mm
            }
        };
        match reply {
            Reply::SingleMeasResult(m) if !self.settings.six_dof => Ok(TrackerReading {
                position: Point3::from(m.position),
                position_sigma: sigma(m.apriori_std_total),
                orientation: None,
            }),
            Reply::ProbeStationaryResult(m) if self.settings.six_dof => {
                let [w, i, j, k] = m.quaternion;
                let q = Quaternion::new(w, i, j, k);
                if (q.norm() - 1.0).abs() > 1e-3 {
                    return Err(self.device_error(format!(
                        "6-DoF result with a quaternion of norm {} (expected 1)",
                        q.norm()
                    )));
                }
                Ok(TrackerReading {
                    position: Point3::from(m.position),
                    position_sigma: sigma(m.apriori_std_position[3]),
                    orientation: Some((
                        UnitQuaternion::from_quaternion(q),
                        m.apriori_std_rotation[..3]
                            .iter()
                            .cloned()
                            .fold(0.0, f64::max),
                    )),
                })
            }
            other => Err(self.device_error(format!(
                "expected a {} result, got {other:?}",
                if self.settings.six_dof {
                    "6-DoF"
                } else {
                    "3-DoF"
                }
            ))),
        }
    }

    /// Sends `command` and waits for its answer (and result), reconnecting and redoing it
    /// after a lost, silent or garbled connection. `Ok(Err)` is the tracker's refusal.
    fn call(
        &mut self,
        command: &Command,
        with_result: bool,
    ) -> Result<std::result::Result<Option<Reply>, TrackerError>> {
        let connections = self.settings.reconnects + 1;
        let mut last = String::new();
        for _ in 0..connections {
            if self.conn.is_none() {
                match self.connect() {
                    Ok(()) => {}
                    Err(Failure::Link(m)) => {
                        last = m;
                        continue;
                    }
                    Err(Failure::Tracker(e)) => return Err(self.device_error(e)),
                    Err(Failure::Fatal(e)) => return Err(e),
                }
            }
            match self.request(command, with_result) {
                Ok(r) => return Ok(Ok(r)),
                Err(Failure::Tracker(e)) => return Ok(Err(e)),
                Err(Failure::Fatal(e)) => return Err(e),
                Err(Failure::Link(m)) => {
                    self.disconnect(&m);
                    last = m;
                }
            }
        }
        Err(self.device_error(format!(
            "{:?} failed on {connections} connections: {last}",
            command.id()
        )))
    }

    fn disconnect(&mut self, why: &str) {
        self.conn = None;
        if let Some(t) = self.trace.as_mut() {
            t.note(&format!("connection dropped: {why}"));
        }
    }

    /// Opens a connection and sets units, coordinate system, air and measurement mode.
    fn connect(&mut self) -> std::result::Result<(), Failure> {
        let addrs: Vec<SocketAddr> = (self.settings.host.as_str(), self.settings.port)
            .to_socket_addrs()
            .map_err(|e| Failure::Fatal(self.device_error(format!("cannot resolve: {e}"))))?
            .collect();
        let timeout = Duration::from_millis(self.settings.connect_timeout_ms);
        let mut last = String::from("no address");
        let mut stream = None;
        for addr in addrs {
            match TcpStream::connect_timeout(&addr, timeout) {
                Ok(s) => {
                    stream = Some(s);
                    break;
                }
                Err(e) => last = format!("cannot connect: {e}"),
            }
        }
        let stream = stream.ok_or(Failure::Link(last))?;
        let link = |e: std::io::Error| Failure::Link(format!("socket: {e}"));
        stream
            .set_write_timeout(Some(Duration::from_millis(self.settings.reply_timeout_ms)))
            .map_err(link)?;
        stream.set_nodelay(true).map_err(link)?;
        self.conn = Some(Connection {
            stream,
            reader: PacketReader::new(),
        });
        if let Some(t) = self.trace.as_mut() {
            t.note("connected");
        }
        let mode = if self.settings.six_dof {
            MeasMode::SixDofStationary
        } else {
            MeasMode::Stationary
        };
        for c in [
            Command::SetUnits(Units::ROBCAL),
            Command::SetCoordinateSystemType(CoordinateSystem::Rhr),
            Command::SetEnvironmentParams(self.settings.environment),
            Command::SetMeasurementMode(mode),
            Command::SetStationaryModeParams(self.settings.stationary),
        ] {
            match self.request(&c, false) {
                Ok(_) => {}
                Err(Failure::Tracker(e)) => {
                    return Err(Failure::Fatal(
                        self.device_error(format!("{:?}: {e}", c.id())),
                    ));
                }
                Err(f) => {
                    if let Failure::Link(m) = &f {
                        self.disconnect(m);
                    }
                    return Err(f);
                }
            }
        }
        Ok(())
    }

    /// One command on the open connection: its answer, then (`with_result`) its result.
    fn request(
        &mut self,
        command: &Command,
        with_result: bool,
    ) -> std::result::Result<Option<Reply>, Failure> {
        let id = command.id();
        let bytes = command.encode();
        let reply_ms = match command {
            Command::Initialize => self.settings.initialize_timeout_ms,
            _ => self.settings.reply_timeout_ms,
        };
        if let Some(t) = self.trace.as_mut() {
            t.sent(&bytes);
        }
        let conn = self
            .conn
            .as_mut()
            .ok_or(Failure::Link("not connected".into()))?;
        write_packet(&mut conn.stream, &bytes)
            .map_err(|e| Failure::Link(format!("sending {id:?}: {e}")))?;
        let deadline = Instant::now() + Duration::from_millis(reply_ms);
        loop {
            match self.next_reply(deadline, id)? {
                Reply::Answer { command, status } if command == id => match status.error() {
                    None if with_result => break,
                    None => return Ok(None),
                    Some(e) => return Err(Failure::Tracker(e)),
                },
                Reply::Error { command, status } if command == id.code() => {
                    return Err(Failure::Tracker(
                        status.error().unwrap_or(TrackerError::Rejected(status)),
                    ));
                }
                Reply::Answer { command, .. } => {
                    return Err(Failure::Link(format!(
                        "answer to {command:?} while waiting for {id:?}"
                    )));
                }
                _ => {} // unsolicited status changes, reflector positions, others' errors
            }
        }
        let deadline = Instant::now()
            + Duration::from_millis(reply_ms + u64::from(self.settings.stationary.measure_time_ms));
        loop {
            let reply = self.next_reply(deadline, id)?;
            match &reply {
                Reply::SingleMeasResult(m) if m.status.is_ok() => return Ok(Some(reply)),
                Reply::ProbeStationaryResult(m) if m.status.is_ok() => return Ok(Some(reply)),
                Reply::SingleMeasResult(m) => return Err(self.refusal(m.status)),
                Reply::ProbeStationaryResult(m) => return Err(self.refusal(m.status)),
                Reply::Error { command, status } if *command == id.code() => {
                    return Err(self.refusal(*status));
                }
                Reply::Answer { command, .. } => {
                    return Err(Failure::Link(format!(
                        "answer to {command:?} while waiting for a result"
                    )));
                }
                _ => {}
            }
        }
    }

    fn refusal(&self, status: robcal_leica_emscon_link::ResultStatus) -> Failure {
        Failure::Tracker(status.error().unwrap_or(TrackerError::Rejected(status)))
    }

    /// The next whole packet before `deadline`.
    fn next_reply(
        &mut self,
        deadline: Instant,
        waiting_for: robcal_leica_emscon_link::CommandId,
    ) -> std::result::Result<Reply, Failure> {
        let conn = self
            .conn
            .as_mut()
            .ok_or(Failure::Link("not connected".into()))?;
        let timeout_ms = deadline
            .saturating_duration_since(Instant::now())
            .as_millis();
        let bytes = match conn.reader.read(&mut conn.stream, deadline) {
            Ok(Some(b)) => b,
            Ok(None) => {
                return Err(Failure::Link(format!(
                    "no answer to {waiting_for:?} within {} ms",
                    self.settings.reply_timeout_ms.max(timeout_ms as u64)
                )));
            }
            Err(FrameError::Closed) => {
                return Err(Failure::Link("connection closed by the tracker".into()));
            }
            Err(e) => return Err(Failure::Link(format!("reading: {e}"))),
        };
        if let Some(t) = self.trace.as_mut() {
            t.received(&bytes);
        }
        Reply::decode(&bytes).map_err(|e| Failure::Link(format!("garbled packet: {e}")))
    }
}

impl From<TrackerReading> for Measurement {
    fn from(r: TrackerReading) -> Self {
        Measurement {
            position: r.position,
            orientation: r.orientation.map(|(q, _)| q),
            uncertainty: r.position_sigma,
            orientation_sigma: r
                .orientation
                .map(|(_, sigma_deg)| sigma_deg.to_radians())
                .filter(|s| *s > 0.0),
        }
    }
}

impl MeasurementDevice for LeicaTracker {
    fn measure(&mut self) -> Result<Measurement> {
        self.read().map(Measurement::from)
    }

    /// Points the beam at `expected` (tracker frame, mm) first, when given.
    fn measure_near(&mut self, expected: Option<Point3<f64>>) -> Result<Measurement> {
        self.read_near(expected).map(Measurement::from)
    }
}
