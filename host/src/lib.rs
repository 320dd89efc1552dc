//! The robcal host: plugin discovery and loading, job files, the calibration pipeline.
//! The `robcal` binary is a thin layer over this library ([`cmd::main`]).
//!
//! Layers, each knowing only those below it: `cmd` (arguments and printing) → `pipeline`
//! (a job's stages) → `identification`, `plan`, `program`, `report`, `html` → `io` (files), `components`,
//! `plugins`, `simulator`.

pub mod cmd;
pub mod compensation;
pub mod components;
pub mod html;
pub mod identification;
pub mod io;
pub mod iso9283;
pub mod job;
pub mod pipeline;
pub mod plan;
pub mod plugins;
pub mod program;
pub mod report;
pub mod role;
pub mod serial_trace;
pub mod simulator;
#[cfg(test)]
pub(crate) mod test_support;
pub mod urdf;
