//! The simulated measuring arm.

use nalgebra::{Point3, Vector3};
use robcal_sdk::{Error, Measurement, MeasurementDevice, Result};
use serde::Deserialize;

use crate::cell::CellHandle;

/// RNG stream of the arm's noise (stream 0 is the true errors, 1 the repeatability).
const NOISE_STREAM: u64 = 2;

/// The virtual arm's settings (its TOML table).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmSettings {
    /// The simulated cell to measure in; its controller must exist. Default `"main"`.
    pub cell: String,
    /// Measurement noise: σ per axis (mm) of an isotropic Gaussian. Default 0.087/√3 ≈
    /// 0.0502 mm, so that the 3-D RMS error is the ROMER arm's stated 0.087 mm.
    pub sigma: f64,
    /// The uncertainty each measurement states (mm). Default 0.087, the ROMER's accuracy.
    pub uncertainty: f64,
    /// Seed of the noise sequence. Default: the cell's seed (on a stream of its own).
    pub seed: Option<u64>,
}

impl Default for ArmSettings {
    fn default() -> Self {
        ArmSettings {
            cell: "main".into(),
            sigma: crate::ROMER_ACCURACY / 3f64.sqrt(),
            uncertainty: crate::ROMER_ACCURACY,
            seed: None,
        }
    }
}

/// A simulated measuring arm (a [`MeasurementDevice`]): measures the true TCP position of a
/// simulated cell's robot in the measuring frame, position only (like the ROMER), with
/// isotropic Gaussian noise.
#[derive(Debug)]
pub struct VirtualArm {
    cell: CellHandle,
    seed: u64,
    /// The cell's move count at the last measurement, and measurements taken since that move.
    since_move: (u64, u64),
    sigma: f64,
    uncertainty: f64,
}

impl VirtualArm {
    /// An arm from its TOML settings table (see [`ArmSettings`]). Fails when the cell does not
    /// exist yet, saying to create the controller first.
    pub fn from_settings(settings: &str) -> Result<VirtualArm> {
        let settings: ArmSettings = toml::from_str(settings)
            .map_err(|e| Error::Config(format!("virtual-cell arm settings: {e}")))?;
        VirtualArm::new(&settings)
    }

    /// An arm from parsed settings.
    pub fn new(settings: &ArmSettings) -> Result<VirtualArm> {
        for (key, value) in [
            ("sigma", settings.sigma),
            ("uncertainty", settings.uncertainty),
        ] {
            if !value.is_finite() || value < 0.0 {
                return Err(Error::Config(format!(
                    "virtual-cell arm settings: {key} = {value}: expected a finite value ≥ 0 (mm)"
                )));
            }
        }
        let cell = CellHandle::attach(&settings.cell, "virtual arm")?;
        let seed = match settings.seed {
            Some(seed) => seed,
            None => cell.with(|c| c.seed())?,
        };
        Ok(VirtualArm {
            cell,
            seed,
            since_move: (u64::MAX, 0),
            sigma: settings.sigma,
            uncertainty: settings.uncertainty,
        })
    }

    /// The handle of the cell this arm measures in.
    pub fn cell(&self) -> &CellHandle {
        &self.cell
    }
}

impl MeasurementDevice for VirtualArm {
    fn measure(&mut self) -> Result<Measurement> {
        let (seed, last) = (self.seed, self.since_move);
        let (truth, z, moves, count) = self.cell.with(|c| {
            let count = if c.moves() == last.0 { last.1 + 1 } else { 0 };
            let z = c.measurement_noise(seed, NOISE_STREAM, count);
            (c.true_tcp(), z, c.moves(), count)
        })?;
        self.since_move = (moves, count);
        let noise = Vector3::from_fn(|i, _| z[i]) * self.sigma;
        Ok(Measurement {
            position: Point3::from(truth.translation.vector + noise),
            orientation: None,
            uncertainty: self.uncertainty,
            orientation_sigma: None,
        })
    }
}
