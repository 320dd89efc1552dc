//! The byte stream the protocol codecs run over.

use std::collections::VecDeque;
use std::io::{self, Read, Write};

use std::time::{Duration, Instant};

use serialport::{SerialPort, TTYPort};

/// A half-duplex byte stream: a serial port, or a wrapper around one.
///
/// Link layers write one frame (or one control character) per [`ByteStream::write_frame`]
/// call, so wrappers such as [`crate::FaultyStream`] can act on whole frames.
pub trait ByteStream: Send {
    /// The port's name for messages (its device path).
    fn port_name(&self) -> &str;
    /// Writes `bytes` as one unit and flushes them.
    fn write_frame(&mut self, bytes: &[u8]) -> io::Result<()>;
    /// Reads one byte, waiting at most `timeout`; `Ok(None)` when none arrived in time.
    fn read_byte(&mut self, timeout: Duration) -> io::Result<Option<u8>>;
    /// Discards everything received and not yet read.
    fn clear_input(&mut self) -> io::Result<()>;
}

impl<S: ByteStream + ?Sized> ByteStream for Box<S> {
    fn port_name(&self) -> &str {
        (**self).port_name()
    }
    fn write_frame(&mut self, bytes: &[u8]) -> io::Result<()> {
        (**self).write_frame(bytes)
    }
    fn read_byte(&mut self, timeout: Duration) -> io::Result<Option<u8>> {
        (**self).read_byte(timeout)
    }
    fn clear_input(&mut self) -> io::Result<()> {
        (**self).clear_input()
    }
}

/// A [`ByteStream`] on a POSIX serial port or pseudo-terminal.
pub struct SerialStream {
    port: TTYPort,
    name: String,
    buffer: VecDeque<u8>,
}

impl std::fmt::Debug for SerialStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SerialStream")
            .field("name", &self.name)
            .finish()
    }
}

impl SerialStream {
    /// Wraps an open port; `name` is used in messages.
    pub fn new(port: TTYPort, name: impl Into<String>) -> Self {
        SerialStream {
            port,
            name: name.into(),
            buffer: VecDeque::new(),
        }
    }

    /// Wraps one end of a `TTYPort::pair()`, naming it after its device path when it has one.
    pub fn from_pty(port: TTYPort) -> Self {
        let name = port.name().unwrap_or_else(|| "pty-master".to_string());
        SerialStream::new(port, name)
    }

    /// A pseudo-terminal pair `(master, slave_path, slave)`: serve on `master`, open
    /// `slave_path` from the client. Keep `slave` alive while the client uses the path, so
    /// the terminal does not hang up between the two opens.
    pub fn pty_pair() -> io::Result<(SerialStream, String, TTYPort)> {
        let (master, slave) = TTYPort::pair().map_err(io::Error::other)?;
        let path = slave
            .name()
            .ok_or_else(|| io::Error::other("pseudo-terminal without a device path"))?;
        Ok((
            SerialStream::new(master, format!("pty master of {path}")),
            path,
            slave,
        ))
    }

    /// Bytes waiting to be read (already buffered or in the port).
    pub fn pending(&self) -> io::Result<usize> {
        let in_port = self.port.bytes_to_read().map_err(io::Error::other)? as usize;
        Ok(self.buffer.len() + in_port)
    }
}

impl ByteStream for SerialStream {
    fn port_name(&self) -> &str {
        &self.name
    }

    fn write_frame(&mut self, bytes: &[u8]) -> io::Result<()> {
        // No tcdrain: a pseudo-terminal may refuse it, and the link's timeouts already allow
        // for the transmission time at the configured baud rate.
        self.port.write_all(bytes)
    }

    fn read_byte(&mut self, timeout: Duration) -> io::Result<Option<u8>> {
        if let Some(b) = self.buffer.pop_front() {
            return Ok(Some(b));
        }
        let deadline = Instant::now() + timeout;
        let mut chunk = [0u8; 256];
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            self.port.set_timeout(left).map_err(io::Error::other)?;
            match self.port.read(&mut chunk) {
                Ok(0) => return Err(io::Error::new(io::ErrorKind::UnexpectedEof, "port closed")),
                Ok(n) => {
                    self.buffer.extend(&chunk[..n]);
                    return Ok(self.buffer.pop_front());
                }
                Err(e) if e.kind() == io::ErrorKind::TimedOut => return Ok(None),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            }
        }
    }

    fn clear_input(&mut self) -> io::Result<()> {
        self.buffer.clear();
        self.port
            .clear(serialport::ClearBuffer::Input)
            .map_err(io::Error::other)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PortSettings;

    #[test]
    fn bytes_cross_a_pty_pair_opened_by_path() {
        let (mut master, path, _slave) = SerialStream::pty_pair().unwrap();
        let mut client = PortSettings::new(&path).open().unwrap();
        assert_eq!(client.port_name(), path);
        client.write_frame(b"ab").unwrap();
        let t = Duration::from_millis(500);
        assert_eq!(master.read_byte(t).unwrap(), Some(b'a'));
        assert_eq!(master.read_byte(t).unwrap(), Some(b'b'));
        assert_eq!(master.read_byte(Duration::from_millis(20)).unwrap(), None);
        master.write_frame(&[0x10]).unwrap();
        assert_eq!(client.read_byte(t).unwrap(), Some(0x10));
    }
}
