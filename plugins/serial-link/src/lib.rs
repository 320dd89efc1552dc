//! # robcal-serial-link
//!
//! The serial transport the device plugins (IRB2000 controller link, ROMER arm) share. It knows
//! ports and bytes, never a protocol:
//!
//! - [`settings`]: port path, baud, framing, flow control and timeouts from a component's TOML.
//! - [`stream`]: the [`ByteStream`] trait the protocol codecs run over, and [`SerialStream`]
//!   on a real `serialport::TTYPort` (a device, or one end of `TTYPort::pair()` in tests).
//! - [`trace`]: [`TraceStream`], a wrapper that records every byte of a session to a file.
//! - [`fault`]: seeded fault injection for simulators (corrupted bytes, dropped frames, late
//!   answers, silence, disconnection) on what an end sends; [`receive_fault`]: corrupted bytes
//!   and dropped frames on what it receives (the far end's direction).
//! - [`pty`]: [`PtyServer`], a simulator's protocol server on a pseudo-terminal, on its own
//!   thread.

pub mod fault;
pub mod pty;
pub mod receive_fault;
pub mod settings;
pub mod stream;
pub mod trace;

pub use fault::{FaultSettings, FaultyStream, RequestFate, RequestFaults};
pub use pty::PtyServer;
pub use receive_fault::ReceiveFaultStream;
pub use settings::{FlowControl, Parity, PortSettings};
pub use stream::{ByteStream, SerialStream};
pub use trace::TraceStream;

/// The POSIX serial port type, re-exported so users need not depend on `serialport`.
pub use serialport::TTYPort;

/// A simulator's side of a link: `stream`, recorded to `trace_file` when given, with the
/// send-side `faults` injected when any are set.
pub fn simulator_stream(
    stream: Box<dyn ByteStream>,
    trace_file: Option<&std::path::Path>,
    faults: &FaultSettings,
) -> std::io::Result<Box<dyn ByteStream>> {
    let mut stream = stream;
    if let Some(path) = trace_file {
        stream = Box::new(TraceStream::to_file(stream, path)?);
    }
    if !faults.is_none() {
        stream = Box::new(FaultyStream::new(stream, faults));
    }
    Ok(stream)
}
