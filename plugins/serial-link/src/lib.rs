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
//!   answers, silence, disconnection).

pub mod fault;
pub mod settings;
pub mod stream;
pub mod trace;

pub use fault::{FaultSettings, FaultyStream, RequestFate, RequestFaults};
pub use settings::{FlowControl, Parity, PortSettings};
pub use stream::{ByteStream, SerialStream};
pub use trace::TraceStream;

/// The POSIX serial port type, re-exported so users need not depend on `serialport`.
pub use serialport::TTYPort;
