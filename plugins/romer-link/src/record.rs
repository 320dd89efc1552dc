//! One ROMER point record and its codec, shared by the reader and the simulator.

use nalgebra::{Point3, UnitQuaternion};

use crate::format::{Checksum, Field, RecordFormat};

/// One point record, in robcal units.
#[derive(Debug, Clone, PartialEq)]
pub struct RomerRecord {
    /// Probe position (mm).
    pub position: Point3<f64>,
    /// Probe orientation as Z-Y-X angles (rad): R = Rz(a)·Ry(b)·Rx(c), when the format has them.
    pub angles: Option<[f64; 3]>,
    /// Button state, when the format has it.
    pub button: Option<bool>,
}

impl RomerRecord {
    /// The orientation, when the record has angles.
    pub fn orientation(&self) -> Option<UnitQuaternion<f64>> {
        self.angles
            .map(|[a, b, c]| UnitQuaternion::from_euler_angles(c, b, a))
    }
}

/// Why a record was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RecordError {
    /// Not ASCII text.
    #[error("record is not ASCII text")]
    NotText,
    /// Longer than the format's `max_record`.
    #[error("record longer than {0} bytes")]
    TooLong(usize),
    /// Wrong number of fields.
    #[error("record has {got} fields, the format has {expected}")]
    FieldCount {
        /// Fields found.
        got: usize,
        /// Fields in the format.
        expected: usize,
    },
    /// A field is not a finite number (or `0`/`1` for the button).
    #[error("field {field:?} = {text:?} is not {expected}")]
    BadField {
        /// Which field.
        field: Field,
        /// What it said.
        text: String,
        /// What was expected.
        expected: &'static str,
    },
    /// The checksum is missing or wrong.
    #[error("record checksum: {0}")]
    Checksum(String),
    /// The record lacks a value the encoder needs (angles, button).
    #[error("record lacks {0}, which the format requires")]
    Missing(&'static str),
}

/// Encoder and decoder of records for one [`RecordFormat`].
#[derive(Debug, Clone)]
pub struct RecordCodec {
    format: RecordFormat,
}

/// The check digits of `text` (upper-case hex), or `None` without a checksum.
fn check_digits(checksum: Checksum, text: &str) -> Option<String> {
    match checksum {
        Checksum::None => None,
        Checksum::Xor => Some(format!("{:02X}", text.bytes().fold(0u8, |a, b| a ^ b))),
        Checksum::Crc16 => {
            const CRC: crc::Crc<u16> = crc::Crc::<u16>::new(&crc::CRC_16_ARC);
            Some(format!("{:04X}", CRC.checksum(text.as_bytes())))
        }
    }
}

impl RecordCodec {
    /// A codec for `format` (assumed validated).
    pub fn new(format: RecordFormat) -> Self {
        RecordCodec { format }
    }

    /// The format.
    pub fn format(&self) -> &RecordFormat {
        &self.format
    }

    /// Encodes a record, terminator included.
    pub fn encode(&self, r: &RomerRecord) -> Result<Vec<u8>, RecordError> {
        let f = &self.format;
        let sep = if f.separator == " " {
            " "
        } else {
            f.separator.as_str()
        };
        let mut parts = Vec::with_capacity(f.fields.len());
        for field in &f.fields {
            let text = match field {
                Field::X | Field::Y | Field::Z => {
                    let i = match field {
                        Field::X => 0,
                        Field::Y => 1,
                        _ => 2,
                    };
                    format!("{:.*}", f.decimals, r.position[i] / f.length_unit.mm())
                }
                Field::A | Field::B | Field::C => {
                    let angles = r.angles.ok_or(RecordError::Missing("angles"))?;
                    let i = match field {
                        Field::A => 0,
                        Field::B => 1,
                        _ => 2,
                    };
                    format!("{:.*}", f.decimals, angles[i] / f.angle_unit.rad())
                }
                Field::Button => {
                    (r.button.ok_or(RecordError::Missing("button"))? as u8).to_string()
                }
            };
            parts.push(text);
        }
        let mut text = parts.join(sep);
        if let Some(sum) = check_digits(f.checksum, &text) {
            text = format!("{text}*{sum}");
        }
        if text.len() > f.max_record {
            return Err(RecordError::TooLong(f.max_record));
        }
        text.push_str(&f.terminator);
        Ok(text.into_bytes())
    }

    /// Decodes one record (terminator already removed).
    pub fn decode(&self, bytes: &[u8]) -> Result<RomerRecord, RecordError> {
        let f = &self.format;
        if bytes.len() > f.max_record {
            return Err(RecordError::TooLong(f.max_record));
        }
        if !bytes.is_ascii() {
            return Err(RecordError::NotText);
        }
        let mut text = std::str::from_utf8(bytes).map_err(|_| RecordError::NotText)?;
        if f.checksum != Checksum::None {
            let (body, sum) = text.rsplit_once('*').ok_or_else(|| {
                RecordError::Checksum("no '*' and check digits at the end".into())
            })?;
            let computed = check_digits(f.checksum, body).unwrap_or_default();
            if sum != computed {
                return Err(RecordError::Checksum(format!(
                    "received {sum:?}, computed {computed:?}"
                )));
            }
            text = body;
        }
        let parts: Vec<&str> = if f.separator == " " {
            text.split_whitespace().collect()
        } else {
            text.split(f.separator.as_str()).map(str::trim).collect()
        };
        if parts.len() != f.fields.len() {
            return Err(RecordError::FieldCount {
                got: parts.len(),
                expected: f.fields.len(),
            });
        }
        let mut xyz = [0.0; 3];
        let mut abc = [0.0; 3];
        let mut button = None;
        for (field, part) in f.fields.iter().zip(&parts) {
            let number = || -> Result<f64, RecordError> {
                part.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| RecordError::BadField {
                        field: *field,
                        text: part.to_string(),
                        expected: "a finite decimal number",
                    })
            };
            match field {
                Field::X => xyz[0] = number()? * f.length_unit.mm(),
                Field::Y => xyz[1] = number()? * f.length_unit.mm(),
                Field::Z => xyz[2] = number()? * f.length_unit.mm(),
                Field::A => abc[0] = number()? * f.angle_unit.rad(),
                Field::B => abc[1] = number()? * f.angle_unit.rad(),
                Field::C => abc[2] = number()? * f.angle_unit.rad(),
                Field::Button => {
                    button = Some(match *part {
                        "0" => false,
                        "1" => true,
                        _ => {
                            return Err(RecordError::BadField {
                                field: *field,
                                text: part.to_string(),
                                expected: "0 or 1",
                            });
                        }
                    })
                }
            }
        }
        Ok(RomerRecord {
            position: Point3::from(xyz),
            angles: f.has_angles().then_some(abc),
            button,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::format::LengthUnit;

    #[test]
    fn default_record_text() {
        let codec = RecordCodec::new(RecordFormat::default());
        let r = RomerRecord {
            position: Point3::new(950.0, -0.5, 1585.12345),
            angles: Some([0.0, 90f64.to_radians(), 0.0]),
            button: Some(true),
        };
        let bytes = codec.encode(&r).unwrap();
        assert_eq!(
            std::str::from_utf8(&bytes).unwrap(),
            "950.0000 -0.5000 1585.1235 0.0000 90.0000 0.0000 1\r\n"
        );
        let back = codec.decode(&bytes[..bytes.len() - 2]).unwrap();
        assert_eq!(back.position, Point3::new(950.0, -0.5, 1585.1235));
        assert_eq!(back.button, Some(true));
    }

    #[test]
    fn inches_checksum_and_errors() {
        let format = RecordFormat {
            fields: vec![Field::X, Field::Y, Field::Z],
            separator: ",".into(),
            length_unit: LengthUnit::In,
            checksum: Checksum::Xor,
            ..Default::default()
        };
        let codec = RecordCodec::new(format);
        let back = codec.decode(b"1.0000,2.0000,-3.0000*33").unwrap();
        assert!(
            (back.position - Point3::new(25.4, 50.8, -76.2)).abs().max() < 1e-12,
            "{}",
            back.position
        );
        assert_eq!(back.angles, None);
        assert!(matches!(
            codec.decode(b"1.0000,2.0000,-3.0000*34"),
            Err(RecordError::Checksum(_))
        ));
        assert!(matches!(
            codec.decode(b"1.0000,2.0000,-3.0000"),
            Err(RecordError::Checksum(_))
        ));
        let plain = RecordCodec::new(RecordFormat::default());
        assert!(matches!(
            plain.decode(b"1 2 3"),
            Err(RecordError::FieldCount {
                got: 3,
                expected: 7
            })
        ));
        assert!(matches!(
            plain.decode(b"1 2 x 0 0 0 1"),
            Err(RecordError::BadField {
                field: Field::Z,
                ..
            })
        ));
        assert!(matches!(
            plain.decode(b"1 2 3 0 0 0 2"),
            Err(RecordError::BadField {
                field: Field::Button,
                ..
            })
        ));
        assert!(matches!(
            plain.decode(b"1 2 inf 0 0 0 1"),
            Err(RecordError::BadField { .. })
        ));
        assert_eq!(plain.decode(&[0xff, b'1']), Err(RecordError::NotText));
    }
}
