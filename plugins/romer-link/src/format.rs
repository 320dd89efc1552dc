//! The ROMER record format as data.
//!
//! **RECONSTRUCTION**: the default below is a plausible ASCII point stream, not the arm's
//! documented format (which is not public). Verify against the manual or a capture and change
//! the profile, not the code.

use robcal_sdk::{Error, Result};
use serde::Deserialize;

/// One field of a record, in the order the arm sends them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Field {
    /// X coordinate.
    X,
    /// Y coordinate.
    Y,
    /// Z coordinate.
    Z,
    /// Rotation about Z (first of the Z-Y-X angles).
    A,
    /// Rotation about Y.
    B,
    /// Rotation about X.
    C,
    /// Button state, `0` or `1`.
    Button,
}

/// When the arm sends a record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Trigger {
    /// The computer sends the `request` string; the arm answers one record.
    Request,
    /// The operator presses the button; the arm sends a record with the button field set.
    Button,
}

/// Unit of the coordinates in a record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LengthUnit {
    /// Millimetres.
    Mm,
    /// Inches (25.4 mm).
    In,
}

impl LengthUnit {
    /// Millimetres per unit.
    pub fn mm(self) -> f64 {
        match self {
            LengthUnit::Mm => 1.0,
            LengthUnit::In => 25.4,
        }
    }
}

/// Unit of the angles in a record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AngleUnit {
    /// Degrees.
    Deg,
    /// Radians.
    Rad,
}

impl AngleUnit {
    /// Radians per unit.
    pub fn rad(self) -> f64 {
        match self {
            AngleUnit::Deg => std::f64::consts::PI / 180.0,
            AngleUnit::Rad => 1.0,
        }
    }
}

/// An optional check appended to a record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Checksum {
    /// None.
    None,
    /// `*HH`: XOR of every character before the `*`, two upper-case hex digits (NMEA style).
    Xor,
    /// `*HHHH`: CRC-16/ARC of every character before the `*`, four upper-case hex digits.
    Crc16,
}

/// The record format (a `[format]` TOML table; every key optional).
///
/// ```toml
/// [format]
/// fields = ["x", "y", "z", "a", "b", "c", "button"]
/// separator = " "       # " " means any run of spaces or tabs
/// terminator = "\r\n"
/// decimals = 4
/// length_unit = "mm"    # mm | in
/// angle_unit = "deg"    # deg | rad
/// trigger = "request"   # request | button
/// request = "P\r"       # sent to ask for a record (trigger = "request")
/// checksum = "none"     # none | xor | crc16
/// max_record = 256      # longest record accepted (bytes)
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecordFormat {
    /// Fields in order; `x`, `y`, `z` required, angles all three or none.
    pub fields: Vec<Field>,
    /// Field separator.
    pub separator: String,
    /// Record terminator.
    pub terminator: String,
    /// Decimals written by the encoder (the simulator).
    pub decimals: usize,
    /// Coordinate unit.
    pub length_unit: LengthUnit,
    /// Angle unit.
    pub angle_unit: AngleUnit,
    /// What triggers a record.
    pub trigger: Trigger,
    /// The request string (request trigger).
    pub request: String,
    /// Record check.
    pub checksum: Checksum,
    /// Longest record accepted (bytes, terminator excluded).
    pub max_record: usize,
}

impl Default for RecordFormat {
    fn default() -> Self {
        RecordFormat {
            fields: vec![
                Field::X,
                Field::Y,
                Field::Z,
                Field::A,
                Field::B,
                Field::C,
                Field::Button,
            ],
            separator: " ".into(),
            terminator: "\r\n".into(),
            decimals: 4,
            length_unit: LengthUnit::Mm,
            angle_unit: AngleUnit::Deg,
            trigger: Trigger::Request,
            request: "P\r".into(),
            checksum: Checksum::None,
            max_record: 256,
        }
    }
}

impl RecordFormat {
    /// Parses a `[format]` table's text and validates it.
    pub fn from_toml(text: &str) -> Result<Self> {
        let f: RecordFormat =
            toml::from_str(text).map_err(|e| Error::Config(format!("ROMER record format: {e}")))?;
        f.validate()?;
        Ok(f)
    }

    /// `true` when the records carry the three angles.
    pub fn has_angles(&self) -> bool {
        self.fields.contains(&Field::A)
    }

    /// `true` when the records carry the button state.
    pub fn has_button(&self) -> bool {
        self.fields.contains(&Field::Button)
    }

    /// Checks fields, separator, terminator and request.
    pub fn validate(&self) -> Result<()> {
        for f in [Field::X, Field::Y, Field::Z] {
            if !self.fields.contains(&f) {
                return Err(Error::Config(format!(
                    "format.fields: {f:?} is missing (x, y and z are required)"
                )));
            }
        }
        for (i, f) in self.fields.iter().enumerate() {
            if self.fields[i + 1..].contains(f) {
                return Err(Error::Config(format!("format.fields: {f:?} appears twice")));
            }
        }
        let angles = [Field::A, Field::B, Field::C]
            .iter()
            .filter(|f| self.fields.contains(f))
            .count();
        if angles != 0 && angles != 3 {
            return Err(Error::Config(
                "format.fields: give all three angles a, b, c or none".into(),
            ));
        }
        if self.separator.is_empty() || self.terminator.is_empty() {
            return Err(Error::Config(
                "format.separator and format.terminator: must not be empty".into(),
            ));
        }
        let forbidden = |s: &str| {
            s.chars()
                .any(|c| c.is_ascii_digit() || "+-.eE*".contains(c))
        };
        if forbidden(&self.separator)
            || forbidden(&self.terminator)
            || self.terminator.contains(&self.separator)
        {
            return Err(Error::Config(
                "format.separator and format.terminator: must not contain digits, signs, '.', 'e', '*', nor each other".into(),
            ));
        }
        if self.trigger == Trigger::Request && self.request.is_empty() {
            return Err(Error::Config(
                "format.request: an empty request cannot trigger a record".into(),
            ));
        }
        if self.trigger == Trigger::Button && !self.has_button() {
            return Err(Error::Config(
                "format.trigger = \"button\" needs a \"button\" field".into(),
            ));
        }
        if self.decimals > 9 || self.max_record < 8 {
            return Err(Error::Config(
                "format.decimals: at most 9; format.max_record: at least 8 bytes".into(),
            ));
        }
        Ok(())
    }
}
