//! The virtual cell's laser-tracker simulator, component `emscon` of kind `simulator`: an
//! [`EmsconServer`] on 127.0.0.1 (an ephemeral port unless `port` says otherwise) that measures
//! the true TCP of a simulated [`crate::Cell`], so the real `leica-emscon` device can be driven
//! against the cell. Its endpoint is `127.0.0.1:PORT`.
//!
//! Settings (a job's `[simulator.emscon]` table): `cell` (default `"main"`), the cell whose
//! true TCP carries the reflector (or the 6-DoF probe); every other key is the server's
//! ([`EmsconServerSettings`]: `port`, `probe_6dof`, `seed`, `lock_radius_mm`, `trace_file`,
//! `[station]`, `[noise]`, `[air]`, `[faults]`; see `docs/tracker.md`).
//!
//! The cell is looked up by name at every reflector request, not when the simulator starts:
//! simulators start before the job's controller, and an in-process virtual controller creates
//! its cell only then.

use robcal_leica_emscon_link::{EmsconServer, EmsconServerSettings};
use robcal_sdk::{Error, Result, Simulator};

use crate::cell::CellHandle;

/// A Leica tracker (emScon over TCP) looking at a simulated cell's TCP.
#[derive(Debug)]
pub struct EmsconSimulator {
    endpoint: String,
    server: Option<EmsconServer>,
}

impl EmsconSimulator {
    /// Starts serving from the settings' TOML text (see the module docs).
    pub fn from_settings(text: &str) -> Result<EmsconSimulator> {
        let what = "virtual-cell simulator `emscon` settings";
        let mut table: toml::Table =
            toml::from_str(text).map_err(|e| Error::Config(format!("{what}: {e}")))?;
        let cell = match table.remove("cell") {
            None => "main".to_owned(),
            Some(toml::Value::String(name)) => name,
            Some(other) => {
                return Err(Error::Config(format!(
                    "{what}: cell = {other}: expected the name of a simulated cell, e.g. \
                     cell = \"main\""
                )));
            }
        };
        let server: EmsconServerSettings = toml::Value::Table(table)
            .try_into()
            .map_err(|e| Error::Config(format!("{what}: {e}")))?;
        let backend = move || CellHandle::attach(&cell, "emScon simulator")?.with(|c| c.true_tcp());
        let server = EmsconServer::start(&server, backend)?;
        Ok(EmsconSimulator {
            endpoint: server.endpoint().to_owned(),
            server: Some(server),
        })
    }
}

impl Simulator for EmsconSimulator {
    fn endpoint(&self) -> Result<String> {
        Ok(self.endpoint.clone())
    }

    fn stop(&mut self) -> Result<()> {
        match self.server.take() {
            Some(server) => server.stop().map(|_| ()),
            None => Ok(()),
        }
    }
}
