//! Session traces: every packet that crosses the connection, with direction and time.
//!
//! The format of `robcal-serial-link`'s traces, one line per packet:
//!
//! ```text
//! # robcal tcp trace of 127.0.0.1:700, started at unix time 1765521600.123456 s
//! 0.000120 > 0c 00 00 00 00 00 00 00 07 00 00 00
//! 0.350410 < 10 00 00 00 00 00 00 00 07 00 00 00 00 00 00 00
//! ```
//!
//! The first column is seconds since the trace started, `>` is written by this end, `<` read
//! by it; bytes are hex. A connection opened or lost is a `#` comment line.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

/// A trace file being written.
pub struct PacketTrace {
    out: Box<dyn Write + Send>,
    start: Instant,
}

impl std::fmt::Debug for PacketTrace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PacketTrace").finish_non_exhaustive()
    }
}

impl PacketTrace {
    /// Traces the session with `endpoint` into a new file at `path` (truncated if it exists).
    pub fn to_file(path: &Path, endpoint: &str) -> io::Result<Self> {
        let file = File::create(path).map_err(|e| {
            io::Error::new(
                e.kind(),
                format!("cannot create tcp trace {}: {e}", path.display()),
            )
        })?;
        Self::to_writer(Box::new(BufWriter::new(file)), endpoint)
    }

    /// Traces into `out`.
    pub fn to_writer(mut out: Box<dyn Write + Send>, endpoint: &str) -> io::Result<Self> {
        let unix = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap_or_default();
        writeln!(
            out,
            "# robcal tcp trace of {endpoint}, started at unix time {}.{:06} s",
            unix.as_secs(),
            unix.subsec_micros()
        )?;
        out.flush()?;
        Ok(PacketTrace {
            out,
            start: Instant::now(),
        })
    }

    fn line(&mut self, dir: char, bytes: &[u8]) {
        let mut s = format!("{:.6} {dir}", self.start.elapsed().as_secs_f64());
        for b in bytes {
            s.push_str(&format!(" {b:02x}"));
        }
        // A trace is a diagnostic: failing to write it must not fail the measurement.
        let _ = writeln!(self.out, "{s}").and_then(|_| self.out.flush());
    }

    /// Records a packet written by this end.
    pub fn sent(&mut self, bytes: &[u8]) {
        self.line('>', bytes);
    }

    /// Records a packet read by this end.
    pub fn received(&mut self, bytes: &[u8]) {
        self.line('<', bytes);
    }

    /// Records an event (connection opened or lost) as a comment.
    pub fn note(&mut self, text: &str) {
        let t = self.start.elapsed().as_secs_f64();
        let _ = writeln!(self.out, "# {t:.6} {text}").and_then(|_| self.out.flush());
    }
}
