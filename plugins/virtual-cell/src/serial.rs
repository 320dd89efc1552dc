//! The virtual cell's serial simulators, components of kind `simulator`: [`ArapSimulator`]
//! serves a [`VirtualController`] as an IRB2000 controller (ARAP over ADLP10,
//! [`ArapServer`]) and [`RomerSimulator`] a [`VirtualArm`] as a ROMER arm
//! ([`RomerServer`]), each on a pseudo-terminal ([`PtyServer`]), so the real ARAP/ROMER client
//! plugins can be driven against the simulated cell.
//!
//! Settings (a job's `[simulator.arap]` / `[simulator.romer]` table):
//!
//! ```toml
//! plugin = "virtual-controller"   # the simulated component: `virtual-controller` (arap),
//!                                 # `virtual-arm` (romer); the default, and the only choice
//! settings = { cell = "main" }    # that component's settings
//! server = { }                    # ArapServerSettings / RomerServerSettings: profiles,
//!                                 # faults on what the simulator sends, trace_file
//! receive_faults = { }            # faults on what it receives (robcal_serial_link::FaultSettings)
//! ```
//!
//! A simulated arm attaches to the cell of a simulated controller created before it, in the
//! same library (cells are process-global).

use std::sync::atomic::AtomicBool;

use nalgebra::Isometry3;
use robcal_irb2000_link::arap::{
    ArapProfile, ArapServer, ArapServerSettings, ControllerBackend, ErrorCode, StatusReport,
    error_codes,
};
use robcal_romer_link::{RomerBackend, RomerServer, RomerServerSettings};
use robcal_sdk::{Error, Measurement, MeasurementDevice, Result, RobotController, Simulator};
use robcal_serial_link::{FaultSettings, PtyServer};
use serde::Deserialize;

use crate::arm::VirtualArm;
use crate::controller::VirtualController;

/// The settings of a simulator of the virtual cell (see the module docs).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SimulatorSettings {
    plugin: Option<String>,
    #[serde(default)]
    settings: toml::Table,
    #[serde(default)]
    server: toml::Table,
    #[serde(default)]
    receive_faults: FaultSettings,
}

impl SimulatorSettings {
    /// Parses the settings of simulator `simulator`, which serves component `component`.
    fn from_toml(text: &str, simulator: &str, component: &str) -> Result<SimulatorSettings> {
        let what = format!("virtual-cell simulator `{simulator}` settings");
        let settings: SimulatorSettings =
            toml::from_str(text).map_err(|e| Error::Config(format!("{what}: {e}")))?;
        if let Some(plugin) = &settings.plugin
            && plugin != component
        {
            return Err(Error::Config(format!(
                "{what}: plugin = \"{plugin}\": this simulator serves the virtual cell's \
                 `{component}` only"
            )));
        }
        Ok(settings)
    }
}

fn table_text(table: &toml::Table, what: &str) -> Result<String> {
    toml::to_string(table).map_err(|e| Error::Config(format!("{what}: {e}")))
}

/// An IRB2000 controller simulator: the cell's [`VirtualController`] behind an ARAP server on
/// a pseudo-terminal. Its endpoint is the terminal's path.
#[derive(Debug)]
pub struct ArapSimulator(PtyServer);

impl ArapSimulator {
    /// Creates the cell (the controller's settings), then serves it.
    pub fn from_settings(text: &str) -> Result<ArapSimulator> {
        let s = SimulatorSettings::from_toml(text, "arap", "virtual-controller")?;
        let server = ArapServerSettings::from_toml(&table_text(&s.server, "server")?)?;
        let controller = VirtualController::from_settings(&table_text(&s.settings, "settings")?)?;
        let backend = ControllerOnLink {
            inner: controller,
            profile: server.arap.clone(),
        };
        PtyServer::start("ARAP", &s.receive_faults, |stream| {
            let mut server = ArapServer::new(stream, &server, backend)?;
            Ok(move |stop: &AtomicBool| server.serve_until(stop).map(|_| ()))
        })
        .map(ArapSimulator)
    }
}

impl Simulator for ArapSimulator {
    fn endpoint(&self) -> Result<String> {
        Ok(self.0.path().to_owned())
    }

    fn stop(&mut self) -> Result<()> {
        self.0.stop()
    }
}

/// A ROMER arm simulator: a [`VirtualArm`] of the cell behind a ROMER server on a
/// pseudo-terminal. Its endpoint is the terminal's path.
#[derive(Debug)]
pub struct RomerSimulator(PtyServer);

impl RomerSimulator {
    /// Attaches the arm to its cell (which must exist), then serves it.
    pub fn from_settings(text: &str) -> Result<RomerSimulator> {
        let s = SimulatorSettings::from_toml(text, "romer", "virtual-arm")?;
        let server = RomerServerSettings::from_toml(&table_text(&s.server, "server")?)?;
        let arm = VirtualArm::from_settings(&table_text(&s.settings, "settings")?)?;
        PtyServer::start("ROMER", &s.receive_faults, |stream| {
            let mut server = RomerServer::new(stream, &server, arm)?;
            Ok(move |stop: &AtomicBool| server.serve_until(stop).map(|_| ()))
        })
        .map(RomerSimulator)
    }
}

impl Simulator for RomerSimulator {
    fn endpoint(&self) -> Result<String> {
        Ok(self.0.path().to_owned())
    }

    fn stop(&mut self) -> Result<()> {
        self.0.stop()
    }
}

/// The virtual controller as the backend of the ARAP server: a refusal is answered with the
/// code the profile's error table gives the name the controller's status reports.
struct ControllerOnLink {
    inner: VirtualController,
    profile: ArapProfile,
}

impl ControllerOnLink {
    /// The ARAP code of `name` (`joint-limit`, …); a name the profile lacks is a bad message.
    fn code(&self, name: &str) -> u16 {
        self.profile
            .error_code(name)
            .unwrap_or(error_codes::BAD_MESSAGE)
    }

    /// The ARAP code for a failed request: the status names why (its first error); "not
    /// ready" when it names nothing or the cell is gone (replaced by a newer controller).
    fn refusal(&mut self) -> ErrorCode {
        let code = match self.inner.status() {
            Ok(status) => status
                .errors
                .first()
                .map_or(error_codes::NOT_READY, |name| self.code(name)),
            Err(_) => error_codes::NOT_READY,
        };
        ErrorCode(code)
    }
}

impl ControllerBackend for ControllerOnLink {
    fn joints(&mut self) -> std::result::Result<Vec<f64>, ErrorCode> {
        self.inner.joints().map_err(|_| self.refusal())
    }

    fn tcp(&mut self) -> std::result::Result<Isometry3<f64>, ErrorCode> {
        self.inner.tcp().map_err(|_| self.refusal())
    }

    fn move_joints(&mut self, target: &[f64]) -> std::result::Result<(), ErrorCode> {
        self.inner.move_joints(target).map_err(|_| self.refusal())
    }

    fn move_linear(&mut self, target: &Isometry3<f64>) -> std::result::Result<(), ErrorCode> {
        self.inner.move_linear(target).map_err(|_| self.refusal())
    }

    fn status(&mut self) -> StatusReport {
        match self.inner.status() {
            Ok(s) => StatusReport {
                ready: s.ready,
                errors: s.errors.iter().map(|n| self.code(n)).collect(),
            },
            Err(_) => StatusReport {
                ready: false,
                errors: vec![error_codes::NOT_READY],
            },
        }
    }
}

impl RomerBackend for VirtualArm {
    fn measure(&mut self) -> Result<Measurement> {
        MeasurementDevice::measure(self)
    }
}
