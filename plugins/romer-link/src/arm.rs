//! `RomerArm`: the measuring side, a [`MeasurementDevice`].

use std::path::PathBuf;
use std::time::{Duration, Instant};

use robcal_sdk::{Error, Measurement, MeasurementDevice, Result};
use robcal_serial_link::{ByteStream, PortSettings, TraceStream};
use serde::Deserialize;

use crate::format::{RecordFormat, Trigger};
use crate::record::{RecordCodec, RomerRecord};

/// Settings of a [`RomerArm`] (the device component's TOML table).
///
/// ```toml
/// uncertainty_mm = 0.087   # the arm's stated accuracy (Ginani & Motta)
/// retries = 2              # further requests after a bad or missing record
/// reply_timeout_ms = 1000  # wait for a record after a request
/// char_timeout_ms = 100    # longest gap inside a record
/// button_timeout_ms = 60000 # wait for the operator (trigger = "button")
/// trace_file = "romer.trace"
///
/// [port]
/// path = "/dev/ttyUSB1"
///
/// [format]   # record format overrides, see RecordFormat
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RomerArmSettings {
    /// The serial port.
    pub port: PortSettings,
    /// Record format.
    #[serde(default)]
    pub format: RecordFormat,
    /// Position uncertainty reported with every measurement (mm).
    #[serde(default = "default_uncertainty")]
    pub uncertainty_mm: f64,
    /// Further requests after a bad or missing record (trigger = "request").
    #[serde(default = "default_retries")]
    pub retries: u32,
    /// Wait for a record after a request (ms).
    #[serde(default = "default_reply_timeout_ms")]
    pub reply_timeout_ms: u64,
    /// Longest gap between two characters of a record (ms).
    #[serde(default = "default_char_timeout_ms")]
    pub char_timeout_ms: u64,
    /// Wait for a button press (ms, trigger = "button").
    #[serde(default = "default_button_timeout_ms")]
    pub button_timeout_ms: u64,
    /// Where to record the session's raw bytes, if anywhere.
    #[serde(default)]
    pub trace_file: Option<PathBuf>,
}

fn default_uncertainty() -> f64 {
    0.087
}
fn default_retries() -> u32 {
    2
}
fn default_reply_timeout_ms() -> u64 {
    1000
}
fn default_char_timeout_ms() -> u64 {
    100
}
fn default_button_timeout_ms() -> u64 {
    60_000
}

impl RomerArmSettings {
    /// Parses and validates the settings' TOML text.
    pub fn from_toml(text: &str) -> Result<Self> {
        let s: RomerArmSettings =
            toml::from_str(text).map_err(|e| Error::Config(format!("ROMER arm settings: {e}")))?;
        s.validate()?;
        Ok(s)
    }

    /// Checks the port, the format, the uncertainty and the timeouts.
    pub fn validate(&self) -> Result<()> {
        self.port.validate()?;
        self.format.validate()?;
        if !(self.uncertainty_mm.is_finite() && self.uncertainty_mm > 0.0) {
            return Err(Error::Config(format!(
                "uncertainty_mm: expected a positive length (mm), got {}",
                self.uncertainty_mm
            )));
        }
        if self.reply_timeout_ms == 0 || self.char_timeout_ms == 0 || self.button_timeout_ms == 0 {
            return Err(Error::Config(
                "reply_timeout_ms, char_timeout_ms and button_timeout_ms: expected positive times (ms)".into(),
            ));
        }
        Ok(())
    }
}

/// Reads records (terminated lines) from a stream.
pub(crate) struct RecordReader {
    line: Vec<u8>,
    terminator: Vec<u8>,
    max: usize,
    overflow: bool,
}

/// What [`RecordReader::next`] found.
pub(crate) enum Line {
    /// A complete record (terminator removed).
    Record(Vec<u8>),
    /// A record longer than allowed was skipped.
    Overflow,
    /// Nothing complete before the deadline.
    Timeout,
}

impl RecordReader {
    pub(crate) fn new(format: &RecordFormat) -> Self {
        RecordReader {
            line: Vec::new(),
            terminator: format.terminator.as_bytes().to_vec(),
            max: format.max_record,
            overflow: false,
        }
    }

    pub(crate) fn clear(&mut self) {
        self.line.clear();
        self.overflow = false;
    }

    /// Reads until a terminator, waiting at most `first` for the first byte and `gap` between bytes.
    pub(crate) fn next(
        &mut self,
        stream: &mut dyn ByteStream,
        deadline: Instant,
        gap: Duration,
    ) -> std::io::Result<Line> {
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let wait = if self.line.is_empty() {
                left
            } else {
                left.min(gap)
            };
            let Some(b) = stream.read_byte(wait)? else {
                // A half record that stalled is noise; the next one starts afresh.
                self.clear();
                return Ok(Line::Timeout);
            };
            self.line.push(b);
            if self.line.ends_with(&self.terminator) {
                let n = self.line.len() - self.terminator.len();
                let was_overflow = std::mem::take(&mut self.overflow);
                let record: Vec<u8> = self.line.drain(..).take(n).collect();
                return Ok(if was_overflow {
                    Line::Overflow
                } else {
                    Line::Record(record)
                });
            }
            if self.line.len() > self.max + self.terminator.len() {
                // Keep only a tail long enough to recognise the terminator.
                let keep = self.terminator.len();
                let cut = self.line.len() - keep;
                self.line.drain(..cut);
                self.overflow = true;
            }
        }
    }
}

/// The ROMER arm on a serial port.
pub struct RomerArm {
    stream: Box<dyn ByteStream>,
    codec: RecordCodec,
    reader: RecordReader,
    settings: RomerArmSettings,
}

impl std::fmt::Debug for RomerArm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RomerArm")
            .field("port", &self.stream.port_name())
            .finish_non_exhaustive()
    }
}

impl RomerArm {
    /// Opens the port named in the settings' TOML text.
    pub fn from_settings(settings_toml: &str) -> Result<Self> {
        let settings = RomerArmSettings::from_toml(settings_toml)?;
        let port: Box<dyn ByteStream> = Box::new(settings.port.open()?);
        Self::over_stream(port, &settings)
    }

    /// Runs over an already open stream (`settings.port` is not opened again).
    pub fn over_stream(stream: Box<dyn ByteStream>, settings: &RomerArmSettings) -> Result<Self> {
        settings.validate()?;
        let stream: Box<dyn ByteStream> = match &settings.trace_file {
            Some(path) => Box::new(
                TraceStream::to_file(stream, path)
                    .map_err(|e| Error::Config(format!("trace_file: {e}")))?,
            ),
            None => stream,
        };
        Ok(RomerArm {
            stream,
            codec: RecordCodec::new(settings.format.clone()),
            reader: RecordReader::new(&settings.format),
            settings: settings.clone(),
        })
    }

    /// The port's name.
    pub fn port_name(&self) -> &str {
        self.stream.port_name()
    }

    fn io(&self, e: std::io::Error) -> Error {
        Error::Device(format!("ROMER arm on {}: {e}", self.stream.port_name()))
    }

    /// Takes one record: on request, or at the next button press, as the format says.
    pub fn record(&mut self) -> Result<RomerRecord> {
        match self.codec.format().trigger {
            Trigger::Request => self.requested_record(),
            Trigger::Button => self.button_record(),
        }
    }

    fn requested_record(&mut self) -> Result<RomerRecord> {
        let gap = Duration::from_millis(self.settings.char_timeout_ms);
        let attempts = self.settings.retries + 1;
        let request = self.codec.format().request.clone().into_bytes();
        let mut last = String::new();
        for _ in 0..attempts {
            // A record that came too late for an earlier request must not answer this one.
            self.stream.clear_input().map_err(|e| self.io(e))?;
            self.reader.clear();
            self.stream.write_frame(&request).map_err(|e| self.io(e))?;
            let deadline = Instant::now() + Duration::from_millis(self.settings.reply_timeout_ms);
            match self
                .reader
                .next(self.stream.as_mut(), deadline, gap)
                .map_err(|e| self.io(e))?
            {
                Line::Record(bytes) => match self.codec.decode(&bytes) {
                    Ok(r) => return Ok(r),
                    Err(e) => last = format!("bad record: {e}"),
                },
                Line::Overflow => last = "record too long".into(),
                Line::Timeout => {
                    last = format!("no record within {} ms", self.settings.reply_timeout_ms)
                }
            }
        }
        Err(Error::Device(format!(
            "ROMER arm on {} gave no valid record after {attempts} requests: {last}",
            self.port_name()
        )))
    }

    fn button_record(&mut self) -> Result<RomerRecord> {
        let gap = Duration::from_millis(self.settings.char_timeout_ms);
        let deadline = Instant::now() + Duration::from_millis(self.settings.button_timeout_ms);
        // Presses from before this call measured some earlier position: only new ones count.
        self.stream.clear_input().map_err(|e| self.io(e))?;
        self.reader.clear();
        let mut bad = 0;
        loop {
            match self
                .reader
                .next(self.stream.as_mut(), deadline, gap)
                .map_err(|e| self.io(e))?
            {
                Line::Record(bytes) => match self.codec.decode(&bytes) {
                    Ok(r) if r.button == Some(true) => return Ok(r),
                    Ok(_) => {}
                    Err(_) => bad += 1,
                },
                Line::Overflow => bad += 1,
                Line::Timeout if Instant::now() >= deadline => {
                    return Err(Error::Device(format!(
                        "ROMER arm on {}: no button press within {} ms ({bad} bad records skipped)",
                        self.port_name(),
                        self.settings.button_timeout_ms
                    )));
                }
                Line::Timeout => {}
            }
        }
    }
}

impl MeasurementDevice for RomerArm {
    fn measure(&mut self) -> Result<Measurement> {
        let r = self.record()?;
        Ok(Measurement {
            position: r.position,
            orientation: r.orientation(),
            uncertainty: self.settings.uncertainty_mm,
            orientation_sigma: None,
        })
    }
}
