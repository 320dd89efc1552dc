//! A simulated laser tracker, written as a measuring-device vendor would write a robcal plugin
//! out of tree: plain Rust against `robcal-sdk`, exported with `robcal_sdk::export_plugin!`.
//!
//! The tracker reports a fixed TCP position plus a fixed offset (its frame is displaced from
//! the nominal one), with a stated uncertainty. Settings (the `[device.settings]` table of a job):
//!
//! ```toml
//! position = [950.0, 0.0, 1585.0]   # mm, where the simulated TCP stands
//! offset = [0.5, -0.25, 0.1]        # mm, the tracker frame's displacement (default 0)
//! uncertainty = 0.015               # mm, one standard deviation (default 0.015)
//! ```

use robcal_sdk::{Error, Measurement, MeasurementDevice, Result};
use serde::Deserialize;

/// Three coordinates (mm).
pub type Point = [f64; 3];

/// The tracker's settings, from its TOML table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// Where the simulated TCP stands (mm).
    pub position: Point,
    /// Displacement of the tracker frame (mm).
    #[serde(default)]
    pub offset: Point,
    /// Stated position uncertainty (mm, 1σ).
    #[serde(default = "default_uncertainty")]
    pub uncertainty: f64,
}

fn default_uncertainty() -> f64 {
    0.015
}

/// A simulated laser tracker.
#[derive(Debug, Clone)]
pub struct SimTracker {
    settings: Settings,
}

impl SimTracker {
    /// Builds the tracker from the text of its TOML settings table.
    pub fn from_settings(settings_toml: &str) -> Result<Self> {
        let settings: Settings = toml::from_str(settings_toml)
            .map_err(|e| Error::Config(format!("sim-tracker settings: {e}")))?;
        if !(settings.uncertainty.is_finite() && settings.uncertainty > 0.0) {
            return Err(Error::Config(format!(
                "sim-tracker settings: `uncertainty` must be a positive number of mm, got {}",
                settings.uncertainty
            )));
        }
        Ok(SimTracker { settings })
    }
}

impl MeasurementDevice for SimTracker {
    fn measure(&mut self) -> Result<Measurement> {
        let [x, y, z] = self.settings.position;
        let [dx, dy, dz] = self.settings.offset;
        Ok(Measurement {
            position: [x + dx, y + dy, z + dz].into(),
            orientation: None,
            uncertainty: self.settings.uncertainty,
            orientation_sigma: None,
        })
    }
}

robcal_sdk::export_plugin! {
    name: "vendor-tracker",
    device "sim-tracker": "Simulated laser tracker: fixed TCP position plus a fixed frame offset"
        => SimTracker::from_settings,
}

#[cfg(test)]
mod tests {
    use super::*;
    use robcal_sdk::testing::InProcess;

    #[test]
    fn measures_position_plus_offset_through_the_abi() {
        let plugin = InProcess::<RobcalPlugin>::new().unwrap();
        let mut tracker = plugin
            .create::<dyn MeasurementDevice>(
                "sim-tracker",
                "position = [950.0, 0.0, 1585.0]\noffset = [0.5, -0.25, 0.1]",
            )
            .unwrap();
        let m = tracker.measure().unwrap();
        let expected = [950.5, -0.25, 1585.1];
        for (got, want) in m.position.iter().zip(expected) {
            assert!(
                (got - want).abs() < 1e-9,
                "{:?} != {expected:?}",
                m.position
            );
        }
        assert!(m.orientation.is_none());
        assert_eq!(m.uncertainty, 0.015);
    }

    #[test]
    fn bad_settings_say_which_field() {
        let plugin = InProcess::<RobcalPlugin>::new().unwrap();
        let err = match plugin.create::<dyn MeasurementDevice>("sim-tracker", "position = [1.0, 2.0]") {
            Ok(_) => panic!("two coordinates must be rejected"),
            Err(e) => e.to_string(),
        };
        assert!(err.contains("sim-tracker settings"), "{err}");
        assert!(err.contains("position"), "{err}");
    }
}
