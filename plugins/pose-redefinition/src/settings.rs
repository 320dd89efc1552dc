//! The compensator's settings: its TOML table, as it crosses the plugin boundary.

use serde::Deserialize;

use robcal_sdk::{Error, Result};

/// Settings of [`crate::PoseRedefinition`] (file units: mm and degrees).
///
/// Every key is optional; an unknown key is an error. Example:
///
/// ```toml
/// iterate = true
/// tolerance_mm = 1e-4
/// max_iterations = 10
/// max_correction_mm = 5.0
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PoseRedefinitionSettings {
    /// Repeat the correction until the calibrated model lands within the tolerances
    /// (`false`: the linearised one-step Eq. 7).
    pub iterate: bool,
    /// Iterated variant: position tolerance between the calibrated model's predicted pose and
    /// the desired pose (mm).
    pub tolerance_mm: f64,
    /// Iterated variant: orientation tolerance (degrees, angle of the residual rotation).
    pub tolerance_deg: f64,
    /// Iterated variant: most correction iterations per target.
    pub max_iterations: usize,
    /// Largest position correction accepted (mm); a target needing more is reported as an error.
    pub max_correction_mm: f64,
    /// Correct orientation as well as position (`false` for a model calibrated from positions
    /// alone, whose orientation predictions are not calibrated: the target keeps its
    /// orientation and only its position is corrected).
    pub correct_orientation: bool,
    /// Inverse kinematics: position tolerance of the nominal IK (mm). Kept well below
    /// `tolerance_mm` because IK error adds straight into the compensated residual.
    pub ik_tolerance_mm: f64,
    /// Inverse kinematics: orientation tolerance of the nominal IK (degrees).
    pub ik_tolerance_deg: f64,
    /// Inverse kinematics: most iterations per solve.
    pub ik_max_iterations: usize,
}

impl Default for PoseRedefinitionSettings {
    fn default() -> Self {
        PoseRedefinitionSettings {
            iterate: false,
            tolerance_mm: 1e-4,
            tolerance_deg: 1e-5,
            max_iterations: 10,
            max_correction_mm: 5.0,
            correct_orientation: true,
            ik_tolerance_mm: 1e-8,
            ik_tolerance_deg: 1e-8,
            ik_max_iterations: 200,
        }
    }
}

impl PoseRedefinitionSettings {
    /// Parses the settings table (TOML text; empty text means all defaults) and checks ranges.
    pub fn from_toml(text: &str) -> Result<Self> {
        let settings: PoseRedefinitionSettings = toml::from_str(text)
            .map_err(|e| Error::Config(format!("pose-redefinition settings: {e}")))?;
        settings.validate()?;
        Ok(settings)
    }

    fn validate(&self) -> Result<()> {
        let positive = [
            ("tolerance_mm", self.tolerance_mm),
            ("tolerance_deg", self.tolerance_deg),
            ("max_correction_mm", self.max_correction_mm),
            ("ik_tolerance_mm", self.ik_tolerance_mm),
            ("ik_tolerance_deg", self.ik_tolerance_deg),
        ];
        for (key, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::Config(format!(
                    "pose-redefinition settings: `{key}` must be a positive finite number, found {value}"
                )));
            }
        }
        for (key, value) in [
            ("max_iterations", self.max_iterations),
            ("ik_max_iterations", self.ik_max_iterations),
        ] {
            if value == 0 {
                return Err(Error::Config(format!(
                    "pose-redefinition settings: `{key}` must be at least 1, found 0"
                )));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_text_gives_defaults() {
        assert_eq!(
            PoseRedefinitionSettings::from_toml("").unwrap(),
            PoseRedefinitionSettings::default()
        );
    }

    #[test]
    fn keys_are_read() {
        let s = PoseRedefinitionSettings::from_toml(
            "iterate = true\ntolerance_mm = 1e-6\nmax_iterations = 4\nmax_correction_mm = 2.5\n\
             correct_orientation = false",
        )
        .unwrap();
        assert!(!s.correct_orientation);
        assert!(s.iterate);
        assert_eq!(s.tolerance_mm, 1e-6);
        assert_eq!(s.max_iterations, 4);
        assert_eq!(s.max_correction_mm, 2.5);
    }

    #[test]
    fn unknown_key_is_rejected_by_name() {
        let err = PoseRedefinitionSettings::from_toml("iterations = 3").unwrap_err();
        assert!(err.to_string().contains("iterations"), "{err}");
    }

    #[test]
    fn wrong_type_is_rejected() {
        let err = PoseRedefinitionSettings::from_toml("iterate = \"yes\"").unwrap_err();
        assert!(err.to_string().contains("iterate"), "{err}");
    }

    #[test]
    fn non_positive_values_are_rejected() {
        for text in [
            "max_correction_mm = 0.0",
            "tolerance_mm = -1.0",
            "max_iterations = 0",
        ] {
            let err = PoseRedefinitionSettings::from_toml(text).unwrap_err();
            let key = text.split(' ').next().unwrap();
            assert!(err.to_string().contains(key), "{text}: {err}");
        }
    }
}
