//! Settings of the `leica-emscon` device (its TOML table).

use std::path::PathBuf;

use robcal_leica_emscon_link::{Environment, StationaryMode};
use robcal_sdk::{Error, Result};
use serde::Deserialize;

/// Settings of a [`crate::LeicaTracker`].
///
/// ```toml
/// host = "192.168.0.1"        # the emScon server
/// port = 700
/// # or instead of host and port: address = "192.168.0.1:700" (e.g. a simulator's endpoint)
/// six_dof = false             # measure a 6-DoF probe (position and orientation)
/// connect_timeout_ms = 3000
/// reply_timeout_ms = 5000     # wait for each answer (a result: this plus the averaging time)
/// initialize_timeout_ms = 120000
/// initialize = true           # send Initialize at start
/// reconnects = 3              # new connections per request after a lost or silent one
/// retries = 5                 # further attempts per measurement (beam broken, busy …)
/// busy_wait_ms = 500          # pause before retrying a busy or unsettled tracker
/// search_distance_mm = 3000.0 # FindReflector distance when no better guess is known
/// uncertainty_mm = 0.015      # stated σ when the tracker reports none
/// trace_file = "tracker.trace"
///
/// [environment]               # the air the tracker computes refraction from
/// temperature_c = 20.0
/// pressure_mbar = 1013.25
/// humidity_percent = 50.0
///
/// [stationary]                # averaging of one measurement
/// measure_time_ms = 1000
/// use_adm = false
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeicaTrackerSettings {
    /// Host name or address of the emScon server.
    pub host: String,
    /// TCP port of the emScon server.
    #[serde(default = "default_port")]
    pub port: u16,
    /// Measure a 6-DoF probe (`ES_MM_6DStationary`) instead of a reflector.
    #[serde(default)]
    pub six_dof: bool,
    /// Wait for the connection to open (ms).
    #[serde(default = "default_connect_timeout_ms")]
    pub connect_timeout_ms: u64,
    /// Wait for each answer (ms).
    #[serde(default = "default_reply_timeout_ms")]
    pub reply_timeout_ms: u64,
    /// Wait for Initialize to finish (ms).
    #[serde(default = "default_initialize_timeout_ms")]
    pub initialize_timeout_ms: u64,
    /// Send Initialize at start.
    #[serde(default = "default_true")]
    pub initialize: bool,
    /// New connections per request after a lost, silent or garbled one.
    #[serde(default = "default_reconnects")]
    pub reconnects: u32,
    /// Further attempts per measurement after a retryable status.
    #[serde(default = "default_retries")]
    pub retries: u32,
    /// Pause before retrying a busy or unsettled tracker (ms).
    #[serde(default = "default_busy_wait_ms")]
    pub busy_wait_ms: u64,
    /// Distance handed to FindReflector when no better guess is known (mm).
    #[serde(default = "default_search_distance_mm")]
    pub search_distance_mm: f64,
    /// Stated σ (mm) when the tracker's result carries none.
    #[serde(default = "default_uncertainty_mm")]
    pub uncertainty_mm: f64,
    /// Where to record the session's packets, if anywhere.
    #[serde(default)]
    pub trace_file: Option<PathBuf>,
    /// The air, for the tracker's refraction correction.
    #[serde(default)]
    pub environment: Environment,
    /// Stationary-mode averaging.
    #[serde(default)]
    pub stationary: StationaryMode,
}

fn default_port() -> u16 {
    700
}
fn default_connect_timeout_ms() -> u64 {
    3000
}
fn default_reply_timeout_ms() -> u64 {
    5000
}
fn default_initialize_timeout_ms() -> u64 {
    120_000
}
fn default_true() -> bool {
    true
}
fn default_reconnects() -> u32 {
    3
}
fn default_retries() -> u32 {
    5
}
fn default_busy_wait_ms() -> u64 {
    500
}
fn default_search_distance_mm() -> f64 {
    3000.0
}
fn default_uncertainty_mm() -> f64 {
    0.015
}

impl LeicaTrackerSettings {
    /// Parses and validates the settings' TOML text.
    pub fn from_toml(text: &str) -> Result<Self> {
        let what = "Leica tracker settings";
        let mut table: toml::Table =
            toml::from_str(text).map_err(|e| Error::Config(format!("{what}: {e}")))?;
        if let Some(address) = table.remove("address") {
            split_address(&mut table, address)?;
        }
        let s: LeicaTrackerSettings = toml::Value::Table(table)
            .try_into()
            .map_err(|e| Error::Config(format!("{what}: {e}")))?;
        s.validate()?;
        Ok(s)
    }

    /// Checks host, timeouts, lengths and the air.
    pub fn validate(&self) -> Result<()> {
        if self.host.trim().is_empty() {
            return Err(Error::Config(
                "host: expected the emScon server's name or address".into(),
            ));
        }
        for (key, v) in [
            ("connect_timeout_ms", self.connect_timeout_ms),
            ("reply_timeout_ms", self.reply_timeout_ms),
            ("initialize_timeout_ms", self.initialize_timeout_ms),
        ] {
            if v == 0 {
                return Err(Error::Config(format!(
                    "{key}: expected a positive time (ms)"
                )));
            }
        }
        for (key, v) in [
            ("search_distance_mm", self.search_distance_mm),
            ("uncertainty_mm", self.uncertainty_mm),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Config(format!(
                    "{key}: expected a positive length (mm), got {v}"
                )));
            }
        }
        if self.stationary.measure_time_ms == 0 {
            return Err(Error::Config(
                "stationary.measure_time_ms: expected a positive time (ms)".into(),
            ));
        }
        self.environment.validate("environment")
    }

    /// `host:port`, for messages.
    pub fn endpoint(&self) -> String {
        format!("{}:{}", self.host, self.port)
    }
}

/// Replaces `address = "host:port"` by `host` and `port` in `table`.
fn split_address(table: &mut toml::Table, address: toml::Value) -> Result<()> {
    let bad = |why: &str| {
        Error::Config(format!(
            "Leica tracker settings: address = {address}: {why}; expected \"host:port\", \
             e.g. address = \"192.168.0.1:700\""
        ))
    };
    if table.contains_key("host") || table.contains_key("port") {
        return Err(bad("give either address or host and port, not both"));
    }
    let text = address.as_str().ok_or_else(|| bad("not a string"))?;
    let (host, port) = text.rsplit_once(':').ok_or_else(|| bad("no port"))?;
    let port: u16 = port
        .parse()
        .map_err(|_| bad("the port is not a number from 0 to 65535"))?;
    table.insert("host".into(), host.trim_matches(['[', ']']).into());
    table.insert("port".into(), i64::from(port).into());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_fill_everything_but_the_host() {
        let s = LeicaTrackerSettings::from_toml("host = \"10.0.0.5\"").unwrap();
        assert_eq!(s.endpoint(), "10.0.0.5:700");
        assert_eq!(s.stationary, StationaryMode::default());
        assert!(s.initialize && !s.six_dof);
    }

    #[test]
    fn an_address_gives_host_and_port() {
        let s = LeicaTrackerSettings::from_toml("address = \"127.0.0.1:4711\"").unwrap();
        assert_eq!((s.host.as_str(), s.port), ("127.0.0.1", 4711));
        let s = LeicaTrackerSettings::from_toml("address = \"[::1]:700\"").unwrap();
        assert_eq!(s.host, "::1");
    }

    #[test]
    fn bad_settings_are_named() {
        for (text, needle) in [
            ("", "missing field `host`"),
            ("host = \"h\"\nretry = 3", "unknown field `retry`"),
            ("host = \"h\"\nreply_timeout_ms = 0", "reply_timeout_ms"),
            ("host = \"h\"\nuncertainty_mm = -1.0", "uncertainty_mm"),
            (
                "host = \"h\"\n[environment]\npressure_mbar = 10.0",
                "environment.pressure_mbar",
            ),
            (
                "host = \"h\"\n[stationary]\nmeasure_time = 5",
                "unknown field `measure_time`",
            ),
            ("host = \" \"", "host"),
            ("address = \"h\"", "no port"),
            ("address = \"h:99999\"", "port is not a number"),
            ("address = \"h:1\"\nport = 2", "not both"),
            ("address = 5", "not a string"),
        ] {
            let e = LeicaTrackerSettings::from_toml(text)
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "{text:?}: {e}");
        }
    }
}
