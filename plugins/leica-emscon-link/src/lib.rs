//! Leica emScon laser-tracker link, as a plain library (the `leica-emscon` plugin uses it)
//!
//! Leica trackers (AT401, AT901, AT960 behind an emScon server, TCP port 700) take binary
//! packets: an 8-byte little-endian header (`lPacketSize`, `type`), then a C struct packed to
//! 4 bytes. The layouts and codes here follow public copies of Leica's `ES_C_API_Def.h`
//! (emScon TPI/SDK 3.6); what the server answers in which situation is partly a
//! **RECONSTRUCTION** to check against a capture (`docs/tracker.md`).
//!
//! - [`Command`], [`Reply`]: the packets and their codec ([`PacketError`] names the offset).
//! - [`ResultStatus`], [`TrackerError`]: status codes and the named errors robcal acts on.
//! - [`PacketReader`]: packets on a TCP stream; [`PacketTrace`]: session traces.
//! - [`EmsconServer`]: a simulated tracker over a [`TrackerBackend`], with an [`ErrorModel`]
//!   and seeded [`TrackerFaultSettings`].
//!
//! # A simulated tracker on a loopback port
//!
//! ```
//! use std::net::TcpStream;
//! use std::time::{Duration, Instant};
//!
//! use nalgebra::{Isometry3, Translation3};
//! use robcal_leica_emscon_link::{
//!     Command, CommandId, EmsconServer, PacketReader, Reply, ResultStatus, write_packet,
//! };
//!
//! let backend = || Ok(Isometry3::from(Translation3::new(2000.0, 500.0, 100.0)));
//! let server = EmsconServer::from_toml("[noise]\nangular_um = 0.0\nangular_um_per_m = 0.0\ndistance_um = 0.0\ndistance_um_per_m = 0.0\n", backend).unwrap();
//! let mut tcp = TcpStream::connect(server.endpoint()).unwrap();
//! let mut reader = PacketReader::new();
//! let mut ask = |c: Command| {
//!     write_packet(&mut tcp, &c.encode()).unwrap();
//!     let bytes = reader.read(&mut tcp, Instant::now() + Duration::from_secs(2)).unwrap().unwrap();
//!     Reply::decode(&bytes).unwrap()
//! };
//! let ok = |command| Reply::Answer { command, status: ResultStatus::ALL_OK };
//! assert_eq!(ask(Command::Initialize), ok(CommandId::Initialize));
//! assert_eq!(ask(Command::FindReflector { approx_distance: 2000.0 }), ok(CommandId::FindReflector));
//! assert_eq!(ask(Command::StartMeasurement), ok(CommandId::StartMeasurement));
//! drop(ask);
//! let bytes = reader.read(&mut tcp, Instant::now() + Duration::from_secs(2)).unwrap().unwrap();
//! let Reply::SingleMeasResult(m) = Reply::decode(&bytes).unwrap() else { panic!() };
//! assert!((m.position[0] - 2000.0).abs() < 1e-9);
//! assert_eq!(server.stop().unwrap().results, 1);
//! ```

pub mod command;
pub mod fault;
pub mod frame;
pub mod noise;
pub mod params;
pub mod reply;
pub mod server;
pub mod status;
pub mod trace;
pub mod wire;

pub use command::{Command, CommandId};
pub use fault::{Fate, TrackerFaultSettings, TrackerFaults};
pub use frame::{FrameError, PacketReader, is_disconnect, write_packet};
pub use noise::{ErrorModel, NoisyReading};
pub use params::{
    AngleUnit, CoordinateSystem, Environment, HumidityUnit, LengthUnit, MeasMode, PressureUnit,
    StationaryMode, TemperatureUnit, Units,
};
pub use reply::{ProbeStationaryResult, Reply, SingleMeasResult};
pub use server::{EmsconServer, EmsconServerSettings, ServeSummary, Station, TrackerBackend};
pub use status::{ResultStatus, TrackerError};
pub use trace::PacketTrace;
pub use wire::{HEADER_LEN, MAX_PACKET_LEN, PacketError};
