//! Simulators of a job (`[simulator.NAME]`): components of kind `simulator`, shipped by a
//! plugin with its client components, that serve a controller's or a device's real protocol on
//! an endpoint (a pseudo-terminal path, or `host:port`), so the job's client components run
//! exactly as they would on a real cell.
//!
//! ```toml
//! [simulator.arap]                   # starts simulator component `arap` (the section's name)
//! simulator = "arap"                 # optional: the simulator component, when not NAME
//! plugin = "virtual-controller"      # the rest of the table is the simulator's settings
//! settings = { cell = "main", seed = 1 }
//!
//! [controller.settings.port]
//! path = "${simulator.arap}"         # replaced by the simulator's endpoint
//! ```
//!
//! The host knows no protocol: it creates each simulator through the plugin registry, in the
//! order of the section names, and replaces `${simulator.NAME}` in every string of the
//! `[controller]` and `[device]` settings with that simulator's endpoint. The simulators stop
//! when [`Simulators`] is dropped.

use std::collections::BTreeMap;

use anyhow::{Context, bail};
use robcal_sdk::Simulator;
use serde::Deserialize;

use crate::components::ComponentSource;

/// `[simulator]`: the simulators a job starts before it opens its controller and device, by
/// section name; each table is the simulator's settings (plus the host's `simulator` key).
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(transparent)]
pub struct SimulatorSection(pub BTreeMap<String, toml::Table>);

/// One running simulator.
struct Running {
    /// `simulator.NAME`, as `${simulator.NAME}` names it.
    placeholder: String,
    endpoint: String,
    simulator: Box<dyn Simulator>,
}

/// The running simulators of a job; they stop when this is dropped.
pub struct Simulators {
    running: Vec<Running>,
}

impl std::fmt::Debug for Simulators {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_map()
            .entries(self.running.iter().map(|s| (&s.placeholder, &s.endpoint)))
            .finish()
    }
}

impl Simulators {
    /// No simulators: settings pass through unchanged.
    pub fn none() -> Simulators {
        Simulators {
            running: Vec::new(),
        }
    }

    /// Creates every simulator of `section` through `components`, in the order of their names
    /// (a simulated device may attach to the cell a simulated controller created before it).
    /// `context` names the job file.
    pub fn start(
        section: Option<&SimulatorSection>,
        components: &dyn ComponentSource,
        context: &str,
    ) -> anyhow::Result<Simulators> {
        let mut sims = Simulators::none();
        for (name, table) in section.map(|s| &s.0).into_iter().flatten() {
            let what = format!("{context} [simulator.{name}]");
            let mut settings = table.clone();
            let component = match settings.remove("simulator") {
                None => name.clone(),
                Some(toml::Value::String(component)) => component,
                Some(other) => bail!(
                    "{what}: simulator = {other}: expected the name of a simulator component, \
                     e.g. simulator = \"{name}\""
                ),
            };
            let text = toml::to_string(&settings)
                .with_context(|| format!("{what}: cannot write its settings"))?;
            let simulator = components.create::<dyn Simulator>(&component, &text, &what)?;
            let endpoint = simulator
                .endpoint()
                .with_context(|| format!("{what}: simulator `{component}` has no endpoint"))?;
            tracing::debug!(simulator = %component, %endpoint, "simulator started");
            sims.running.push(Running {
                placeholder: format!("simulator.{name}"),
                endpoint,
                simulator,
            });
        }
        Ok(sims)
    }

    /// The endpoint of a simulator by its placeholder name (`"simulator.arap"`).
    pub fn endpoint(&self, placeholder: &str) -> Option<&str> {
        self.running
            .iter()
            .find(|s| s.placeholder == placeholder)
            .map(|s| s.endpoint.as_str())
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
                    "{what}: `{s}` has an unterminated `${{`; expected `${{simulator.NAME}}` for a [simulator.NAME] section"
                );
            };
            let name = &rest[start + 2..start + len];
            let Some(path) = self.endpoint(name) else {
                bail!(
                    "{what}: `${{{name}}}` names no running simulator; expected one of {} (one per [simulator.NAME] section)",
                    if self.running.is_empty() {
                        "none: the job has no [simulator]".to_string()
                    } else {
                        self.running
                            .iter()
                            .map(|s| format!("`${{{}}}`", s.placeholder))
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

    /// Stops the simulators and reports the first error one of them ended with.
    pub fn stop(mut self) -> anyhow::Result<()> {
        self.shutdown()
    }

    fn shutdown(&mut self) -> anyhow::Result<()> {
        let mut outcome = Ok(());
        for mut s in self.running.drain(..) {
            let result = s
                .simulator
                .stop()
                .with_context(|| format!("[{}] on {}", s.placeholder, s.endpoint));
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A simulator that only has an endpoint.
    struct Fixed(&'static str);
    impl Simulator for Fixed {
        fn endpoint(&self) -> robcal_sdk::Result<String> {
            Ok(self.0.into())
        }
        fn stop(&mut self) -> robcal_sdk::Result<()> {
            Ok(())
        }
    }

    fn with_paths() -> Simulators {
        let mut s = Simulators::none();
        s.running.push(Running {
            placeholder: "simulator.arap".into(),
            endpoint: "/dev/pts/7".into(),
            simulator: Box::new(Fixed("/dev/pts/7")),
        });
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
