//! Packets on a TCP stream: the header's size field delimits them.

use std::io::{self, Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use crate::wire::{HEADER_LEN, MAX_PACKET_LEN, PacketError};

/// Why no packet was read.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    /// The peer closed the connection.
    #[error("connection closed by the peer")]
    Closed,
    /// The size field cannot be a packet: the stream is out of step.
    #[error("{0}")]
    BadSize(PacketError),
    /// The socket failed.
    #[error("{0}")]
    Io(#[from] io::Error),
}

/// Collects the bytes of one packet across reads, so that a read that times out mid-packet
/// loses nothing.
#[derive(Debug, Default)]
pub struct PacketReader {
    buf: Vec<u8>,
}

impl PacketReader {
    /// A reader with nothing buffered.
    pub fn new() -> Self {
        PacketReader::default()
    }

    /// Drops a partly read packet (after a reconnection).
    pub fn clear(&mut self) {
        self.buf.clear();
    }

    /// Bytes of a packet read so far.
    pub fn pending(&self) -> usize {
        self.buf.len()
    }

    /// Reads until one whole packet has arrived (`Ok(Some)`) or `deadline` passes (`Ok(None)`,
    /// keeping what arrived).
    pub fn read(
        &mut self,
        stream: &mut TcpStream,
        deadline: Instant,
    ) -> Result<Option<Vec<u8>>, FrameError> {
        loop {
            let want = self.wanted()?;
            if self.buf.len() == want {
                return Ok(Some(std::mem::take(&mut self.buf)));
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            // A zero timeout would mean "block forever".
            stream.set_read_timeout(Some(left.max(Duration::from_millis(1))))?;
            let mut chunk = vec![0u8; want - self.buf.len()];
            match stream.read(&mut chunk) {
                Ok(0) => return Err(FrameError::Closed),
                Ok(n) => self.buf.extend_from_slice(&chunk[..n]),
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                    ) =>
                {
                    return Ok(None);
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) if is_disconnect(&e) => return Err(FrameError::Closed),
                Err(e) => return Err(FrameError::Io(e)),
            }
        }
    }

    /// Bytes the current packet needs: the header, then the size it names.
    fn wanted(&self) -> Result<usize, FrameError> {
        if self.buf.len() < HEADER_LEN {
            return Ok(HEADER_LEN);
        }
        let size = i32::from_le_bytes([self.buf[0], self.buf[1], self.buf[2], self.buf[3]]);
        match usize::try_from(size) {
            Ok(n) if (HEADER_LEN..=MAX_PACKET_LEN).contains(&n) => Ok(n),
            _ => Err(FrameError::BadSize(PacketError::new(
                0,
                format!("packet size {HEADER_LEN} to {MAX_PACKET_LEN}"),
                size.to_string(),
            ))),
        }
    }
}

/// `true` for the errors of a connection the peer has dropped.
pub fn is_disconnect(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::ConnectionReset
            | io::ErrorKind::ConnectionAborted
            | io::ErrorKind::BrokenPipe
            | io::ErrorKind::UnexpectedEof
            | io::ErrorKind::NotConnected
    )
}

/// Writes one packet whole.
pub fn write_packet(stream: &mut TcpStream, bytes: &[u8]) -> io::Result<()> {
    stream.write_all(bytes)?;
    stream.flush()
}
