//! A protocol server on a pseudo-terminal: the runner behind every serial simulator.
//!
//! [`PtyServer::start`] opens a pseudo-terminal pair, hands the server end (spoiling what it
//! receives when `receive_faults` say so, see [`ReceiveFaultStream`]) to the caller's protocol
//! server, and runs that server on its own thread until [`PtyServer::stop`] or drop. A client
//! opens [`PtyServer::path`] like any serial port.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

use robcal_sdk::{Error, Result};
use serialport::TTYPort;

use crate::{ByteStream, FaultSettings, ReceiveFaultStream, SerialStream};

/// A protocol server serving one pseudo-terminal on its own thread.
pub struct PtyServer {
    name: String,
    path: String,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<()>>>,
    /// The slave end stays open so the terminal does not hang up between client opens.
    _slave: TTYPort,
}

impl std::fmt::Debug for PtyServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PtyServer")
            .field("name", &self.name)
            .field("path", &self.path)
            .finish_non_exhaustive()
    }
}

impl PtyServer {
    /// Opens a pseudo-terminal and starts the server `build` makes on its server end. `build`
    /// returns the serving loop, which must return when the flag it is given is set. `name`
    /// (`"ARAP"`, `"ROMER"`) names the simulator in errors.
    pub fn start<B, S>(name: &str, receive_faults: &FaultSettings, build: B) -> Result<PtyServer>
    where
        B: FnOnce(Box<dyn ByteStream>) -> Result<S>,
        S: FnOnce(&AtomicBool) -> Result<()> + Send + 'static,
    {
        receive_faults
            .validate()
            .map_err(|e| e.context(format_args!("{name} simulator: receive_faults")))?;
        let (master, path, slave) = SerialStream::pty_pair().map_err(|e| {
            Error::Device(format!(
                "{name} simulator: cannot open a pseudo-terminal: {e}"
            ))
        })?;
        let stream: Box<dyn ByteStream> = if receive_faults.is_none() {
            Box::new(master)
        } else {
            Box::new(ReceiveFaultStream::new(master, receive_faults))
        };
        let serve = build(stream)?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name(format!("{name} simulator"))
            .spawn(move || serve(&flag))
            .map_err(|e| Error::Other(format!("{name} simulator: cannot start its thread: {e}")))?;
        Ok(PtyServer {
            name: name.to_owned(),
            path,
            stop,
            thread: Some(thread),
            _slave: slave,
        })
    }

    /// The device path a client opens (`/dev/pts/N`).
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Stops the server and returns the error it ended with, if any; `Ok` once stopped.
    pub fn stop(&mut self) -> Result<()> {
        self.stop.store(true, Ordering::Relaxed);
        match self.thread.take().map(JoinHandle::join) {
            None | Some(Ok(Ok(()))) => Ok(()),
            Some(Ok(Err(e))) => Err(e),
            Some(Err(_)) => Err(Error::Panic(format!(
                "{} simulator: its server thread panicked",
                self.name
            ))),
        }
    }
}

impl Drop for PtyServer {
    fn drop(&mut self) {
        // Whoever wanted the server's error called `stop`; a drop only ends the thread.
        let _ = self.stop();
    }
}

#[cfg(test)]
mod tests {
    use std::io::Read;
    use std::time::Duration;

    use super::*;

    #[test]
    fn serves_until_stopped_and_reports_the_error_it_ended_with() {
        let mut server = PtyServer::start("TEST", &FaultSettings::default(), |mut stream| {
            Ok(move |stop: &AtomicBool| {
                stream
                    .write_frame(b"hello")
                    .map_err(|e| Error::Device(e.to_string()))?;
                while !stop.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(5));
                }
                Err(Error::Device("the line went dead".into()))
            })
        })
        .unwrap();
        assert!(server.path().starts_with("/dev/"), "{}", server.path());
        let mut client = serialport::new(server.path(), 9600)
            .timeout(Duration::from_secs(2))
            .open_native()
            .unwrap();
        let mut got = [0u8; 5];
        client.read_exact(&mut got).unwrap();
        assert_eq!(&got, b"hello");
        assert_eq!(
            server.stop(),
            Err(Error::Device("the line went dead".into()))
        );
        assert_eq!(server.stop(), Ok(()));
    }

    #[test]
    fn bad_receive_faults_are_refused_before_anything_starts() {
        let faults = FaultSettings {
            drop_probability: 2.0,
            ..FaultSettings::default()
        };
        let err = PtyServer::start("TEST", &faults, |_| {
            Ok(|_: &AtomicBool| -> Result<()> { Ok(()) })
        })
        .unwrap_err();
        assert!(err.to_string().contains("receive_faults"), "{err}");
        assert!(err.to_string().contains("drop_probability"), "{err}");
    }
}
