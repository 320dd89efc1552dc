//! Serial simulators of a job (`[simulator]`): a simulated controller and measuring device
//! served on pseudo-terminals with the real wire protocols, so the job's serial client
//! components (`irb2000-arap`, `romer`) run exactly as they would on a real cell.
//!
//! ```toml
//! [simulator.arap]                   # an IRB2000 S3 controller speaking ARAP over ADLP10
//! plugin = "virtual-controller"      # the controller component behind it (any plugin's)
//! settings = { cell = "main", seed = 1 }
//! server = { faults = { corrupt_probability = 0.01 } }  # ArapServerSettings: link, arap, faults, trace_file
//!
//! [simulator.romer]                  # a ROMER arm sending ASCII point records
//! plugin = "virtual-arm"             # the measuring-device component behind it
//! settings = { cell = "main" }
//! server = { }                       # RomerServerSettings: format, faults, button_period_ms, trace_file
//!
//! [controller.settings.port]
//! path = "${simulator.arap}"         # replaced by the simulator's pseudo-terminal path
//! ```
//!
//! The host builds the simulated components through the plugin registry (the ABI), like any
//! other component, and runs the protocol servers of `robcal-irb2000-link` and
//! `robcal-romer-link` on its own threads. `${simulator.arap}` and `${simulator.romer}` are
//! replaced in every string of the `[controller]` and `[device]` settings.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

use anyhow::{Context, bail};
use nalgebra::Isometry3;
use robcal_irb2000_link::arap::{
    ArapProfile, ArapServer, ArapServerSettings, ControllerBackend, ErrorCode, StatusReport,
    error_codes,
};
use robcal_romer_link::{RomerBackend, RomerServer, RomerServerSettings};
use robcal_sdk::{Measurement, MeasurementDevice, RobotController};
use robcal_serial_link::{ByteStream, FaultSettings, ReceiveFaultStream, SerialStream, TTYPort};
use serde::Deserialize;

use crate::components::ComponentSource;

/// `[simulator]`: the simulators a job starts before it opens its controller and device.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SimulatorSection {
    /// An IRB2000 controller simulator (ARAP over ADLP10); its path is `${simulator.arap}`.
    pub arap: Option<SimulatedPort>,
    /// A ROMER arm simulator (ASCII point records); its path is `${simulator.romer}`.
    pub romer: Option<SimulatedPort>,
}

/// One simulator: the component it serves and the protocol server's settings.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulatedPort {
    /// The simulated component's name (a controller for `arap`, a device for `romer`).
    pub plugin: String,
    /// The simulated component's own settings.
    #[serde(default)]
    pub settings: toml::Table,
    /// The protocol server's settings: profiles (must match the client's), faults on what
    /// the simulator sends, trace.
    #[serde(default)]
    pub server: toml::Table,
    /// Faults on what the simulator receives (the client's direction): `seed`,
    /// `corrupt_probability`, `drop_probability` (see `robcal_serial_link::ReceiveFaultStream`).
    #[serde(default)]
    pub receive_faults: FaultSettings,
}

/// The running simulators of a job; they stop when this is dropped.
pub struct Simulators {
    /// `(placeholder name, pty path)`, e.g. `("simulator.arap", "/dev/pts/4")`.
    paths: Vec<(&'static str, String)>,
    stop: Arc<AtomicBool>,
    threads: Vec<(&'static str, JoinHandle<robcal_sdk::Result<()>>)>,
    /// The slave ends stay open so a terminal does not hang up between client opens.
    _slaves: Vec<TTYPort>,
}

impl std::fmt::Debug for Simulators {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Simulators")
            .field("paths", &self.paths)
            .finish_non_exhaustive()
    }
}

impl Simulators {
    /// No simulators: settings pass through unchanged.
    pub fn none() -> Simulators {
        Simulators {
            paths: Vec::new(),
            stop: Arc::new(AtomicBool::new(false)),
            threads: Vec::new(),
            _slaves: Vec::new(),
        }
    }

    /// Builds the simulated components (the ARAP controller first: a simulated device may
    /// attach to the cell it creates) and starts their servers. `context` names the job file.
    pub fn start(
        section: Option<&SimulatorSection>,
        components: &dyn ComponentSource,
        context: &str,
    ) -> anyhow::Result<Simulators> {
        let mut sims = Simulators::none();
        let Some(section) = section else {
            return Ok(sims);
        };
        if let Some(arap) = &section.arap {
            let what = "[simulator.arap]";
            let server = ArapServerSettings::from_toml(&table_text(&arap.server))
                .map_err(|e| anyhow::anyhow!("{context}: {what} server: {e}"))?;
            let controller = components
                .controller(&arap.plugin, &table_text(&arap.settings), context)
                .with_context(|| format!("{what} plugin `{}`", arap.plugin))?;
            let backend = ControllerOnLink {
                inner: controller,
                profile: server.arap.clone(),
            };
            let (master, path, slave) = pty(what, &arap.receive_faults)?;
            let mut server = ArapServer::new(master, &server, backend)
                .map_err(|e| anyhow::anyhow!("{context}: {what} server: {e}"))?;
            let stop = sims.stop.clone();
            sims.threads.push((
                "ARAP",
                std::thread::spawn(move || server.serve_until(&stop).map(|_| ())),
            ));
            sims.paths.push(("simulator.arap", path));
            sims._slaves.push(slave);
        }
        if let Some(romer) = &section.romer {
            let what = "[simulator.romer]";
            let server = RomerServerSettings::from_toml(&table_text(&romer.server))
                .map_err(|e| anyhow::anyhow!("{context}: {what} server: {e}"))?;
            let device = components
                .device(&romer.plugin, &table_text(&romer.settings), context)
                .with_context(|| format!("{what} plugin `{}`", romer.plugin))?;
            let (master, path, slave) = pty(what, &romer.receive_faults)?;
            let mut server = RomerServer::new(master, &server, DeviceOnLink(device))
                .map_err(|e| anyhow::anyhow!("{context}: {what} server: {e}"))?;
            let stop = sims.stop.clone();
            sims.threads.push((
                "ROMER",
                std::thread::spawn(move || server.serve_until(&stop).map(|_| ())),
            ));
            sims.paths.push(("simulator.romer", path));
            sims._slaves.push(slave);
        }
        Ok(sims)
    }

    /// The pseudo-terminal path of a simulator (`"simulator.arap"`, `"simulator.romer"`).
    pub fn path(&self, name: &str) -> Option<&str> {
        self.paths
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, p)| p.as_str())
    }

    /// `table` with every `${simulator.…}` in its strings replaced by the simulator's path.
    /// `what` names the table (`[controller.settings]`) in the error for an unknown name.
    pub fn substitute(&self, table: &toml::Table, what: &str) -> anyhow::Result<toml::Table> {
        let mut out = table.clone();
        for (_, value) in out.iter_mut() {
            self.substitute_value(value, what)?;
        }
        Ok(out)
    }

    fn substitute_value(&self, value: &mut toml::Value, what: &str) -> anyhow::Result<()> {
        match value {
            toml::Value::String(s) => *s = self.substitute_str(s, what)?,
            toml::Value::Array(items) => {
                for v in items {
                    self.substitute_value(v, what)?;
                }
            }
            toml::Value::Table(t) => {
                for (_, v) in t.iter_mut() {
                    self.substitute_value(v, what)?;
                }
            }
            _ => {}
        }
        Ok(())
    }

    fn substitute_str(&self, s: &str, what: &str) -> anyhow::Result<String> {
        let mut out = String::new();
        let mut rest = s;
        while let Some(start) = rest.find("${") {
            let Some(len) = rest[start..].find('}') else {
                bail!(
                    "{what}: `{s}` has an unterminated `${{`; expected `${{simulator.arap}}` or `${{simulator.romer}}`"
                );
            };
            let name = &rest[start + 2..start + len];
            let Some(path) = self.path(name) else {
                bail!(
                    "{what}: `${{{name}}}` names no running simulator; expected one of {} (from a [simulator.arap] or [simulator.romer] section)",
                    if self.paths.is_empty() {
                        "none: the job has no [simulator]".to_string()
                    } else {
                        self.paths
                            .iter()
                            .map(|(n, _)| format!("`${{{n}}}`"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    }
                );
            };
            out.push_str(&rest[..start]);
            out.push_str(path);
            rest = &rest[start + len + 1..];
        }
        out.push_str(rest);
        Ok(out)
    }

    /// Stops the servers and reports the first error one of them ended with.
    pub fn stop(mut self) -> anyhow::Result<()> {
        self.shutdown()
    }

    fn shutdown(&mut self) -> anyhow::Result<()> {
        self.stop.store(true, Ordering::Relaxed);
        let mut outcome = Ok(());
        for (name, thread) in self.threads.drain(..) {
            let result = match thread.join() {
                Ok(r) => r.map_err(|e| anyhow::anyhow!("{name} simulator: {e}")),
                Err(_) => Err(anyhow::anyhow!("{name} simulator thread panicked")),
            };
            if outcome.is_ok() {
                outcome = result;
            }
        }
        outcome
    }
}

impl Drop for Simulators {
    fn drop(&mut self) {
        if let Err(e) = self.shutdown() {
            tracing::warn!("{e:#}");
        }
    }
}

fn table_text(t: &toml::Table) -> String {
    toml::to_string(t).unwrap_or_default()
}

/// A pseudo-terminal pair `(server end, client path, slave kept open)`, the server end
/// spoiling what it receives when `receive_faults` say so.
fn pty(
    what: &str,
    receive_faults: &FaultSettings,
) -> anyhow::Result<(Box<dyn ByteStream>, String, TTYPort)> {
    receive_faults
        .validate()
        .map_err(|e| anyhow::anyhow!("{what} receive_faults: {e}"))?;
    let (master, path, slave) = SerialStream::pty_pair()
        .with_context(|| format!("{what}: cannot open a pseudo-terminal"))?;
    let master: Box<dyn ByteStream> = if receive_faults.is_none() {
        Box::new(master)
    } else {
        Box::new(ReceiveFaultStream::new(master, receive_faults))
    };
    Ok((master, path, slave))
}

/// A controller component as the backend of the ARAP server.
struct ControllerOnLink {
    inner: Box<dyn RobotController>,
    profile: ArapProfile,
}

impl ControllerOnLink {
    /// The ARAP code for a failed request: the component's status names why (its first
    /// error), the profile's error table gives that name's code.
    fn refusal(&mut self) -> ErrorCode {
        let code = match self.inner.status() {
            Ok(status) => status
                .errors
                .first()
                .map(|name| {
                    self.profile
                        .error_code(name)
                        .unwrap_or(error_codes::BAD_MESSAGE)
                })
                .unwrap_or(error_codes::NOT_READY),
            Err(_) => error_codes::NOT_READY,
        };
        ErrorCode(code)
    }
}

impl ControllerBackend for ControllerOnLink {
    fn joints(&mut self) -> Result<Vec<f64>, ErrorCode> {
        self.inner.joints().map_err(|_| self.refusal())
    }

    fn tcp(&mut self) -> Result<Isometry3<f64>, ErrorCode> {
        self.inner.tcp().map_err(|_| self.refusal())
    }

    fn move_joints(&mut self, target: &[f64]) -> Result<(), ErrorCode> {
        self.inner.move_joints(target).map_err(|_| self.refusal())
    }

    fn move_linear(&mut self, target: &Isometry3<f64>) -> Result<(), ErrorCode> {
        self.inner.move_linear(target).map_err(|_| self.refusal())
    }

    fn status(&mut self) -> StatusReport {
        match self.inner.status() {
            Ok(s) => StatusReport {
                ready: s.ready,
                errors: s
                    .errors
                    .iter()
                    .map(|n| {
                        self.profile
                            .error_code(n)
                            .unwrap_or(error_codes::BAD_MESSAGE)
                    })
                    .collect(),
            },
            Err(_) => StatusReport {
                ready: false,
                errors: vec![error_codes::NOT_READY],
            },
        }
    }
}

/// A measuring-device component as the backend of the ROMER server.
struct DeviceOnLink(Box<dyn MeasurementDevice>);

impl RomerBackend for DeviceOnLink {
    fn measure(&mut self) -> robcal_sdk::Result<Measurement> {
        self.0.measure()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_paths() -> Simulators {
        let mut s = Simulators::none();
        s.paths.push(("simulator.arap", "/dev/pts/7".into()));
        s
    }

    #[test]
    fn placeholders_are_replaced_in_nested_strings() {
        let t: toml::Table = toml::from_str(
            "a = 1\n[port]\npath = \"${simulator.arap}\"\nx = [\"<${simulator.arap}>\"]\n",
        )
        .unwrap();
        let out = with_paths()
            .substitute(&t, "[controller.settings]")
            .unwrap();
        assert_eq!(out["port"]["path"].as_str(), Some("/dev/pts/7"));
        assert_eq!(out["port"]["x"][0].as_str(), Some("</dev/pts/7>"));
        assert_eq!(out["a"].as_integer(), Some(1));
    }

    #[test]
    fn unknown_placeholder_is_named() {
        let t: toml::Table = toml::from_str("path = \"${simulator.romer}\"\n").unwrap();
        let err = with_paths()
            .substitute(&t, "[device.settings]")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("[device.settings]") && err.contains("simulator.romer"),
            "{err}"
        );
        assert!(err.contains("${simulator.arap}"), "{err}");
        let err = Simulators::none()
            .substitute(&t, "[device.settings]")
            .unwrap_err()
            .to_string();
        assert!(err.contains("no [simulator]"), "{err}");
    }
}
