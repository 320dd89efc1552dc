//! `ArapServer`: the controller side of the link, serving a [`ControllerBackend`].
//!
//! The virtual cell implements the backend with its simulated robot and runs the server on
//! one end of a `TTYPort::pair()`, while an [`super::ArapController`] opens the other end.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use nalgebra::Isometry3;
use robcal_sdk::{Error, Result};
use robcal_serial_link::{ByteStream, FaultSettings, RequestFate, RequestFaults, simulator_stream};
use serde::Deserialize;

use super::message::{ArapCodec, ArapError, Reply, ReplyBody, Request, StatusReport};
use super::profile::{ArapProfile, error_codes};
use crate::adlp10::{Adlp10Link, Adlp10Profile, LinkError, LinkStats, Role};

/// A controller error code (see [`ArapProfile::errors`] for names).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ErrorCode(pub u16);

/// What the simulated controller does. Joint values in rad, lengths in mm.
pub trait ControllerBackend: Send {
    /// The current joint values (rad).
    fn joints(&mut self) -> std::result::Result<Vec<f64>, ErrorCode>;
    /// The TCP pose the controller computes (mm).
    fn tcp(&mut self) -> std::result::Result<Isometry3<f64>, ErrorCode>;
    /// Moves to a joint target (rad), returning when it is reached.
    fn move_joints(&mut self, target: &[f64]) -> std::result::Result<(), ErrorCode>;
    /// Moves the TCP to a pose (mm), returning when it is reached.
    fn move_linear(&mut self, target: &Isometry3<f64>) -> std::result::Result<(), ErrorCode>;
    /// Readiness and active error codes.
    fn status(&mut self) -> StatusReport;
}

/// Settings of an [`ArapServer`] (all optional; a job file's simulator table).
///
/// ```toml
/// trace_file = "controller.trace"
/// [link]    # ADLP10 profile overrides (must match the client's)
/// [arap]    # ARAP profile overrides (must match the client's)
/// [faults]  # see robcal_serial_link::FaultSettings
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ArapServerSettings {
    /// ADLP10 link profile.
    #[serde(default)]
    pub link: Adlp10Profile,
    /// ARAP application profile.
    #[serde(default)]
    pub arap: ArapProfile,
    /// Faults to inject.
    #[serde(default)]
    pub faults: FaultSettings,
    /// Where to record the session's raw bytes, if anywhere.
    #[serde(default)]
    pub trace_file: Option<PathBuf>,
}

impl ArapServerSettings {
    /// Parses and validates the settings' TOML text.
    pub fn from_toml(text: &str) -> Result<Self> {
        let s: ArapServerSettings = toml::from_str(text)
            .map_err(|e| Error::Config(format!("IRB2000 ARAP simulator settings: {e}")))?;
        s.link.validate()?;
        s.arap.validate()?;
        s.faults.validate()?;
        Ok(s)
    }
}

/// How a serving session ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServeSummary {
    /// Requests received (repeats included).
    pub requests: u64,
    /// Repeated requests answered from memory.
    pub repeats: u64,
    /// Requests ignored by fault injection.
    pub ignored: u64,
    /// The server hung up by fault injection.
    pub disconnected: bool,
    /// Link counters.
    pub link: LinkStats,
}

/// The controller side of the ARAP/ADLP10 link.
pub struct ArapServer<B> {
    link: Option<Adlp10Link<Box<dyn ByteStream>>>,
    codec: ArapCodec,
    backend: B,
    faults: RequestFaults,
    /// The last request answered and its reply, to answer a repeat without executing it again.
    last: Option<(Vec<u8>, Vec<u8>)>,
    summary: ServeSummary,
}

impl<B> std::fmt::Debug for ArapServer<B> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArapServer")
            .field("summary", &self.summary)
            .finish_non_exhaustive()
    }
}

impl<B: ControllerBackend> ArapServer<B> {
    /// A server on `stream` (e.g. a pty master) for `backend`.
    pub fn new(
        stream: impl ByteStream + 'static,
        settings: &ArapServerSettings,
        backend: B,
    ) -> Result<Self> {
        let stream = simulator_stream(
            Box::new(stream),
            settings.trace_file.as_deref(),
            &settings.faults,
        )
        .map_err(|e| Error::Config(format!("trace_file: {e}")))?;
        Ok(ArapServer {
            link: Some(Adlp10Link::new(
                stream,
                settings.link.clone(),
                Role::Controller,
            )),
            codec: ArapCodec::new(settings.arap.clone()),
            backend,
            faults: RequestFaults::new(&settings.faults),
            last: None,
            summary: ServeSummary {
                requests: 0,
                repeats: 0,
                ignored: 0,
                disconnected: false,
                link: LinkStats::default(),
            },
        })
    }

    /// The backend.
    pub fn backend_mut(&mut self) -> &mut B {
        &mut self.backend
    }

    /// What the server has done so far.
    pub fn summary(&self) -> ServeSummary {
        let mut s = self.summary;
        if let Some(link) = &self.link {
            s.link = link.stats();
        }
        s
    }

    /// Serves requests until `stop` is set, the port fails or fault injection hangs up.
    /// A port error is returned; a stop or a hang-up ends with `Ok`.
    pub fn serve_until(&mut self, stop: &AtomicBool) -> Result<ServeSummary> {
        while !stop.load(Ordering::Relaxed) && self.link.is_some() {
            self.serve_one(Duration::from_millis(50))?;
        }
        Ok(self.summary())
    }

    /// Waits up to `timeout` for one request and answers it; `Ok(false)` if none came.
    pub fn serve_one(&mut self, timeout: Duration) -> Result<bool> {
        let Some(link) = self.link.as_mut() else {
            return Ok(false);
        };
        let request = match link.receive(timeout) {
            Ok(Some(bytes)) => bytes,
            Ok(None) => return Ok(false),
            Err(e) => return Err(Error::Device(format!("IRB2000 simulator: {e}"))),
        };
        self.summary.requests += 1;
        match self.faults.next_request() {
            RequestFate::Answer => {}
            RequestFate::Ignore => {
                self.summary.ignored += 1;
                return Ok(true);
            }
            RequestFate::Disconnect => {
                self.summary.link = link.stats();
                self.summary.disconnected = true;
                // Dropping the stream closes the port: the client sees the line go dead.
                self.link = None;
                return Ok(true);
            }
        }
        let reply = match &self.last {
            Some((req, rep)) if *req == request => {
                self.summary.repeats += 1;
                rep.clone()
            }
            _ => {
                let rep = self.answer(&request);
                self.last = Some((request, rep.clone()));
                rep
            }
        };
        let link = self.link.as_mut().expect("link present: checked above");
        match link.send(&reply) {
            // The client will ask again with the same sequence number.
            Ok(()) | Err(LinkError::NotAcknowledged { .. }) | Err(LinkError::TooLong { .. }) => {
                Ok(true)
            }
            Err(e) => Err(Error::Device(format!("IRB2000 simulator: {e}"))),
        }
    }

    /// Executes a request and encodes the reply.
    fn answer(&mut self, bytes: &[u8]) -> Vec<u8> {
        let (seq, request) = match self.codec.decode_request(bytes) {
            Ok(r) => r,
            Err(_) => {
                let code = bytes.first().copied().unwrap_or(0);
                let seq = bytes.get(1).copied().unwrap_or(0);
                let unknown = matches!(
                    self.codec.decode_request(&[code, seq]),
                    Err(ArapError::UnknownCode(_))
                );
                let error = if unknown {
                    error_codes::UNKNOWN_MESSAGE
                } else {
                    error_codes::BAD_MESSAGE
                };
                return self.codec.encode_raw_rejection(code, seq, error);
            }
        };
        let kind = request.kind();
        let body = match request {
            Request::ReadJoints => self.backend.joints().map(ReplyBody::Joints),
            Request::ReadTcp => self.backend.tcp().map(ReplyBody::Tcp),
            Request::MoveJoints(q) => self.backend.move_joints(&q).map(|()| ReplyBody::Done),
            Request::MoveLinear(p) => self.backend.move_linear(&p).map(|()| ReplyBody::Done),
            Request::ReadStatus => Ok(ReplyBody::Status(self.backend.status())),
        }
        .unwrap_or_else(|ErrorCode(c)| ReplyBody::Rejected(c));
        let reply = Reply { kind, body };
        self.codec
            .encode_reply(seq, &reply)
            // A backend value the format cannot carry is the backend's fault: say so by code.
            .unwrap_or_else(|_| {
                self.codec.encode_raw_rejection(
                    self.codec.code(kind),
                    seq,
                    error_codes::BAD_MESSAGE,
                )
            })
    }
}
