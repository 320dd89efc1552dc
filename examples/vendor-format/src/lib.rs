//! The program format of ACME point lists, written as a robot vendor would add a program format
//! to robcal out of tree: plain Rust against `robcal-sdk`, exported with
//! `robcal_sdk::export_plugin!`. robcal itself knows nothing of the format.
//!
//! An ACME point list (`.pts`) has one target per line, `#` starts a comment:
//!
//! ```text
//! # name   x (mm)  y       z       rx (deg) ry   rz    configuration
//! P1       1100.0  50.0    900.0   0        90   0     NUT
//! ```
//!
//! The pose is the TCP of the tool given with `--tool`, in the work object given with `--wobj`;
//! R = Rz(rz)·Ry(ry)·Rx(rx). The configuration ([`configuration`]) is three letters — wrist
//! `N`on-flipped or `F`lipped, elbow `U`p or `D`own, shoulder `T`oward the front or `B`ack —
//! or `*` for any solution.

pub mod configuration;
pub mod list;

use nalgebra::Isometry3;
use robcal_sdk::{
    ConfigurationReading, ConfigurationRequest, Program, ProgramFormat, Result, TargetId,
};

/// The `acme-points` program format.
#[derive(Debug, Clone, Copy, Default)]
pub struct AcmePoints;

impl ProgramFormat for AcmePoints {
    fn extensions(&self) -> Result<Vec<String>> {
        Ok(vec!["pts".into()])
    }

    fn parse(&self, text: &str) -> Result<Program> {
        list::parse(text)
    }

    fn write(&self, text: &str, replacements: &[(TargetId, Isometry3<f64>)]) -> Result<String> {
        list::write(text, replacements)
    }

    fn configurations(
        &self,
        request: &ConfigurationRequest,
    ) -> Result<Vec<Result<ConfigurationReading>>> {
        configuration::read(request)
    }
}

robcal_sdk::export_plugin! {
    name: "acme-points",
    program_format "acme-points": "ACME point lists (.pts): name, x y z rx ry rz, configuration per line"
        => |_: &str| Ok(AcmePoints),
}
