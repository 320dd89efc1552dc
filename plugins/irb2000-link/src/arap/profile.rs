//! The ARAP application profile: message codes, number encodings and error names as data.
//!
//! **RECONSTRUCTION.** ABB's ARAP specification (S3 computer link) is not public. The message
//! layout and every number here are a plausible reconstruction to verify against the manual
//! or a capture of real traffic; see `plugins/irb2000/PROTOCOL.md`. Only the TCP resolution
//! (0.125 mm) comes from a source: Ginani & Motta, "The IRB2000 Remote Control".

use robcal_sdk::{Error, Result};
use serde::Deserialize;

/// Byte order of multi-byte numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ByteOrder {
    /// Most significant byte first.
    Big,
    /// Least significant byte first.
    Little,
}

/// How one physical value is carried: a signed integer of `width` bytes counting `scale` units.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NumberFormat {
    /// Bytes on the wire: 1, 2, 4 or 8.
    pub width: u8,
    /// Physical units per least significant bit (deg, mm, or 1 for a unit quaternion).
    pub scale: f64,
}

impl NumberFormat {
    fn validate(&self, what: &str) -> Result<()> {
        if ![1, 2, 4, 8].contains(&self.width) {
            return Err(Error::Config(format!(
                "arap.{what}.width: expected 1, 2, 4 or 8 bytes, got {}",
                self.width
            )));
        }
        if !(self.scale.is_finite() && self.scale > 0.0) {
            return Err(Error::Config(format!(
                "arap.{what}.scale: expected a positive number, got {}",
                self.scale
            )));
        }
        Ok(())
    }

    /// Largest raw integer of this width.
    pub fn max_raw(&self) -> f64 {
        if self.width == 8 {
            i64::MAX as f64
        } else {
            ((1i64 << (8 * self.width as u32 - 1)) - 1) as f64
        }
    }

    /// Largest magnitude this format can carry (physical units).
    pub fn max_value(&self) -> f64 {
        self.max_raw() * self.scale
    }
}

/// The message codes of the request/reply pairs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MessageCodes {
    /// Read the joint values.
    pub read_joints: u8,
    /// Read the TCP position and orientation.
    pub read_tcp: u8,
    /// Move to a joint target.
    pub move_joints: u8,
    /// Move to a Cartesian target.
    pub move_linear: u8,
    /// Read status and errors.
    pub read_status: u8,
    /// OR-ed into a request's code to make its reply's code.
    pub reply_flag: u8,
}

impl Default for MessageCodes {
    fn default() -> Self {
        MessageCodes {
            read_joints: 0x01,
            read_tcp: 0x02,
            move_joints: 0x03,
            move_linear: 0x04,
            read_status: 0x05,
            reply_flag: 0x80,
        }
    }
}

/// A controller error code and its name.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErrorName {
    /// The code on the wire.
    pub code: u16,
    /// Its name in reports (`joint-limit`, …).
    pub name: String,
}

/// Codes of the default profile's error table.
pub mod error_codes {
    /// The controller did not know the message code.
    pub const UNKNOWN_MESSAGE: u16 = 1;
    /// The message was malformed (length, values).
    pub const BAD_MESSAGE: u16 = 2;
    /// A joint target outside the controller's limits.
    pub const JOINT_LIMIT: u16 = 10;
    /// A Cartesian target the controller cannot reach.
    pub const UNREACHABLE: u16 = 11;
    /// The controller is not ready to move (program running, not in remote mode).
    pub const NOT_READY: u16 = 12;
    /// Motors are off.
    pub const MOTORS_OFF: u16 = 20;
    /// Emergency stop active.
    pub const EMERGENCY_STOP: u16 = 21;
    /// A move was stopped by a collision or supervision.
    pub const MOVE_SUPERVISION: u16 = 22;
}

fn default_errors() -> Vec<ErrorName> {
    use error_codes::*;
    [
        (UNKNOWN_MESSAGE, "unknown-message"),
        (BAD_MESSAGE, "bad-message"),
        (JOINT_LIMIT, "joint-limit"),
        (UNREACHABLE, "unreachable"),
        (NOT_READY, "not-ready"),
        (MOTORS_OFF, "motors-off"),
        (EMERGENCY_STOP, "emergency-stop"),
        (MOVE_SUPERVISION, "move-supervision"),
    ]
    .into_iter()
    .map(|(code, name)| ErrorName {
        code,
        name: name.to_string(),
    })
    .collect()
}

/// The ARAP profile (an `[arap]` TOML table; every key optional).
///
/// ```toml
/// [arap]
/// joint_count = 6
/// byte_order = "big"
/// joint = { width = 4, scale = 0.001 }      # deg per bit
/// position = { width = 4, scale = 0.125 }   # mm per bit (the paper's TCP resolution)
/// quaternion = { width = 4, scale = 1e-9 }  # per bit, components w x y z
/// codes = { read_joints = 1, read_tcp = 2, move_joints = 3, move_linear = 4, read_status = 5, reply_flag = 0x80 }
/// errors = [{ code = 10, name = "joint-limit" }]  # replaces the whole table
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArapProfile {
    /// Number of joint values in joint messages.
    pub joint_count: usize,
    /// Byte order of every multi-byte number (values, result and error codes).
    pub byte_order: ByteOrder,
    /// Joint values, in degrees.
    pub joint: NumberFormat,
    /// TCP coordinates, in mm.
    pub position: NumberFormat,
    /// TCP orientation quaternion components (w, x, y, z).
    pub quaternion: NumberFormat,
    /// Message codes.
    pub codes: MessageCodes,
    /// Controller error codes and their names.
    pub errors: Vec<ErrorName>,
}

impl Default for ArapProfile {
    fn default() -> Self {
        ArapProfile {
            joint_count: 6,
            byte_order: ByteOrder::Big,
            joint: NumberFormat {
                width: 4,
                scale: 0.001,
            },
            position: NumberFormat {
                width: 4,
                scale: 0.125,
            },
            quaternion: NumberFormat {
                width: 4,
                scale: 1e-9,
            },
            codes: MessageCodes::default(),
            errors: default_errors(),
        }
    }
}

impl ArapProfile {
    /// Parses an `[arap]` table's text and validates it.
    pub fn from_toml(text: &str) -> Result<Self> {
        let p: ArapProfile =
            toml::from_str(text).map_err(|e| Error::Config(format!("ARAP profile: {e}")))?;
        p.validate()?;
        Ok(p)
    }

    /// Checks formats, distinct codes and a unit quaternion that fits its format.
    pub fn validate(&self) -> Result<()> {
        if self.joint_count == 0 || self.joint_count > 32 {
            return Err(Error::Config(format!(
                "arap.joint_count: expected 1 to 32, got {}",
                self.joint_count
            )));
        }
        self.joint.validate("joint")?;
        self.position.validate("position")?;
        self.quaternion.validate("quaternion")?;
        if self.quaternion.max_value() < 1.0 {
            return Err(Error::Config(format!(
                "arap.quaternion: must carry values up to 1, carries only {}",
                self.quaternion.max_value()
            )));
        }
        let c = self.codes;
        let all = [
            c.read_joints,
            c.read_tcp,
            c.move_joints,
            c.move_linear,
            c.read_status,
        ];
        for (i, a) in all.iter().enumerate() {
            if all[i + 1..].contains(a) {
                return Err(Error::Config(format!(
                    "arap.codes: code 0x{a:02x} is used twice"
                )));
            }
            if a & c.reply_flag != 0 {
                return Err(Error::Config(format!(
                    "arap.codes: code 0x{a:02x} overlaps reply_flag 0x{:02x}",
                    c.reply_flag
                )));
            }
        }
        if c.reply_flag == 0 {
            return Err(Error::Config(
                "arap.codes.reply_flag: expected a non-zero bit mask".into(),
            ));
        }
        for (i, e) in self.errors.iter().enumerate() {
            if e.code == 0 {
                return Err(Error::Config(format!(
                    "arap.errors[{i}]: code 0 means success and cannot be an error"
                )));
            }
        }
        Ok(())
    }

    /// The name of a controller error code (`error-<code>` when the table lacks it).
    pub fn error_name(&self, code: u16) -> String {
        self.errors
            .iter()
            .find(|e| e.code == code)
            .map(|e| e.name.clone())
            .unwrap_or_else(|| format!("error-{code}"))
    }

    /// The code of a named controller error, for backends.
    pub fn error_code(&self, name: &str) -> Option<u16> {
        self.errors.iter().find(|e| e.name == name).map(|e| e.code)
    }
}
