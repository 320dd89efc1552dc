//! The byte layout under every emScon packet: little-endian fields, 4-byte packing.
//!
//! Leica's C structs are packed to 4 bytes (`#pragma pack(4)`), so a `double` after a 4-byte
//! field follows it directly: no padding anywhere in the packets this crate uses.

/// Bytes in the packet header (`lPacketSize`, `type`).
pub const HEADER_LEN: usize = 8;

/// Largest packet accepted (bytes). The largest one used here is the 376-byte 6-DoF result;
/// the limit only guards the reader against a garbage size field.
pub const MAX_PACKET_LEN: usize = 4096;

/// Why bytes did not decode: where, what was expected there, and what was found.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("emScon packet byte {offset}: expected {expected}, found {found}")]
pub struct PacketError {
    /// Offset of the offending field from the start of the packet (bytes).
    pub offset: usize,
    /// What the layout requires there.
    pub expected: String,
    /// What the bytes hold.
    pub found: String,
}

impl PacketError {
    pub(crate) fn new(
        offset: usize,
        expected: impl Into<String>,
        found: impl Into<String>,
    ) -> Self {
        PacketError {
            offset,
            expected: expected.into(),
            found: found.into(),
        }
    }
}

/// Reads fields in order, naming the offset of each one that does not fit.
pub(crate) struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    pub(crate) fn new(bytes: &'a [u8]) -> Self {
        Reader { bytes, at: 0 }
    }

    pub(crate) fn offset(&self) -> usize {
        self.at
    }

    fn take4(&mut self, what: &str) -> Result<[u8; 4], PacketError> {
        self.take::<4>(what)
    }

    fn take<const N: usize>(&mut self, what: &str) -> Result<[u8; N], PacketError> {
        let end = self.at + N;
        let Some(slice) = self.bytes.get(self.at..end) else {
            return Err(PacketError::new(
                self.at,
                format!("{N} bytes of {what}"),
                format!("{} bytes left", self.bytes.len().saturating_sub(self.at)),
            ));
        };
        let mut out = [0u8; N];
        out.copy_from_slice(slice);
        self.at = end;
        Ok(out)
    }

    pub(crate) fn u32(&mut self, what: &str) -> Result<u32, PacketError> {
        Ok(u32::from_le_bytes(self.take4(what)?))
    }

    pub(crate) fn i32(&mut self, what: &str) -> Result<i32, PacketError> {
        Ok(i32::from_le_bytes(self.take4(what)?))
    }

    /// An `ES_BOOL`: a 4-byte int, 0 or 1.
    pub(crate) fn bool(&mut self, what: &str) -> Result<bool, PacketError> {
        let at = self.at;
        match self.u32(what)? {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(PacketError::new(
                at,
                format!("{what} as ES_BOOL 0 or 1"),
                v.to_string(),
            )),
        }
    }

    /// A finite `double`.
    pub(crate) fn f64(&mut self, what: &str) -> Result<f64, PacketError> {
        let at = self.at;
        let v = f64::from_le_bytes(self.take::<8>(what)?);
        if v.is_finite() {
            Ok(v)
        } else {
            Err(PacketError::new(
                at,
                format!("{what} as a finite double"),
                v.to_string(),
            ))
        }
    }

    pub(crate) fn f64s<const N: usize>(&mut self, what: &str) -> Result<[f64; N], PacketError> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.f64(what)?;
        }
        Ok(out)
    }

    /// A code that `parse` knows, else an error listing `expected`.
    pub(crate) fn code<T>(
        &mut self,
        what: &str,
        parse: impl Fn(u32) -> Option<T>,
        expected: &str,
    ) -> Result<T, PacketError> {
        let at = self.at;
        let v = self.u32(what)?;
        parse(v).ok_or_else(|| PacketError::new(at, format!("{what}: {expected}"), v.to_string()))
    }
}

/// Writes fields in order.
#[derive(Default)]
pub(crate) struct Writer {
    pub(crate) bytes: Vec<u8>,
}

impl Writer {
    /// Starts a packet of `data_type` (the size is filled in by [`Writer::finish`]).
    pub(crate) fn packet(data_type: u32) -> Self {
        let mut w = Writer::default();
        w.u32(0);
        w.u32(data_type);
        w
    }

    pub(crate) fn u32(&mut self, v: u32) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }

    pub(crate) fn i32(&mut self, v: i32) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }

    pub(crate) fn bool(&mut self, v: bool) {
        self.u32(u32::from(v));
    }

    pub(crate) fn f64(&mut self, v: f64) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }

    pub(crate) fn f64s(&mut self, vs: &[f64]) {
        for v in vs {
            self.f64(*v);
        }
    }

    pub(crate) fn finish(mut self) -> Vec<u8> {
        let n = self.bytes.len() as u32;
        self.bytes[..4].copy_from_slice(&n.to_le_bytes());
        self.bytes
    }
}

/// Checks the header of a whole packet: at least [`HEADER_LEN`] bytes, and `lPacketSize` equal
/// to the number of bytes given. Returns the data type.
pub(crate) fn header(bytes: &[u8]) -> Result<u32, PacketError> {
    if bytes.len() < HEADER_LEN {
        return Err(PacketError::new(
            0,
            format!("an {HEADER_LEN}-byte packet header"),
            format!("{} bytes", bytes.len()),
        ));
    }
    let mut r = Reader::new(bytes);
    let size = r.i32("packet size")?;
    if i64::from(size) != bytes.len() as i64 {
        return Err(PacketError::new(
            0,
            format!("packet size {} (the bytes given)", bytes.len()),
            size.to_string(),
        ));
    }
    r.u32("packet type")
}

/// Checks that a packet of `what` has exactly `len` bytes.
pub(crate) fn expect_len(bytes: &[u8], len: usize, what: &str) -> Result<(), PacketError> {
    if bytes.len() == len {
        Ok(())
    } else {
        Err(PacketError::new(
            0,
            format!("packet size {len} for {what}"),
            bytes.len().to_string(),
        ))
    }
}

/// Declares a C enum carried as a 4-byte code.
macro_rules! code_enum {
    ($(#[$m:meta])* $vis:vis enum $name:ident { $($(#[$vm:meta])* $v:ident = $c:expr),+ $(,)? }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        $vis enum $name { $($(#[$vm])* $v),+ }

        impl $name {
            /// Every value, in code order.
            pub const ALL: &'static [$name] = &[$($name::$v),+];

            /// The wire code.
            pub fn code(self) -> u32 {
                match self { $($name::$v => $c),+ }
            }

            /// The value of a wire code, if it is one.
            pub fn from_code(code: u32) -> Option<Self> {
                match code { $($c => Some($name::$v),)+ _ => None }
            }

            /// The codes accepted, for messages ("one of 0, 1, 2").
            pub fn expected() -> String {
                let codes: Vec<String> = Self::ALL.iter().map(|v| v.code().to_string()).collect();
                format!("one of {}", codes.join(", "))
            }
        }
    };
}
pub(crate) use code_enum;
