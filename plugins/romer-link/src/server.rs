//! `RomerServer`: the arm side for simulators, over a [`RomerBackend`].

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use robcal_sdk::{Error, Measurement, Result};
use robcal_serial_link::{ByteStream, FaultSettings, RequestFate, RequestFaults, simulator_stream};
use serde::Deserialize;

use crate::format::{RecordFormat, Trigger};
use crate::record::{RecordCodec, RomerRecord};

/// What the simulated arm measures.
pub trait RomerBackend: Send {
    /// Measures the probe as it stands now (mm, in the arm's frame).
    fn measure(&mut self) -> Result<Measurement>;
}

/// Settings of a [`RomerServer`] (all optional; a job file's simulator table).
///
/// ```toml
/// button_period_ms = 500   # trigger = "button": the simulated operator presses this often
/// trace_file = "romer-sim.trace"
/// [format]   # must match the reader's
/// [faults]   # see robcal_serial_link::FaultSettings
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RomerServerSettings {
    /// Record format.
    #[serde(default)]
    pub format: RecordFormat,
    /// Faults to inject.
    #[serde(default)]
    pub faults: FaultSettings,
    /// Period of simulated button presses (ms, button trigger).
    #[serde(default = "default_button_period_ms")]
    pub button_period_ms: u64,
    /// Where to record the session's raw bytes, if anywhere.
    #[serde(default)]
    pub trace_file: Option<PathBuf>,
}

fn default_button_period_ms() -> u64 {
    500
}

impl Default for RomerServerSettings {
    fn default() -> Self {
        RomerServerSettings {
            format: RecordFormat::default(),
            faults: FaultSettings::default(),
            button_period_ms: default_button_period_ms(),
            trace_file: None,
        }
    }
}

impl RomerServerSettings {
    /// Parses and validates the settings' TOML text.
    pub fn from_toml(text: &str) -> Result<Self> {
        let s: RomerServerSettings = toml::from_str(text)
            .map_err(|e| Error::Config(format!("ROMER simulator settings: {e}")))?;
        s.format.validate()?;
        s.faults.validate()?;
        if s.button_period_ms == 0 {
            return Err(Error::Config(
                "button_period_ms: expected a positive time (ms)".into(),
            ));
        }
        Ok(s)
    }
}

/// How a serving session ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RomerServeSummary {
    /// Requests (or button presses) handled.
    pub requests: u64,
    /// Records sent.
    pub records: u64,
    /// Requests ignored by fault injection.
    pub ignored: u64,
    /// Measurements the backend failed (no record sent).
    pub backend_failures: u64,
    /// The server hung up by fault injection.
    pub disconnected: bool,
}

/// The arm side of the ROMER point stream.
pub struct RomerServer<B> {
    stream: Option<Box<dyn ByteStream>>,
    codec: RecordCodec,
    backend: B,
    faults: RequestFaults,
    button_period: Duration,
    pending: Vec<u8>,
    summary: RomerServeSummary,
}

impl<B> std::fmt::Debug for RomerServer<B> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RomerServer")
            .field("summary", &self.summary)
            .finish_non_exhaustive()
    }
}

impl<B: RomerBackend> RomerServer<B> {
    /// A server on `stream` (e.g. a pty master) for `backend`.
    pub fn new(
        stream: impl ByteStream + 'static,
        settings: &RomerServerSettings,
        backend: B,
    ) -> Result<Self> {
        let stream = simulator_stream(
            Box::new(stream),
            settings.trace_file.as_deref(),
            &settings.faults,
        )
        .map_err(|e| Error::Config(format!("trace_file: {e}")))?;
        Ok(RomerServer {
            stream: Some(stream),
            codec: RecordCodec::new(settings.format.clone()),
            backend,
            faults: RequestFaults::new(&settings.faults),
            button_period: Duration::from_millis(settings.button_period_ms),
            pending: Vec::new(),
            summary: RomerServeSummary::default(),
        })
    }

    /// The backend.
    pub fn backend_mut(&mut self) -> &mut B {
        &mut self.backend
    }

    /// What the server has done so far.
    pub fn summary(&self) -> RomerServeSummary {
        self.summary
    }

    /// Serves until `stop` is set, the port fails or fault injection hangs up.
    pub fn serve_until(&mut self, stop: &AtomicBool) -> Result<RomerServeSummary> {
        let mut next_press = Instant::now() + self.button_period;
        while !stop.load(Ordering::Relaxed) && self.stream.is_some() {
            match self.codec.format().trigger {
                Trigger::Request => {
                    if self.wait_request(Duration::from_millis(50))? {
                        self.answer()?;
                    }
                }
                Trigger::Button => {
                    let now = Instant::now();
                    if now >= next_press {
                        next_press = now + self.button_period;
                        self.answer()?;
                    } else {
                        std::thread::sleep((next_press - now).min(Duration::from_millis(50)));
                    }
                }
            }
        }
        Ok(self.summary)
    }

    fn io(e: std::io::Error) -> Error {
        Error::Device(format!("ROMER simulator: {e}"))
    }

    /// Reads bytes until the request string has arrived; `Ok(false)` after `timeout` without.
    fn wait_request(&mut self, timeout: Duration) -> Result<bool> {
        let Some(stream) = self.stream.as_mut() else {
            return Ok(false);
        };
        let request = self.codec.format().request.as_bytes().to_vec();
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let Some(b) = stream.read_byte(left).map_err(Self::io)? else {
                return Ok(false);
            };
            self.pending.push(b);
            if self.pending.ends_with(&request) {
                self.pending.clear();
                return Ok(true);
            }
            if self.pending.len() > 4 * request.len() {
                let cut = self.pending.len() - request.len();
                self.pending.drain(..cut);
            }
        }
    }

    /// Measures and sends one record, unless fault injection says otherwise.
    fn answer(&mut self) -> Result<()> {
        self.summary.requests += 1;
        match self.faults.next_request() {
            RequestFate::Answer => {}
            RequestFate::Ignore => {
                self.summary.ignored += 1;
                return Ok(());
            }
            RequestFate::Disconnect => {
                self.summary.disconnected = true;
                self.stream = None;
                return Ok(());
            }
        }
        let m = match self.backend.measure() {
            Ok(m) => m,
            Err(_) => {
                // A real arm that cannot measure sends nothing; the reader times out.
                self.summary.backend_failures += 1;
                return Ok(());
            }
        };
        let format = self.codec.format();
        let angles = format.has_angles().then(|| {
            let (roll, pitch, yaw) = m
                .orientation
                .map(|q| q.euler_angles())
                .unwrap_or((0.0, 0.0, 0.0));
            [yaw, pitch, roll]
        });
        let record = RomerRecord {
            position: m.position,
            angles,
            button: format.has_button().then_some(true),
        };
        let bytes = self
            .codec
            .encode(&record)
            .map_err(|e| Error::Invalid(format!("ROMER simulator record: {e}")))?;
        if let Some(stream) = self.stream.as_mut() {
            stream.write_frame(&bytes).map_err(Self::io)?;
            self.summary.records += 1;
        }
        Ok(())
    }
}
