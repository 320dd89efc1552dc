//! ARAP messages and their codec, written once for the client and the simulator.
//!
//! Payload layout (inside one ADLP10 block), **RECONSTRUCTION**:
//!
//! ```text
//! request: code  seq  body
//! reply:   code|reply_flag  seq  result(u16)  body   (body empty unless result = 0)
//! ```
//!
//! | message     | request body                 | reply body                      |
//! |-------------|------------------------------|---------------------------------|
//! | read_joints | —                            | joint × joint_count             |
//! | read_tcp    | —                            | position × 3, quaternion × 4    |
//! | move_joints | joint × joint_count          | —                               |
//! | move_linear | position × 3, quaternion × 4 | —                               |
//! | read_status | —                            | ready(u8) n(u8) error(u16) × n  |
//!
//! `seq` is a request counter the reply echoes; a repeated request (same `seq`, same bytes)
//! is answered from the controller's memory, not executed again.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use super::profile::{ArapProfile, ByteOrder, NumberFormat};

/// Why an ARAP payload could not be encoded or decoded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArapError {
    /// The payload ended early.
    #[error("message too short: needed {needed} bytes, got {got}")]
    Short {
        /// Bytes needed.
        needed: usize,
        /// Bytes present.
        got: usize,
    },
    /// Bytes followed the end of the message.
    #[error("{0} bytes after the end of the message")]
    Trailing(usize),
    /// The message code is not in the profile.
    #[error("unknown message code 0x{0:02x}")]
    UnknownCode(u8),
    /// A value does not fit the profile's number format.
    #[error("{field} = {value} does not fit the message format (at most ±{max})")]
    OutOfRange {
        /// Which value.
        field: &'static str,
        /// Its physical value.
        value: f64,
        /// The format's largest magnitude.
        max: f64,
    },
    /// A value count differs from the profile's `joint_count`.
    #[error("{got} joint values, the profile has {expected} joints")]
    JointCount {
        /// Values given.
        got: usize,
        /// The profile's joint count.
        expected: usize,
    },
    /// The orientation quaternion is zero or not finite.
    #[error("orientation quaternion of norm {0} cannot be normalised")]
    BadQuaternion(f64),
    /// A reply body that does not belong to its message kind.
    #[error("reply body {body} does not answer {kind:?}")]
    Mismatch {
        /// The message kind.
        kind: MessageKind,
        /// The body given.
        body: &'static str,
    },
    /// The ready flag is not 0 or 1.
    #[error("status ready flag {0} is neither 0 nor 1")]
    BadFlag(u8),
}

/// The five ARAP messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MessageKind {
    /// Read joint values.
    ReadJoints,
    /// Read TCP pose.
    ReadTcp,
    /// Move to a joint target.
    MoveJoints,
    /// Move to a Cartesian target.
    MoveLinear,
    /// Read status and errors.
    ReadStatus,
}

impl MessageKind {
    /// Name for messages (`read_joints`, …, as in the profile).
    pub fn as_str(self) -> &'static str {
        match self {
            MessageKind::ReadJoints => "read_joints",
            MessageKind::ReadTcp => "read_tcp",
            MessageKind::MoveJoints => "move_joints",
            MessageKind::MoveLinear => "move_linear",
            MessageKind::ReadStatus => "read_status",
        }
    }

    /// `true` for the two moves.
    pub fn is_move(self) -> bool {
        matches!(self, MessageKind::MoveJoints | MessageKind::MoveLinear)
    }
}

/// A request from the computer to the controller. Joint values in rad, lengths in mm.
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// Read the joint values.
    ReadJoints,
    /// Read the TCP pose.
    ReadTcp,
    /// Move to these joint values (rad).
    MoveJoints(Vec<f64>),
    /// Move the TCP to this pose (mm).
    MoveLinear(Isometry3<f64>),
    /// Read status and errors.
    ReadStatus,
}

impl Request {
    /// The message kind.
    pub fn kind(&self) -> MessageKind {
        match self {
            Request::ReadJoints => MessageKind::ReadJoints,
            Request::ReadTcp => MessageKind::ReadTcp,
            Request::MoveJoints(_) => MessageKind::MoveJoints,
            Request::MoveLinear(_) => MessageKind::MoveLinear,
            Request::ReadStatus => MessageKind::ReadStatus,
        }
    }
}

/// The controller's status as carried by `read_status`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StatusReport {
    /// The last move completed and the robot stands still.
    pub ready: bool,
    /// Active controller error codes.
    pub errors: Vec<u16>,
}

/// What a reply carries.
#[derive(Debug, Clone, PartialEq)]
pub enum ReplyBody {
    /// Joint values (rad), answering `read_joints`.
    Joints(Vec<f64>),
    /// TCP pose (mm), answering `read_tcp`.
    Tcp(Isometry3<f64>),
    /// A move completed.
    Done,
    /// Status, answering `read_status`.
    Status(StatusReport),
    /// The controller refused the request with this error code.
    Rejected(u16),
}

impl ReplyBody {
    fn name(&self) -> &'static str {
        match self {
            ReplyBody::Joints(_) => "joints",
            ReplyBody::Tcp(_) => "tcp",
            ReplyBody::Done => "done",
            ReplyBody::Status(_) => "status",
            ReplyBody::Rejected(_) => "rejected",
        }
    }
}

/// A reply from the controller.
#[derive(Debug, Clone, PartialEq)]
pub struct Reply {
    /// The request kind it answers.
    pub kind: MessageKind,
    /// What it carries.
    pub body: ReplyBody,
}

/// Encoder and decoder of ARAP payloads for one [`ArapProfile`].
#[derive(Debug, Clone)]
pub struct ArapCodec {
    profile: ArapProfile,
}

struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], ArapError> {
        if self.at + n > self.bytes.len() {
            return Err(ArapError::Short {
                needed: self.at + n,
                got: self.bytes.len(),
            });
        }
        let s = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, ArapError> {
        Ok(self.take(1)?[0])
    }
    fn end(&self) -> Result<(), ArapError> {
        match self.bytes.len() - self.at {
            0 => Ok(()),
            n => Err(ArapError::Trailing(n)),
        }
    }
}

impl ArapCodec {
    /// A codec for `profile` (assumed validated).
    pub fn new(profile: ArapProfile) -> Self {
        ArapCodec { profile }
    }

    /// The profile.
    pub fn profile(&self) -> &ArapProfile {
        &self.profile
    }

    /// The wire code of a message kind (request side).
    pub fn code(&self, kind: MessageKind) -> u8 {
        let c = &self.profile.codes;
        match kind {
            MessageKind::ReadJoints => c.read_joints,
            MessageKind::ReadTcp => c.read_tcp,
            MessageKind::MoveJoints => c.move_joints,
            MessageKind::MoveLinear => c.move_linear,
            MessageKind::ReadStatus => c.read_status,
        }
    }

    fn kind(&self, code: u8) -> Result<MessageKind, ArapError> {
        [
            MessageKind::ReadJoints,
            MessageKind::ReadTcp,
            MessageKind::MoveJoints,
            MessageKind::MoveLinear,
            MessageKind::ReadStatus,
        ]
        .into_iter()
        .find(|k| self.code(*k) == code)
        .ok_or(ArapError::UnknownCode(code))
    }

    fn put_int(&self, out: &mut Vec<u8>, raw: i64, width: u8) {
        let be = raw.to_be_bytes();
        let bytes = &be[8 - width as usize..];
        match self.profile.byte_order {
            ByteOrder::Big => out.extend_from_slice(bytes),
            ByteOrder::Little => out.extend(bytes.iter().rev()),
        }
    }

    fn get_int(&self, c: &mut Cursor<'_>, width: u8) -> Result<i64, ArapError> {
        let bytes = c.take(width as usize)?;
        let mut be = [0u8; 8];
        match self.profile.byte_order {
            ByteOrder::Big => be[8 - width as usize..].copy_from_slice(bytes),
            ByteOrder::Little => {
                for (i, b) in bytes.iter().rev().enumerate() {
                    be[8 - width as usize + i] = *b;
                }
            }
        }
        // Sign-extend from `width` bytes.
        let shift = 64 - 8 * width as u32;
        Ok((i64::from_be_bytes(be) << shift) >> shift)
    }

    fn put_value(
        &self,
        out: &mut Vec<u8>,
        field: &'static str,
        value: f64,
        f: NumberFormat,
    ) -> Result<(), ArapError> {
        let raw = (value / f.scale).round();
        // Compare integers, not scaled values, so every decodable raw value encodes again.
        if !value.is_finite() || raw > f.max_raw() || raw < -f.max_raw() - 1.0 {
            return Err(ArapError::OutOfRange {
                field,
                value,
                max: f.max_value(),
            });
        }
        self.put_int(out, raw as i64, f.width);
        Ok(())
    }

    fn get_value(&self, c: &mut Cursor<'_>, f: NumberFormat) -> Result<f64, ArapError> {
        Ok(self.get_int(c, f.width)? as f64 * f.scale)
    }

    fn put_u16(&self, out: &mut Vec<u8>, v: u16) {
        self.put_int(out, v as i64, 2);
    }

    fn get_u16(&self, c: &mut Cursor<'_>) -> Result<u16, ArapError> {
        Ok((self.get_int(c, 2)? & 0xffff) as u16)
    }

    fn put_joints(&self, out: &mut Vec<u8>, q: &[f64]) -> Result<(), ArapError> {
        if q.len() != self.profile.joint_count {
            return Err(ArapError::JointCount {
                got: q.len(),
                expected: self.profile.joint_count,
            });
        }
        for v in q {
            self.put_value(out, "joint (deg)", v.to_degrees(), self.profile.joint)?;
        }
        Ok(())
    }

    fn get_joints(&self, c: &mut Cursor<'_>) -> Result<Vec<f64>, ArapError> {
        (0..self.profile.joint_count)
            .map(|_| Ok(self.get_value(c, self.profile.joint)?.to_radians()))
            .collect()
    }

    fn put_pose(&self, out: &mut Vec<u8>, pose: &Isometry3<f64>) -> Result<(), ArapError> {
        let t = pose.translation.vector;
        for v in [t.x, t.y, t.z] {
            self.put_value(out, "TCP coordinate (mm)", v, self.profile.position)?;
        }
        let q = pose.rotation.quaternion();
        // w ≥ 0 picks one of the two equal quaternions, so a pose has one encoding.
        let sign = if q.w < 0.0 { -1.0 } else { 1.0 };
        for v in [q.w, q.i, q.j, q.k] {
            self.put_value(
                out,
                "quaternion component",
                sign * v,
                self.profile.quaternion,
            )?;
        }
        Ok(())
    }

    fn get_pose(&self, c: &mut Cursor<'_>) -> Result<Isometry3<f64>, ArapError> {
        let mut t = [0.0; 3];
        for v in &mut t {
            *v = self.get_value(c, self.profile.position)?;
        }
        let mut q = [0.0; 4];
        for v in &mut q {
            *v = self.get_value(c, self.profile.quaternion)?;
        }
        let quat = Quaternion::new(q[0], q[1], q[2], q[3]);
        let norm = quat.norm();
        if !(norm.is_finite() && norm > 1e-6) {
            return Err(ArapError::BadQuaternion(norm));
        }
        Ok(Isometry3::from_parts(
            Translation3::new(t[0], t[1], t[2]),
            UnitQuaternion::from_quaternion(quat),
        ))
    }

    /// Encodes a request with sequence number `seq`.
    pub fn encode_request(&self, seq: u8, request: &Request) -> Result<Vec<u8>, ArapError> {
        let mut out = vec![self.code(request.kind()), seq];
        match request {
            Request::MoveJoints(q) => self.put_joints(&mut out, q)?,
            Request::MoveLinear(pose) => self.put_pose(&mut out, pose)?,
            Request::ReadJoints | Request::ReadTcp | Request::ReadStatus => {}
        }
        Ok(out)
    }

    /// Decodes a request: its sequence number and content.
    pub fn decode_request(&self, bytes: &[u8]) -> Result<(u8, Request), ArapError> {
        let mut c = Cursor { bytes, at: 0 };
        let kind = self.kind(c.u8()?)?;
        let seq = c.u8()?;
        let request = match kind {
            MessageKind::ReadJoints => Request::ReadJoints,
            MessageKind::ReadTcp => Request::ReadTcp,
            MessageKind::ReadStatus => Request::ReadStatus,
            MessageKind::MoveJoints => Request::MoveJoints(self.get_joints(&mut c)?),
            MessageKind::MoveLinear => Request::MoveLinear(self.get_pose(&mut c)?),
        };
        c.end()?;
        Ok((seq, request))
    }

    /// Encodes a reply with the sequence number of the request it answers.
    pub fn encode_reply(&self, seq: u8, reply: &Reply) -> Result<Vec<u8>, ArapError> {
        let mut out = vec![self.code(reply.kind) | self.profile.codes.reply_flag, seq];
        let mismatch = || ArapError::Mismatch {
            kind: reply.kind,
            body: reply.body.name(),
        };
        match (&reply.body, reply.kind) {
            (ReplyBody::Rejected(code), _) => {
                if *code == 0 {
                    return Err(mismatch());
                }
                self.put_u16(&mut out, *code);
            }
            (ReplyBody::Joints(q), MessageKind::ReadJoints) => {
                self.put_u16(&mut out, 0);
                self.put_joints(&mut out, q)?;
            }
            (ReplyBody::Tcp(pose), MessageKind::ReadTcp) => {
                self.put_u16(&mut out, 0);
                self.put_pose(&mut out, pose)?;
            }
            (ReplyBody::Done, k) if k.is_move() => self.put_u16(&mut out, 0),
            (ReplyBody::Status(s), MessageKind::ReadStatus) => {
                self.put_u16(&mut out, 0);
                let n = u8::try_from(s.errors.len()).map_err(|_| ArapError::OutOfRange {
                    field: "error count",
                    value: s.errors.len() as f64,
                    max: 255.0,
                })?;
                out.push(s.ready as u8);
                out.push(n);
                for e in &s.errors {
                    self.put_u16(&mut out, *e);
                }
            }
            _ => return Err(mismatch()),
        }
        Ok(out)
    }

    /// A refusal of a request whose code is unknown (the simulator's answer to garbage).
    pub fn encode_raw_rejection(&self, code: u8, seq: u8, error: u16) -> Vec<u8> {
        let mut out = vec![code | self.profile.codes.reply_flag, seq];
        self.put_u16(&mut out, error);
        out
    }

    /// Decodes a reply: the sequence number it echoes and its content.
    pub fn decode_reply(&self, bytes: &[u8]) -> Result<(u8, Reply), ArapError> {
        let mut c = Cursor { bytes, at: 0 };
        let code = c.u8()?;
        let flag = self.profile.codes.reply_flag;
        if code & flag != flag {
            return Err(ArapError::UnknownCode(code));
        }
        let kind = self.kind(code & !flag)?;
        let seq = c.u8()?;
        let result = self.get_u16(&mut c)?;
        let body = if result != 0 {
            ReplyBody::Rejected(result)
        } else {
            match kind {
                MessageKind::ReadJoints => ReplyBody::Joints(self.get_joints(&mut c)?),
                MessageKind::ReadTcp => ReplyBody::Tcp(self.get_pose(&mut c)?),
                MessageKind::MoveJoints | MessageKind::MoveLinear => ReplyBody::Done,
                MessageKind::ReadStatus => {
                    let ready = match c.u8()? {
                        0 => false,
                        1 => true,
                        other => return Err(ArapError::BadFlag(other)),
                    };
                    let n = c.u8()?;
                    let errors = (0..n)
                        .map(|_| self.get_u16(&mut c))
                        .collect::<Result<_, _>>()?;
                    ReplyBody::Status(StatusReport { ready, errors })
                }
            }
        };
        c.end()?;
        Ok((seq, Reply { kind, body }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tcp_is_carried_at_an_eighth_of_a_millimetre() {
        let codec = ArapCodec::new(ArapProfile::default());
        let pose = Isometry3::translation(950.0, 0.06, 1585.19);
        let bytes = codec
            .encode_reply(
                7,
                &Reply {
                    kind: MessageKind::ReadTcp,
                    body: ReplyBody::Tcp(pose),
                },
            )
            .unwrap();
        // code|0x80, seq, result 0x0000, then x = 950 / 0.125 = 7600 = 0x00001db0 big-endian.
        assert_eq!(&bytes[..8], &[0x82, 7, 0, 0, 0x00, 0x00, 0x1d, 0xb0]);
        let (seq, reply) = codec.decode_reply(&bytes).unwrap();
        assert_eq!(seq, 7);
        let ReplyBody::Tcp(back) = reply.body else {
            panic!("{reply:?}")
        };
        assert_eq!(back.translation.vector.y, 0.0);
        assert_eq!(back.translation.vector.z, 1585.25);
    }

    #[test]
    fn little_endian_negative_joints_round_trip() {
        let profile = ArapProfile {
            byte_order: ByteOrder::Little,
            ..Default::default()
        };
        let codec = ArapCodec::new(profile);
        let q: Vec<f64> = [-179.5f64, -0.001, 0.0, 12.345, 90.0, 360.0]
            .iter()
            .map(|d| d.to_radians())
            .collect();
        let bytes = codec
            .encode_request(1, &Request::MoveJoints(q.clone()))
            .unwrap();
        // -179.5 deg = -179500 mdeg = 0xfffd42d4, least significant byte first.
        assert_eq!(&bytes[2..6], &[0xd4, 0x42, 0xfd, 0xff]);
        let (_, Request::MoveJoints(back)) = codec.decode_request(&bytes).unwrap() else {
            panic!()
        };
        for (a, b) in q.iter().zip(&back) {
            assert!((a - b).abs() < 0.0006f64.to_radians(), "{a} vs {b}");
        }
    }

    #[test]
    fn extreme_raw_values_decode_and_encode_again() {
        let codec = ArapCodec::new(ArapProfile::default());
        let mut bytes = vec![0x03, 9];
        for i in 0..6 {
            bytes.extend(if i % 2 == 0 {
                [0x7f, 0xff, 0xff, 0xff]
            } else {
                [0x80, 0, 0, 0]
            });
        }
        let (seq, request) = codec.decode_request(&bytes).unwrap();
        assert_eq!(codec.encode_request(seq, &request).unwrap(), bytes);
    }

    #[test]
    fn errors_are_typed_not_panics() {
        let codec = ArapCodec::new(ArapProfile::default());
        assert_eq!(
            codec.decode_request(&[0x09, 0]),
            Err(ArapError::UnknownCode(0x09))
        );
        assert!(matches!(
            codec.decode_request(&[0x03, 0, 1, 2]),
            Err(ArapError::Short { .. })
        ));
        assert_eq!(
            codec.decode_request(&[0x01, 0, 5]),
            Err(ArapError::Trailing(1))
        );
        let too_far = Request::MoveLinear(Isometry3::translation(1e12, 0.0, 0.0));
        assert!(matches!(
            codec.encode_request(0, &too_far),
            Err(ArapError::OutOfRange { .. })
        ));
        let wrong = Reply {
            kind: MessageKind::ReadTcp,
            body: ReplyBody::Done,
        };
        assert!(matches!(
            codec.encode_reply(0, &wrong),
            Err(ArapError::Mismatch { .. })
        ));
        assert_eq!(
            codec.encode_request(0, &Request::MoveJoints(vec![0.0; 5])),
            Err(ArapError::JointCount {
                got: 5,
                expected: 6
            })
        );
    }
}
