//! `ArapController`: the computer side of the IRB2000 link, a [`RobotController`].

use std::path::PathBuf;
use std::time::Duration;

use nalgebra::Isometry3;
use robcal_sdk::{ControllerStatus, Error, Result, RobotController};
use robcal_serial_link::{ByteStream, PortSettings, TraceStream};
use serde::Deserialize;

use super::message::{ArapCodec, MessageKind, Reply, ReplyBody, Request};
use super::profile::ArapProfile;
use crate::adlp10::{Adlp10Link, Adlp10Profile, LinkError, Role};

/// Settings of an [`ArapController`] (the controller component's TOML table).
///
/// ```toml
/// joint_limits = [[-179, 179], [-70, 70], [-70, 70], [-200, 200], [-120, 120], [-400, 400]] # deg
/// request_retries = 2      # further attempts when a reply does not come
/// reply_timeout_ms = 2000  # wait for the reply to a read
/// move_timeout_ms = 120000 # wait for the reply to a move (sent when the move is done)
/// trace_file = "session.trace"  # optional: record every byte (see robcal-serial-link)
///
/// [port]
/// path = "/dev/ttyUSB0"
/// baud = 9600
///
/// [link]   # ADLP10 profile overrides
/// [arap]   # ARAP profile overrides
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArapControllerSettings {
    /// The serial port.
    pub port: PortSettings,
    /// ADLP10 link profile.
    #[serde(default)]
    pub link: Adlp10Profile,
    /// ARAP application profile.
    #[serde(default)]
    pub arap: ArapProfile,
    /// Lower and upper limit per joint (deg); targets outside are refused before sending.
    pub joint_limits: Vec<[f64; 2]>,
    /// Further attempts at a request whose reply did not come.
    #[serde(default = "default_request_retries")]
    pub request_retries: u32,
    /// Wait for the reply to a read request (ms).
    #[serde(default = "default_reply_timeout_ms")]
    pub reply_timeout_ms: u64,
    /// Wait for the reply to a move, which comes when the move is done (ms).
    #[serde(default = "default_move_timeout_ms")]
    pub move_timeout_ms: u64,
    /// Where to record the session's raw bytes, if anywhere.
    #[serde(default)]
    pub trace_file: Option<PathBuf>,
}

fn default_request_retries() -> u32 {
    2
}
fn default_reply_timeout_ms() -> u64 {
    2000
}
fn default_move_timeout_ms() -> u64 {
    120_000
}

impl ArapControllerSettings {
    /// Parses and validates the settings' TOML text.
    pub fn from_toml(text: &str) -> Result<Self> {
        let s: ArapControllerSettings = toml::from_str(text)
            .map_err(|e| Error::Config(format!("IRB2000 ARAP controller settings: {e}")))?;
        s.validate()?;
        Ok(s)
    }

    /// Checks the port, both profiles and the joint limits.
    pub fn validate(&self) -> Result<()> {
        self.port.validate()?;
        self.link.validate()?;
        self.arap.validate()?;
        if self.joint_limits.len() != self.arap.joint_count {
            return Err(Error::Config(format!(
                "joint_limits: expected {} [lower, upper] pairs (deg), got {}",
                self.arap.joint_count,
                self.joint_limits.len()
            )));
        }
        for (i, [lo, hi]) in self.joint_limits.iter().enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(Error::Config(format!(
                    "joint_limits[{i}]: expected finite [lower, upper] with lower < upper (deg), got [{lo}, {hi}]"
                )));
            }
        }
        if self.reply_timeout_ms == 0 || self.move_timeout_ms == 0 {
            return Err(Error::Config(
                "reply_timeout_ms and move_timeout_ms: expected positive times (ms)".into(),
            ));
        }
        Ok(())
    }
}

/// The computer side of the ARAP/ADLP10 link to an IRB2000 (S3) controller.
pub struct ArapController {
    link: Adlp10Link<Box<dyn ByteStream>>,
    codec: ArapCodec,
    limits: Vec<(f64, f64)>,
    request_retries: u32,
    reply_timeout: Duration,
    move_timeout: Duration,
    seq: u8,
    /// A move was sent and its reply never came: where the robot is, is unknown.
    move_outcome_unknown: bool,
}

impl std::fmt::Debug for ArapController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArapController")
            .field("port", &self.link.port_name())
            .finish_non_exhaustive()
    }
}

impl ArapController {
    /// Opens the port named in the settings' TOML text.
    pub fn from_settings(settings_toml: &str) -> Result<Self> {
        let settings = ArapControllerSettings::from_toml(settings_toml)?;
        let port: Box<dyn ByteStream> = Box::new(settings.port.open()?);
        Self::over_stream(port, &settings)
    }

    /// Runs over an already open stream (`settings.port` is not opened again).
    pub fn over_stream(
        stream: Box<dyn ByteStream>,
        settings: &ArapControllerSettings,
    ) -> Result<Self> {
        settings.validate()?;
        let stream: Box<dyn ByteStream> = match &settings.trace_file {
            Some(path) => Box::new(
                TraceStream::to_file(stream, path)
                    .map_err(|e| Error::Config(format!("trace_file: {e}")))?,
            ),
            None => stream,
        };
        Ok(ArapController {
            link: Adlp10Link::new(stream, settings.link.clone(), Role::Computer),
            codec: ArapCodec::new(settings.arap.clone()),
            limits: settings
                .joint_limits
                .iter()
                .map(|[lo, hi]| (lo.to_radians(), hi.to_radians()))
                .collect(),
            request_retries: settings.request_retries,
            reply_timeout: Duration::from_millis(settings.reply_timeout_ms),
            move_timeout: Duration::from_millis(settings.move_timeout_ms),
            seq: 0,
            move_outcome_unknown: false,
        })
    }

    /// The port's name.
    pub fn port_name(&self) -> &str {
        self.link.port_name()
    }

    /// Link counters (retries, NAKs, collisions) so far.
    pub fn link_stats(&self) -> crate::adlp10::LinkStats {
        self.link.stats()
    }

    /// `true` when a move's reply was lost: read [`RobotController::status`] before moving.
    pub fn move_outcome_unknown(&self) -> bool {
        self.move_outcome_unknown
    }

    fn port_error(&self, e: LinkError) -> Error {
        Error::Device(format!("IRB2000 controller: {e}"))
    }

    /// Sends `request` and waits for its reply, with bounded retries.
    fn exchange(&mut self, request: &Request) -> Result<ReplyBody> {
        let kind = request.kind();
        self.seq = self.seq.wrapping_add(1);
        let seq = self.seq;
        let payload = self
            .codec
            .encode_request(seq, request)
            .map_err(|e| Error::Invalid(format!("{}: {e}", kind.as_str())))?;
        let wait = if kind.is_move() {
            self.move_timeout
        } else {
            self.reply_timeout
        };
        let attempts = self.request_retries + 1;
        // Stale replies (to requests already given up) must not be mistaken for this one.
        self.link.clear().map_err(|e| self.port_error(e))?;
        let mut last = String::new();
        for _ in 0..attempts {
            match self.link.send(&payload) {
                Ok(()) => {}
                Err(e @ LinkError::NotAcknowledged { .. }) => {
                    last = e.to_string();
                    continue;
                }
                Err(e) => return Err(self.port_error(e)),
            }
            match self.await_reply(seq, kind, wait)? {
                Some(body) => return Ok(body),
                None => last = format!("no reply within {} ms", wait.as_millis()),
            }
        }
        // A block check failure means bytes arrive but garbled: settings, not wiring.
        let hint = if last.contains("block check") {
            "answers fail their block check: check the baud rate, parity and the profile's block check in [controller.settings]"
        } else {
            "check the cable, the baud rate and parity in [controller.settings], and that the controller's computer link is on"
        };
        Err(Error::Device(format!(
            "IRB2000 controller on {} did not answer {} after {attempts} attempts: {last} ({hint})",
            self.port_name(),
            kind.as_str()
        )))
    }

    fn await_reply(
        &mut self,
        seq: u8,
        kind: MessageKind,
        wait: Duration,
    ) -> Result<Option<ReplyBody>> {
        let deadline = std::time::Instant::now() + wait;
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            let Some(bytes) = self.link.receive(left).map_err(|e| self.port_error(e))? else {
                return Ok(None);
            };
            // A reply to an earlier attempt, or one the link could not vouch for: skip it.
            match self.codec.decode_reply(&bytes) {
                Ok((s, Reply { kind: k, body })) if s == seq && k == kind => return Ok(Some(body)),
                _ => continue,
            }
        }
    }

    fn refused(&self, kind: MessageKind, code: u16) -> Error {
        Error::Device(format!(
            "IRB2000 controller on {} refused {}: {} (code {code})",
            self.port_name(),
            kind.as_str(),
            self.codec.profile().error_name(code)
        ))
    }

    fn unexpected(&self, kind: MessageKind, body: &ReplyBody) -> Error {
        Error::Device(format!(
            "IRB2000 controller on {} answered {} with {body:?}",
            self.port_name(),
            kind.as_str()
        ))
    }

    fn check_joint_target(&self, target: &[f64]) -> Result<()> {
        if target.len() != self.limits.len() {
            return Err(Error::Invalid(format!(
                "joint target has {} values, the controller has {} joints",
                target.len(),
                self.limits.len()
            )));
        }
        for (i, (&q, &(lo, hi))) in target.iter().zip(&self.limits).enumerate() {
            if !(q >= lo && q <= hi) {
                return Err(Error::Invalid(format!(
                    "joint {} target {:.4} deg is outside its limits [{:.4}, {:.4}] deg; nothing was sent",
                    i + 1,
                    q.to_degrees(),
                    lo.to_degrees(),
                    hi.to_degrees()
                )));
            }
        }
        Ok(())
    }

    fn check_may_move(&self) -> Result<()> {
        if self.move_outcome_unknown {
            return Err(Error::Invalid(format!(
                "the outcome of the last move on {} is unknown (its reply was lost); read the status before moving again",
                self.port_name()
            )));
        }
        Ok(())
    }

    fn run_move(&mut self, request: Request) -> Result<()> {
        let kind = request.kind();
        self.move_outcome_unknown = true;
        let body = self.exchange(&request)?;
        // A reply, positive or not, says what happened: the outcome is known again.
        self.move_outcome_unknown = false;
        match body {
            ReplyBody::Done => Ok(()),
            ReplyBody::Rejected(code) => Err(self.refused(kind, code)),
            other => Err(self.unexpected(kind, &other)),
        }
    }
}

impl RobotController for ArapController {
    fn joints(&mut self) -> Result<Vec<f64>> {
        match self.exchange(&Request::ReadJoints)? {
            ReplyBody::Joints(q) => Ok(q),
            ReplyBody::Rejected(code) => Err(self.refused(MessageKind::ReadJoints, code)),
            other => Err(self.unexpected(MessageKind::ReadJoints, &other)),
        }
    }

    fn tcp(&mut self) -> Result<Isometry3<f64>> {
        match self.exchange(&Request::ReadTcp)? {
            ReplyBody::Tcp(pose) => Ok(pose),
            ReplyBody::Rejected(code) => Err(self.refused(MessageKind::ReadTcp, code)),
            other => Err(self.unexpected(MessageKind::ReadTcp, &other)),
        }
    }

    fn move_joints(&mut self, target: &[f64]) -> Result<()> {
        self.check_joint_target(target)?;
        self.check_may_move()?;
        self.run_move(Request::MoveJoints(target.to_vec()))
    }

    fn move_linear(&mut self, target: &Isometry3<f64>) -> Result<()> {
        self.check_may_move()?;
        // Encode first so an out-of-range target is refused before anything is sent.
        self.codec
            .encode_request(0, &Request::MoveLinear(*target))
            .map_err(|e| Error::Invalid(format!("move_linear target: {e}; nothing was sent")))?;
        self.run_move(Request::MoveLinear(*target))
    }

    fn status(&mut self) -> Result<ControllerStatus> {
        match self.exchange(&Request::ReadStatus)? {
            ReplyBody::Status(report) => {
                self.move_outcome_unknown = false;
                let profile = self.codec.profile();
                Ok(ControllerStatus {
                    ready: report.ready,
                    errors: report
                        .errors
                        .iter()
                        .map(|c| profile.error_name(*c))
                        .collect(),
                })
            }
            ReplyBody::Rejected(code) => Err(self.refused(MessageKind::ReadStatus, code)),
            other => Err(self.unexpected(MessageKind::ReadStatus, &other)),
        }
    }
}
