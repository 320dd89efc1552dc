//! Serial-port settings, read from a component's TOML table.

use std::time::Duration;

use robcal_sdk::{Error, Result};
use serde::Deserialize;

use crate::stream::SerialStream;

/// Parity bit setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Parity {
    /// No parity bit.
    #[default]
    None,
    /// Odd parity.
    Odd,
    /// Even parity.
    Even,
}

/// Flow-control setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum FlowControl {
    /// No flow control.
    #[default]
    None,
    /// XON/XOFF.
    Software,
    /// RTS/CTS.
    Hardware,
}

/// How to open a serial port: the `[port]` table of a device's settings.
///
/// ```toml
/// [port]
/// path = "/dev/ttyUSB0"
/// baud = 9600          # default
/// data_bits = 8        # 5..=8, default 8
/// parity = "none"      # none | odd | even
/// stop_bits = 1        # 1 | 2
/// flow_control = "none" # none | software | hardware
/// write_timeout_ms = 1000
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PortSettings {
    /// Device path, e.g. `/dev/ttyUSB0` or a pseudo-terminal `/dev/pts/3`.
    pub path: String,
    /// Baud rate (bit/s).
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// Data bits per character (5 to 8).
    #[serde(default = "default_data_bits")]
    pub data_bits: u8,
    /// Parity.
    #[serde(default)]
    pub parity: Parity,
    /// Stop bits (1 or 2).
    #[serde(default = "default_stop_bits")]
    pub stop_bits: u8,
    /// Flow control.
    #[serde(default)]
    pub flow_control: FlowControl,
    /// Longest a single write may block (ms).
    #[serde(default = "default_write_timeout_ms")]
    pub write_timeout_ms: u64,
}

fn default_baud() -> u32 {
    9600
}
fn default_data_bits() -> u8 {
    8
}
fn default_stop_bits() -> u8 {
    1
}
fn default_write_timeout_ms() -> u64 {
    1000
}

impl PortSettings {
    /// Settings for `path` with every other field at its default (9600 8N1, no flow control).
    pub fn new(path: impl Into<String>) -> Self {
        PortSettings {
            path: path.into(),
            baud: default_baud(),
            data_bits: default_data_bits(),
            parity: Parity::None,
            stop_bits: default_stop_bits(),
            flow_control: FlowControl::None,
            write_timeout_ms: default_write_timeout_ms(),
        }
    }

    /// Checks the values serde cannot: ranges of baud, data bits and stop bits.
    pub fn validate(&self) -> Result<()> {
        if self.path.trim().is_empty() {
            return Err(Error::Config(
                "port.path: expected a device path, got an empty string".into(),
            ));
        }
        if self.baud == 0 {
            return Err(Error::Config(
                "port.baud: expected a positive baud rate, got 0".into(),
            ));
        }
        if !(5..=8).contains(&self.data_bits) {
            return Err(Error::Config(format!(
                "port.data_bits: expected 5, 6, 7 or 8, got {}",
                self.data_bits
            )));
        }
        if !(1..=2).contains(&self.stop_bits) {
            return Err(Error::Config(format!(
                "port.stop_bits: expected 1 or 2, got {}",
                self.stop_bits
            )));
        }
        if self.write_timeout_ms == 0 {
            return Err(Error::Config(
                "port.write_timeout_ms: expected a positive time (ms), got 0".into(),
            ));
        }
        Ok(())
    }

    /// Opens the port with these settings.
    ///
    /// The error names the port and says why it could not be opened.
    pub fn open(&self) -> Result<SerialStream> {
        self.validate()?;
        let data_bits = match self.data_bits {
            5 => serialport::DataBits::Five,
            6 => serialport::DataBits::Six,
            7 => serialport::DataBits::Seven,
            _ => serialport::DataBits::Eight,
        };
        let parity = match self.parity {
            Parity::None => serialport::Parity::None,
            Parity::Odd => serialport::Parity::Odd,
            Parity::Even => serialport::Parity::Even,
        };
        let stop_bits = if self.stop_bits == 2 {
            serialport::StopBits::Two
        } else {
            serialport::StopBits::One
        };
        let flow = match self.flow_control {
            FlowControl::None => serialport::FlowControl::None,
            FlowControl::Software => serialport::FlowControl::Software,
            FlowControl::Hardware => serialport::FlowControl::Hardware,
        };
        let port = serialport::new(&self.path, self.baud)
            .data_bits(data_bits)
            .parity(parity)
            .stop_bits(stop_bits)
            .flow_control(flow)
            .timeout(Duration::from_millis(self.write_timeout_ms))
            .open_native()
            .map_err(|e| {
                Error::Device(format!(
                    "cannot open serial port {}: {e} (check that the port exists, that no other program holds it, and the cable or adapter)",
                    self.path
                ))
            })?;
        Ok(SerialStream::new(port, self.path.clone()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Wrapper {
        port: PortSettings,
    }

    #[test]
    fn defaults_are_9600_8n1() {
        let w: Wrapper = toml::from_str("[port]\npath = \"/dev/ttyS0\"\n").unwrap();
        assert_eq!(w.port, PortSettings::new("/dev/ttyS0"));
        assert_eq!(w.port.baud, 9600);
    }

    #[test]
    fn unknown_key_is_named() {
        let err = toml::from_str::<Wrapper>("[port]\npath = \"x\"\nbaudrate = 9600\n")
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("baudrate"), "{err}");
    }

    #[test]
    fn bad_ranges_are_rejected() {
        let mut s = PortSettings::new("/dev/ttyS0");
        s.data_bits = 9;
        assert!(s.validate().unwrap_err().to_string().contains("data_bits"));
        let mut s = PortSettings::new("/dev/ttyS0");
        s.stop_bits = 3;
        assert!(s.validate().unwrap_err().to_string().contains("stop_bits"));
    }

    #[test]
    fn missing_port_is_an_error_naming_it() {
        let err = PortSettings::new("/dev/robcal-no-such-port")
            .open()
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("/dev/robcal-no-such-port"), "{err}");
    }
}
