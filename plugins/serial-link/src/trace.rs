//! Session traces: every byte that crosses a port, with direction and time.
//!
//! One line per burst:
//!
//! ```text
//! # robcal serial trace of /dev/ttyUSB0, started at unix time 1765521600.123456 s
//! 0.000120 > 02
//! 0.000410 < 10
//! 0.000530 > 01 07 10 10 03 15
//! ```
//!
//! The first column is seconds since the trace started, `>` is written by this end, `<` read
//! by it; bytes are hex. Consecutive reads are grouped until the next write, a read timeout
//! or 32 bytes.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::stream::ByteStream;

const READ_GROUP: usize = 32;

/// A [`ByteStream`] wrapper that records the session to a writer (usually a file).
pub struct TraceStream<S> {
    inner: S,
    out: Box<dyn Write + Send>,
    start: Instant,
    reads: Vec<u8>,
    reads_at: Duration,
}

impl<S> std::fmt::Debug for TraceStream<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TraceStream").finish_non_exhaustive()
    }
}

impl<S: ByteStream> TraceStream<S> {
    /// Traces `inner` into a new file at `path` (truncated if it exists).
    pub fn to_file(inner: S, path: &Path) -> io::Result<Self> {
        let file = File::create(path).map_err(|e| {
            io::Error::new(
                e.kind(),
                format!("cannot create serial trace {}: {e}", path.display()),
            )
        })?;
        Self::to_writer(inner, Box::new(BufWriter::new(file)))
    }

    /// Traces `inner` into `out`.
    pub fn to_writer(inner: S, mut out: Box<dyn Write + Send>) -> io::Result<Self> {
        let unix = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap_or_default();
        writeln!(
            out,
            "# robcal serial trace of {}, started at unix time {}.{:06} s",
            inner.port_name(),
            unix.as_secs(),
            unix.subsec_micros()
        )?;
        Ok(TraceStream {
            inner,
            out,
            start: Instant::now(),
            reads: Vec::new(),
            reads_at: Duration::ZERO,
        })
    }

    /// The wrapped stream.
    pub fn get_ref(&self) -> &S {
        &self.inner
    }

    fn line(&mut self, at: Duration, dir: char, bytes: &[u8]) -> io::Result<()> {
        let mut s = format!("{:.6} {dir}", at.as_secs_f64());
        for b in bytes {
            s.push_str(&format!(" {b:02x}"));
        }
        writeln!(self.out, "{s}")?;
        self.out.flush()
    }

    fn flush_reads(&mut self) -> io::Result<()> {
        if self.reads.is_empty() {
            return Ok(());
        }
        let bytes = std::mem::take(&mut self.reads);
        self.line(self.reads_at, '<', &bytes)
    }
}

impl<S: ByteStream> ByteStream for TraceStream<S> {
    fn port_name(&self) -> &str {
        self.inner.port_name()
    }

    fn write_frame(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.flush_reads()?;
        let at = self.start.elapsed();
        self.line(at, '>', bytes)?;
        self.inner.write_frame(bytes)
    }

    fn read_byte(&mut self, timeout: Duration) -> io::Result<Option<u8>> {
        let got = self.inner.read_byte(timeout)?;
        match got {
            Some(b) => {
                if self.reads.is_empty() {
                    self.reads_at = self.start.elapsed();
                }
                self.reads.push(b);
                if self.reads.len() >= READ_GROUP {
                    self.flush_reads()?;
                }
            }
            None => self.flush_reads()?,
        }
        Ok(got)
    }

    fn clear_input(&mut self) -> io::Result<()> {
        self.flush_reads()?;
        self.inner.clear_input()
    }
}

impl<S> Drop for TraceStream<S> {
    fn drop(&mut self) {
        if !self.reads.is_empty() {
            let bytes = std::mem::take(&mut self.reads);
            let mut s = format!("{:.6} <", self.reads_at.as_secs_f64());
            for b in bytes {
                s.push_str(&format!(" {b:02x}"));
            }
            // A trace is a diagnostic: failing to finish it must not turn into a panic.
            let _ = writeln!(self.out, "{s}");
        }
        let _ = self.out.flush();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SerialStream;

    #[test]
    fn trace_records_both_directions_in_hex() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("trace.txt");
        let (mut master, slave_path, _slave) = SerialStream::pty_pair().unwrap();
        let client = crate::PortSettings::new(&slave_path).open().unwrap();
        let mut traced = TraceStream::to_file(client, &path).unwrap();
        traced.write_frame(&[0x02]).unwrap();
        master.write_frame(&[0x10, 0xab]).unwrap();
        let t = Duration::from_millis(500);
        assert_eq!(traced.read_byte(t).unwrap(), Some(0x10));
        assert_eq!(traced.read_byte(t).unwrap(), Some(0xab));
        assert_eq!(traced.read_byte(Duration::from_millis(10)).unwrap(), None);
        drop(traced);
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert!(
            lines[0].starts_with("# robcal serial trace of /dev/"),
            "{text}"
        );
        assert!(lines[1].ends_with(" > 02"), "{text}");
        assert!(lines[2].ends_with(" < 10 ab"), "{text}");
        assert_eq!(lines.len(), 3, "{text}");
    }
}
