//! `EmsconServer`: a simulated emScon tracker on a loopback TCP port, over a [`TrackerBackend`].

use std::net::{TcpListener, TcpStream};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robcal_sdk::{Error, Result};
use serde::Deserialize;

use crate::command::Command;
use crate::fault::{Fate, TrackerFaultSettings, TrackerFaults};
use crate::frame::{FrameError, PacketReader, write_packet};
use crate::noise::ErrorModel;
use crate::params::{CoordinateSystem, Environment, MeasMode, StationaryMode, Units};
use crate::reply::{ProbeStationaryResult, Reply, SingleMeasResult};
use crate::status::ResultStatus;
use crate::trace::PacketTrace;

/// What the simulated tracker looks at.
pub trait TrackerBackend: Send {
    /// The reflector's true pose in the cell frame (mm) as it stands now. The orientation is
    /// read by 6-DoF probes only.
    fn reflector(&mut self) -> Result<Isometry3<f64>>;
}

impl<F: FnMut() -> Result<Isometry3<f64>> + Send> TrackerBackend for F {
    fn reflector(&mut self) -> Result<Isometry3<f64>> {
        self()
    }
}

/// Where the tracker stands in the cell frame (the `[station]` table).
///
/// ```toml
/// [station]
/// position_mm = [3000.0, 0.0, 0.0]
/// rotation_deg = [0.0, 0.0, 180.0]   # roll, pitch, yaw: R = Rz(yaw)·Ry(pitch)·Rx(roll)
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Station {
    /// Tracker origin in the cell frame (mm).
    #[serde(default)]
    pub position_mm: [f64; 3],
    /// Tracker orientation in the cell frame: roll, pitch, yaw (deg).
    #[serde(default)]
    pub rotation_deg: [f64; 3],
}

impl Station {
    /// The tracker frame in the cell frame.
    pub fn pose(&self) -> Isometry3<f64> {
        let [r, p, y] = self.rotation_deg.map(f64::to_radians);
        Isometry3::from_parts(
            Translation3::from(Vector3::from(self.position_mm)),
            UnitQuaternion::from_euler_angles(r, p, y),
        )
    }
}

/// Settings of an [`EmsconServer`] (a job file's simulator table; all optional).
///
/// ```toml
/// port = 0               # 0: an ephemeral port (always on 127.0.0.1)
/// probe_6dof = false     # a 6-DoF probe instead of a reflector: allows the 6-DoF mode
/// seed = 1               # seed of the measurement noise
/// lock_radius_mm = 25.0  # GoPosition locks on when the reflector is this close to the target
/// trace_file = "tracker-sim.trace"
/// [station]  # see Station
/// [noise]    # see ErrorModel
/// [air]      # the true air: temperature_c, pressure_mbar, humidity_percent
/// [faults]   # see TrackerFaultSettings
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmsconServerSettings {
    /// TCP port on 127.0.0.1 (0: ephemeral).
    #[serde(default)]
    pub port: u16,
    /// A 6-DoF probe is mounted.
    #[serde(default)]
    pub probe_6dof: bool,
    /// Seed of the measurement noise.
    #[serde(default)]
    pub seed: u64,
    /// Distance from a GoPosition target within which the tracker locks on (mm).
    #[serde(default = "default_lock_radius")]
    pub lock_radius_mm: f64,
    /// Tracker pose in the cell.
    #[serde(default)]
    pub station: Station,
    /// Error model.
    #[serde(default)]
    pub noise: ErrorModel,
    /// The true air (the client sets what it believes with SetEnvironmentParams).
    #[serde(default)]
    pub air: Environment,
    /// Faults to inject.
    #[serde(default)]
    pub faults: TrackerFaultSettings,
    /// Where to record the packets, if anywhere.
    #[serde(default)]
    pub trace_file: Option<PathBuf>,
}

fn default_lock_radius() -> f64 {
    25.0
}

impl Default for EmsconServerSettings {
    fn default() -> Self {
        EmsconServerSettings {
            port: 0,
            probe_6dof: false,
            seed: 0,
            lock_radius_mm: default_lock_radius(),
            station: Station::default(),
            noise: ErrorModel::default(),
            air: Environment::default(),
            faults: TrackerFaultSettings::default(),
            trace_file: None,
        }
    }
}

impl EmsconServerSettings {
    /// Parses and validates the settings' TOML text.
    pub fn from_toml(text: &str) -> Result<Self> {
        let s: EmsconServerSettings = toml::from_str(text)
            .map_err(|e| Error::Config(format!("emScon simulator settings: {e}")))?;
        s.validate()?;
        Ok(s)
    }

    /// Checks every table.
    pub fn validate(&self) -> Result<()> {
        self.noise.validate()?;
        self.air.validate("air")?;
        self.faults.validate()?;
        if !(self.lock_radius_mm.is_finite() && self.lock_radius_mm > 0.0) {
            return Err(Error::Config(format!(
                "lock_radius_mm: expected a positive length (mm), got {}",
                self.lock_radius_mm
            )));
        }
        if self
            .station
            .position_mm
            .iter()
            .chain(&self.station.rotation_deg)
            .any(|v| !v.is_finite())
        {
            return Err(Error::Config("station: expected finite numbers".into()));
        }
        Ok(())
    }
}

/// What the server has done.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ServeSummary {
    /// Connections accepted.
    pub connections: u64,
    /// Requests received.
    pub requests: u64,
    /// Distinct reflector poses seen (a pose is new when the backend's pose changed).
    pub poses: u64,
    /// Measurement results sent.
    pub results: u64,
    /// Reflector requests failed by a beam break.
    pub beam_breaks: u64,
    /// Connections dropped by fault injection.
    pub disconnects: u64,
    /// Garbage packets sent.
    pub garbage: u64,
    /// Answers sent late.
    pub late: u64,
    /// Requests left unanswered (silence).
    pub ignored: u64,
}

/// The simulated tracker's state (kept across connections, as an emScon server does).
struct Tracker<B> {
    backend: B,
    settings: EmsconServerSettings,
    station: Isometry3<f64>,
    rng: ChaCha8Rng,
    faults: TrackerFaults,
    initialised: bool,
    locked: bool,
    mode: MeasMode,
    environment: Environment,
    last_pose: Option<Isometry3<f64>>,
    summary: ServeSummary,
    first_error: Option<Error>,
}

impl<B: TrackerBackend> Tracker<B> {
    fn new(settings: &EmsconServerSettings, backend: B) -> Self {
        Tracker {
            backend,
            settings: settings.clone(),
            station: settings.station.pose(),
            rng: ChaCha8Rng::seed_from_u64(settings.seed),
            faults: TrackerFaults::new(&settings.faults),
            initialised: false,
            locked: false,
            mode: MeasMode::Stationary,
            environment: Environment::default(),
            last_pose: None,
            summary: ServeSummary::default(),
            first_error: None,
        }
    }

    /// The reflector's true pose in the tracker frame; a new pose may bring a beam break.
    fn reflector(&mut self) -> std::result::Result<Isometry3<f64>, ResultStatus> {
        let pose = match self.backend.reflector() {
            Ok(p) => p,
            Err(e) => {
                self.first_error.get_or_insert(e);
                return Err(ResultStatus(36));
            }
        };
        let moved = self.last_pose.is_none_or(|last| {
            (last.translation.vector - pose.translation.vector).norm() > 1e-6
                || last.rotation.angle_to(&pose.rotation) > 1e-9
        });
        if moved {
            self.last_pose = Some(pose);
            self.summary.poses += 1;
            self.faults.new_pose();
        }
        Ok(self.station.inverse() * pose)
    }

    /// Checks that the tracker is initialised and that the beam holds for this request.
    fn reflector_request(&mut self) -> std::result::Result<Isometry3<f64>, ResultStatus> {
        if !self.initialised {
            return Err(ResultStatus::NOT_INITIALIZED);
        }
        let pose = self.reflector()?;
        if self.faults.beam_broken() {
            self.summary.beam_breaks += 1;
            self.locked = false;
            return Err(ResultStatus::NO_STATIONARY_RESULT);
        }
        Ok(pose)
    }

    /// Carries out one command and returns the packets to answer with.
    fn execute(&mut self, command: &Command) -> Vec<Reply> {
        let id = command.id();
        let answer = |status: ResultStatus| Reply::Answer {
            command: id,
            status,
        };
        let status = match command {
            Command::Initialize => {
                self.initialised = true;
                self.locked = false;
                ResultStatus::ALL_OK
            }
            Command::SetUnits(u) => units_status(u),
            Command::SetCoordinateSystemType(c) => {
                if *c == CoordinateSystem::Rhr {
                    ResultStatus::ALL_OK
                } else {
                    ResultStatus::wrong_parameter(1)
                }
            }
            Command::SetEnvironmentParams(e) => match e.validate("environment") {
                Ok(()) => {
                    self.environment = *e;
                    ResultStatus::ALL_OK
                }
                Err(_) => ResultStatus::out_of_range(1),
            },
            Command::SetMeasurementMode(m) => match m {
                MeasMode::Stationary => {
                    self.mode = *m;
                    ResultStatus::ALL_OK
                }
                MeasMode::SixDofStationary if self.settings.probe_6dof => {
                    self.mode = *m;
                    ResultStatus::ALL_OK
                }
                MeasMode::SixDofStationary => ResultStatus::SIX_DOF_NOT_ALLOWED,
                _ => ResultStatus::NOT_IMPLEMENTED,
            },
            Command::SetStationaryModeParams(StationaryMode { .. }) => ResultStatus::ALL_OK,
            Command::FindReflector { approx_distance } => {
                if !(approx_distance.is_finite() && *approx_distance > 0.0) {
                    ResultStatus::out_of_range(1)
                } else {
                    match self.reflector_request() {
                        Ok(_) => {
                            self.locked = true;
                            ResultStatus::ALL_OK
                        }
                        // A search that finds nothing.
                        Err(s) if s == ResultStatus::NO_STATIONARY_RESULT => {
                            ResultStatus::NOT_READY
                        }
                        Err(s) => s,
                    }
                }
            }
            Command::GoPosition { position, .. } => self.go_position(position),
            Command::StartMeasurement => return self.measure(id),
            Command::GoAndMeasure { position } => match self.go_position(position) {
                s if s == ResultStatus::ALL_OK => return self.measure(id),
                s => s,
            },
        };
        vec![answer(status)]
    }

    fn go_position(&mut self, target: &[f64; 3]) -> ResultStatus {
        match self.reflector_request() {
            Ok(pose) => {
                let off = (pose.translation.vector - Vector3::from(*target)).norm();
                self.locked = off <= self.settings.lock_radius_mm;
                if self.locked {
                    ResultStatus::ALL_OK
                } else {
                    ResultStatus::NOT_READY
                }
            }
            Err(s) if s == ResultStatus::NO_STATIONARY_RESULT => ResultStatus::NOT_READY,
            Err(s) => s,
        }
    }

    fn measure(&mut self, id: crate::CommandId) -> Vec<Reply> {
        let answer = |status: ResultStatus| {
            vec![Reply::Answer {
                command: id,
                status,
            }]
        };
        if !self.locked && self.initialised {
            return answer(ResultStatus::NOT_READY);
        }
        let pose = match self.reflector_request() {
            Ok(p) => p,
            Err(s) => return answer(s),
        };
        let scale = self.settings.air.refractive_index() / self.environment.refractive_index();
        let position = Point3::from(pose.translation.vector);
        let r = self
            .settings
            .noise
            .measure(&position, &pose.rotation, scale, &mut self.rng);
        let (sigma, sigma_total) = r.position_sigma;
        let env = self.environment;
        let result = match self.mode {
            MeasMode::SixDofStationary => {
                let q = r.orientation;
                let (rx, ry, rz) = q.euler_angles();
                let so = r.orientation_sigma_deg;
                Reply::ProbeStationaryResult(Box::new(ProbeStationaryResult {
                    status: ResultStatus::ALL_OK,
                    meas_mode: self.mode,
                    try_mode: false,
                    trigger_status: 0,
                    rotation_status: 1,
                    probe_id: 1,
                    field_number: 0,
                    tip_status: 0,
                    tip_adapter_id: 0,
                    tip_adapter_interface: 0,
                    position: r.position.coords.into(),
                    std_position: [sigma[0], sigma[1], sigma[2], sigma_total],
                    covar_position: [0.0; 3],
                    apriori_std_position: [sigma[0], sigma[1], sigma[2], sigma_total],
                    apriori_covar_position: [0.0; 3],
                    quaternion: [q.w, q.i, q.j, q.k],
                    rotation_angles: [rx.to_degrees(), ry.to_degrees(), rz.to_degrees()],
                    std_rotation: [so, so, so, so * 3f64.sqrt()],
                    covar_rotation: [0.0; 3],
                    apriori_std_rotation: [so, so, so, so * 3f64.sqrt()],
                    apriori_covar_rotation: [0.0; 3],
                    temperature: env.temperature_c,
                    pressure: env.pressure_mbar,
                    humidity: env.humidity_percent,
                }))
            }
            _ => Reply::SingleMeasResult(SingleMeasResult {
                status: ResultStatus::ALL_OK,
                meas_mode: self.mode,
                try_mode: false,
                position: r.position.coords.into(),
                std: sigma,
                std_total: sigma_total,
                pointing_error: [0.0; 3],
                apriori_std: sigma,
                apriori_std_total: sigma_total,
                temperature: env.temperature_c,
                pressure: env.pressure_mbar,
                humidity: env.humidity_percent,
            }),
        };
        self.summary.results += 1;
        vec![
            Reply::Answer {
                command: id,
                status: ResultStatus::ALL_OK,
            },
            result,
        ]
    }
}

/// The status of a SetUnits: the simulator speaks robcal's units only.
fn units_status(u: &Units) -> ResultStatus {
    let want = Units::ROBCAL;
    let same = [
        u.length == want.length,
        u.angle == want.angle,
        u.temperature == want.temperature,
        u.pressure == want.pressure,
        u.humidity == want.humidity,
    ];
    match same.iter().position(|s| !s) {
        None => ResultStatus::ALL_OK,
        Some(i) => ResultStatus::wrong_parameter(i as u32 + 1),
    }
}

/// A simulated emScon tracker serving on 127.0.0.1 from one thread.
pub struct EmsconServer {
    endpoint: String,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<ServeSummary>>>,
    summary: Arc<Mutex<ServeSummary>>,
}

impl std::fmt::Debug for EmsconServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EmsconServer")
            .field("endpoint", &self.endpoint)
            .finish_non_exhaustive()
    }
}

/// How often the serving thread looks at the stop flag.
const POLL: Duration = Duration::from_millis(20);

impl EmsconServer {
    /// Parses the settings' TOML text and starts serving `backend`.
    pub fn from_toml(settings_toml: &str, backend: impl TrackerBackend + 'static) -> Result<Self> {
        Self::start(&EmsconServerSettings::from_toml(settings_toml)?, backend)
    }

    /// Binds 127.0.0.1 and starts serving `backend` on a thread.
    pub fn start(
        settings: &EmsconServerSettings,
        backend: impl TrackerBackend + 'static,
    ) -> Result<Self> {
        settings.validate()?;
        let listener = TcpListener::bind(("127.0.0.1", settings.port)).map_err(|e| {
            Error::Config(format!(
                "emScon simulator: cannot listen on 127.0.0.1:{}: {e}",
                settings.port
            ))
        })?;
        let io = |e: std::io::Error| Error::Device(format!("emScon simulator: {e}"));
        let endpoint = listener.local_addr().map_err(io)?.to_string();
        listener.set_nonblocking(true).map_err(io)?;
        let mut trace = match &settings.trace_file {
            Some(path) => Some(
                PacketTrace::to_file(path, &endpoint)
                    .map_err(|e| Error::Config(format!("trace_file: {e}")))?,
            ),
            None => None,
        };
        let stop = Arc::new(AtomicBool::new(false));
        let summary = Arc::new(Mutex::new(ServeSummary::default()));
        let mut tracker = Tracker::new(settings, backend);
        let (stop2, summary2) = (stop.clone(), summary.clone());
        let thread = std::thread::Builder::new()
            .name(format!("emscon-sim {endpoint}"))
            .spawn(move || {
                let result = serve(&listener, &mut tracker, &stop2, &summary2, trace.as_mut());
                publish(&summary2, &tracker);
                result?;
                match tracker.first_error.take() {
                    Some(e) => Err(e),
                    None => Ok(tracker.summary),
                }
            })
            .map_err(io)?;
        Ok(EmsconServer {
            endpoint,
            stop,
            thread: Some(thread),
            summary,
        })
    }

    /// Where clients connect: `127.0.0.1:PORT`.
    pub fn endpoint(&self) -> &str {
        &self.endpoint
    }

    /// The port.
    pub fn port(&self) -> u16 {
        self.endpoint
            .rsplit(':')
            .next()
            .and_then(|p| p.parse().ok())
            .unwrap_or(0)
    }

    /// What the server has done so far (updated after every request).
    pub fn summary(&self) -> ServeSummary {
        *self.summary.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Stops serving; the summary, or the first error the server or its backend met.
    pub fn stop(mut self) -> Result<ServeSummary> {
        self.halt()
    }

    fn halt(&mut self) -> Result<ServeSummary> {
        self.stop.store(true, Ordering::Relaxed);
        match self.thread.take() {
            Some(t) => t
                .join()
                .map_err(|_| Error::Panic("emScon simulator thread panicked".into()))?,
            None => Ok(self.summary()),
        }
    }
}

impl Drop for EmsconServer {
    fn drop(&mut self) {
        let _ = self.halt();
    }
}

fn publish<B>(summary: &Mutex<ServeSummary>, tracker: &Tracker<B>) {
    *summary.lock().unwrap_or_else(|p| p.into_inner()) = tracker.summary;
}

fn serve<B: TrackerBackend>(
    listener: &TcpListener,
    tracker: &mut Tracker<B>,
    stop: &AtomicBool,
    summary: &Mutex<ServeSummary>,
    mut trace: Option<&mut PacketTrace>,
) -> Result<()> {
    while !stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, peer)) => {
                tracker.summary.connections += 1;
                if let Some(t) = trace.as_deref_mut() {
                    t.note(&format!("connection from {peer}"));
                }
                serve_connection(stream, tracker, stop, summary, trace.as_deref_mut());
                if let Some(t) = trace.as_deref_mut() {
                    t.note("connection closed");
                }
                publish(summary, tracker);
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::thread::sleep(POLL),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(Error::Device(format!("emScon simulator: accept: {e}"))),
        }
    }
    Ok(())
}

/// Serves one client until it leaves, the stream fails or fault injection hangs up. Problems
/// of one connection end it, not the server.
fn serve_connection<B: TrackerBackend>(
    mut stream: TcpStream,
    tracker: &mut Tracker<B>,
    stop: &AtomicBool,
    summary: &Mutex<ServeSummary>,
    mut trace: Option<&mut PacketTrace>,
) {
    if stream.set_nonblocking(false).is_err() || stream.set_nodelay(true).is_err() {
        return;
    }
    let mut reader = PacketReader::new();
    while !stop.load(Ordering::Relaxed) {
        let bytes = match reader.read(&mut stream, Instant::now() + POLL) {
            Ok(Some(b)) => b,
            Ok(None) => continue,
            Err(FrameError::BadSize(_) | FrameError::Closed | FrameError::Io(_)) => return,
        };
        if let Some(t) = trace.as_deref_mut() {
            t.received(&bytes);
        }
        tracker.summary.requests += 1;
        let fate = tracker.faults.next_request();
        let replies = match Command::decode(&bytes) {
            Ok(command) if !matches!(fate, Fate::Ignore) => tracker.execute(&command),
            Ok(_) => Vec::new(),
            Err(e) => vec![Reply::Error {
                command: bytes
                    .get(8..12)
                    .map_or(0, |c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])),
                status: if e.offset == 8 {
                    ResultStatus::NOT_IMPLEMENTED
                } else {
                    ResultStatus(98)
                },
            }],
        };
        let packets: Vec<Vec<u8>> = match fate {
            Fate::Answer { delay } => {
                if !delay.is_zero() {
                    tracker.summary.late += 1;
                    std::thread::sleep(delay);
                }
                replies.iter().map(Reply::encode).collect()
            }
            Fate::Garbage(g) => {
                tracker.summary.garbage += 1;
                vec![g]
            }
            Fate::Disconnect => {
                tracker.summary.disconnects += 1;
                publish(summary, tracker);
                return;
            }
            Fate::Ignore => {
                tracker.summary.ignored += 1;
                Vec::new()
            }
        };
        for p in &packets {
            if let Some(t) = trace.as_deref_mut() {
                t.sent(p);
            }
            if write_packet(&mut stream, p).is_err() {
                return;
            }
        }
        publish(summary, tracker);
    }
}
