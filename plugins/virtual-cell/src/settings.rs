//! The virtual controller's settings: its TOML table, which describes the whole simulated cell.
//!
//! Every key is optional; the defaults make an IRB2000-class robot whose nominal model, after
//! fitting the base, is off by about 1.5 mm on average over a 600 mm cube (the paper's
//! "from 1.5 mm"), with non-geometric effects (compliance, encoder quantisation,
//! repeatability) that stay well under 0.1 mm so a calibration can reach ≤ 0.3 mm. Example:
//!
//! ```toml
//! cell = "main"
//! seed = 7
//! robot = "configs/robots/irb2000.toml"   # default: the embedded IRB2000
//! controller_offsets = { "1.Tz" = 0.08, "2.Tx" = 0.20 }
//!
//! [errors]
//! length_sigma = 0.5      # mm
//! angle_sigma = 0.25      # deg
//! values = { "3.Rx" = 0.05 }
//!
//! [base]
//! position = [2000.0, 0.0, -600.0]
//! angles = [0.2, -0.1, 135.0]
//!
//! [compliance]
//! shoulder = 1e-7         # rad/(N·m)
//! ```

use std::collections::BTreeMap;
use std::path::PathBuf;

use nalgebra::{Isometry3, Translation3, Vector3};
use robcal_sdk::kinematics::{Chain, rotation_from_fixed_xyz};
use robcal_sdk::model::RobotModelFile;
use robcal_sdk::{Error, Result};
use serde::Deserialize;

use crate::compliance::{GravityCompliance, JointCompliance, MassSite, PointMass};
use crate::robot::{ErrorSigma, SimulatedRobot, draw_errors};

/// The virtual controller's settings, which also describe the simulated cell it creates.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSettings {
    /// Name of the simulated cell; devices attach to it with the same `cell`. Default `"main"`.
    pub cell: String,
    /// Seed of every random draw in the cell (true errors, repeatability, and the arm's noise
    /// unless it has its own seed). Default 10: with the default σ it gives a mean nominal
    /// error of 1.6 mm over the 600 mm test cube after the base fit, the median over seeds
    /// 1–30 (whose spread is 0.7–3.7 mm).
    pub seed: u64,
    /// A robot TOML file (relative to the working directory) to simulate instead of the
    /// embedded IRB2000 (`configs/robots/irb2000.toml`). Default none.
    pub robot: Option<PathBuf>,
    /// The true geometric errors.
    pub errors: ErrorSettings,
    /// Where the robot stands in the measuring frame.
    pub base: BaseSettings,
    /// Joint compliance under gravity.
    pub compliance: ComplianceSettings,
    /// Encoder resolution of revolute joints (deg): reported joint values are multiples of it.
    /// Default 0.001°, representative of an IRB2000-class resolver/encoder chain
    /// (≈ 0.03 mm at 1.7 m reach, below the measuring arm's accuracy).
    pub encoder_resolution: f64,
    /// Encoder resolution of prismatic joints (mm). Default 0.001 mm.
    pub encoder_resolution_mm: f64,
    /// Repeatability of revolute joints: σ (deg) of the random error of each joint at each
    /// move. Default 0.0005° (≈ 0.015 mm per joint at 1.7 m, about 0.03 mm at the TCP in all,
    /// in line with the IRB2000's ±0.1 mm pose repeatability as a 3σ band).
    pub repeatability: f64,
    /// Repeatability of prismatic joints: σ (mm) per move. Default 0.005 mm.
    pub repeatability_mm: f64,
    /// Resolution (mm) to which the controller rounds the TCP position it reports. Default
    /// 0.125 mm, the IRB2000's.
    pub tcp_resolution: f64,
    /// Offsets (mm for length steps, deg for angle steps) by name (`"<link>.<step>"`, any step
    /// of the model) that make the controller's own nominal model differ from the shipped
    /// one, e.g. Table 2's `{ "1.Tz" = 0.08, "2.Tx" = 0.20, "3.Tx" = -0.05, "4.Tz" = 0.05,
    /// "6.Tz" = 0.08 }`. Default none: the controller uses the shipped model.
    pub controller_offsets: BTreeMap<String, f64>,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        ControllerSettings {
            cell: "main".into(),
            seed: 10,
            robot: None,
            errors: ErrorSettings::default(),
            base: BaseSettings::default(),
            compliance: ComplianceSettings::default(),
            encoder_resolution: 0.001,
            encoder_resolution_mm: 0.001,
            repeatability: 0.0005,
            repeatability_mm: 0.005,
            tcp_resolution: crate::IRB2000_TCP_RESOLUTION,
            controller_offsets: BTreeMap::new(),
        }
    }
}

/// The true geometric errors of the simulated robot.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ErrorSettings {
    /// σ of each length error parameter (mm). Default 0.5 mm: machining and assembly
    /// tolerances of a medium-size arm.
    pub length_sigma: f64,
    /// σ of each angle error parameter (deg). Default 0.25° (4.4 mrad): joint zero offsets
    /// and axis misalignments of an uncalibrated arm. Over lever arms of 0.7–1.7 m they
    /// dominate, as on real arms; much of their effect is a rigid motion the base fit absorbs,
    /// so with the length errors they leave a median mean error of 1.6 mm over a 600 mm cube
    /// (seeds 1–30), the paper's "1.5 mm before calibration".
    pub angle_sigma: f64,
    /// Exact true errors (mm or deg) for named error parameters, replacing their draws.
    pub values: BTreeMap<String, f64>,
}

impl Default for ErrorSettings {
    fn default() -> Self {
        ErrorSettings {
            length_sigma: 0.5,
            angle_sigma: 0.25,
            values: BTreeMap::new(),
        }
    }
}

/// Where the robot stands in the measuring frame: unknown to the calibration.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BaseSettings {
    /// Robot base origin in the measuring frame (mm). Default (2000, 0, −600): 2 m from the
    /// measuring arm, whose stand puts it above the robot's floor.
    pub position: [f64; 3],
    /// Robot base orientation in the measuring frame, fixed-axis XYZ (deg):
    /// R = Rz(rz)·Ry(ry)·Rx(rx). Default (0.2, −0.1, 135): turned to face the arm, with the
    /// small tilt of two stands that are not exactly level.
    pub angles: [f64; 3],
}

impl Default for BaseSettings {
    fn default() -> Self {
        BaseSettings {
            position: [2000.0, 0.0, -600.0],
            angles: [0.2, -0.1, 135.0],
        }
    }
}

impl BaseSettings {
    /// The base placement as an isometry (mm).
    pub fn isometry(&self) -> Isometry3<f64> {
        let [x, y, z] = self.position;
        let [rx, ry, rz] = self.angles.map(f64::to_radians);
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            rotation_from_fixed_xyz(rx, ry, rz),
        )
    }
}

/// Joint compliance under gravity on the shoulder and the elbow, loaded by point masses at the
/// elbow, the wrist and the tool. Joints are numbered from 1, as on the robot.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ComplianceSettings {
    /// The shoulder joint (1-based). Default 2.
    pub shoulder_joint: usize,
    /// The elbow joint (1-based); the elbow mass sits on its axis. Default 3.
    pub elbow_joint: usize,
    /// The joint on whose axis the wrist mass sits (1-based). Default 5, the wrist centre.
    pub wrist_joint: usize,
    /// Shoulder compliance, rad/(N·m). Default 1e-7: the effective stiffness (10 MN·m/rad)
    /// left after the IRB2000's gravity balancing. With the elbow's it sags the TCP by up to
    /// 0.11 mm over the 600 mm test cube, of which only ≈ 0.013 mm (mean) is not a rigid
    /// motion a base fit absorbs: visible, but well under the 0.3 mm a calibration must reach.
    pub shoulder: f64,
    /// Elbow compliance, rad/(N·m). Default 1e-7.
    pub elbow: f64,
    /// Mass at the elbow (kg). Default 40 kg (upper end of the lower arm, elbow drive).
    pub elbow_mass: f64,
    /// Mass at the wrist centre (kg). Default 25 kg (upper arm and wrist).
    pub wrist_mass: f64,
    /// Mass at the TCP (kg). Default 10 kg, the IRB2000's rated payload.
    pub tool_mass: f64,
    /// Gravity (m/s²), acting along −z of the robot base frame. Default 9.81.
    pub gravity: f64,
}

impl Default for ComplianceSettings {
    fn default() -> Self {
        ComplianceSettings {
            shoulder_joint: 2,
            elbow_joint: 3,
            wrist_joint: 5,
            shoulder: 1e-7,
            elbow: 1e-7,
            elbow_mass: 40.0,
            wrist_mass: 25.0,
            tool_mass: 10.0,
            gravity: 9.81,
        }
    }
}

impl ComplianceSettings {
    /// The compliance model for a robot with `joint_count` joints. A joint number is only
    /// checked when it is used (non-zero compliance or mass), so robots without a wrist can
    /// switch that part off.
    pub fn to_model(&self, joint_count: usize) -> Result<GravityCompliance> {
        let joint = |key: &str, number: usize| -> Result<usize> {
            if number == 0 || number > joint_count {
                Err(Error::Config(format!(
                    "compliance.{key} = {number}: expected a joint number from 1 to \
                     {joint_count} (set the matching compliance or mass to 0 to leave it out)"
                )))
            } else {
                Ok(number - 1)
            }
        };
        let non_negative = |key: &str, value: f64| -> Result<f64> {
            if value.is_finite() && value >= 0.0 {
                Ok(value)
            } else {
                Err(Error::Config(format!(
                    "compliance.{key} = {value}: expected a finite value ≥ 0"
                )))
            }
        };
        let mut joints = Vec::new();
        for (key, number, value) in [
            (
                "shoulder_joint",
                self.shoulder_joint,
                ("shoulder", self.shoulder),
            ),
            ("elbow_joint", self.elbow_joint, ("elbow", self.elbow)),
        ] {
            if non_negative(value.0, value.1)? > 0.0 {
                joints.push(JointCompliance {
                    joint: joint(key, number)?,
                    compliance: value.1,
                });
            }
        }
        let mut masses = Vec::new();
        for (site, mass_key, mass) in [
            (
                Some(("elbow_joint", self.elbow_joint)),
                "elbow_mass",
                self.elbow_mass,
            ),
            (
                Some(("wrist_joint", self.wrist_joint)),
                "wrist_mass",
                self.wrist_mass,
            ),
            (None, "tool_mass", self.tool_mass),
        ] {
            if non_negative(mass_key, mass)? > 0.0 {
                let site = match site {
                    Some((key, number)) => MassSite::JointAxis(joint(key, number)?),
                    None => MassSite::Tcp,
                };
                masses.push(PointMass { site, mass });
            }
        }
        let gravity = non_negative("gravity", self.gravity)?;
        Ok(GravityCompliance {
            joints,
            masses,
            gravity: Vector3::new(0.0, 0.0, -gravity),
        })
    }
}

fn check_non_negative(key: &str, value: f64, unit: &str) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::Config(format!(
            "virtual-cell controller settings: {key} = {value}: expected a finite value ≥ 0 ({unit})"
        )))
    }
}

impl ControllerSettings {
    /// Parses the controller's TOML table. Unknown keys and wrong types are rejected with the
    /// key, line and column; bad values (negative σ, zero resolution) name the key.
    pub fn from_toml(text: &str) -> Result<ControllerSettings> {
        let settings: ControllerSettings = toml::from_str(text)
            .map_err(|e| Error::Config(format!("virtual-cell controller settings: {e}")))?;
        settings.validate()?;
        Ok(settings)
    }

    /// Checks the values that serde cannot.
    pub fn validate(&self) -> Result<()> {
        if self.cell.trim().is_empty() {
            return Err(Error::Config(
                "virtual-cell controller settings: cell: expected a non-empty cell name".into(),
            ));
        }
        check_non_negative("errors.length_sigma", self.errors.length_sigma, "mm")?;
        check_non_negative("errors.angle_sigma", self.errors.angle_sigma, "deg")?;
        check_non_negative("repeatability", self.repeatability, "deg")?;
        check_non_negative("repeatability_mm", self.repeatability_mm, "mm")?;
        check_non_negative("encoder_resolution", self.encoder_resolution, "deg")?;
        check_non_negative("encoder_resolution_mm", self.encoder_resolution_mm, "mm")?;
        check_non_negative("tcp_resolution", self.tcp_resolution, "mm")?;
        let finite = |key: &str, values: &[f64]| -> Result<()> {
            if values.iter().all(|v| v.is_finite()) {
                Ok(())
            } else {
                Err(Error::Config(format!(
                    "virtual-cell controller settings: {key}: expected finite numbers"
                )))
            }
        };
        finite("base.position", &self.base.position)?;
        finite("base.angles", &self.base.angles)?;
        let values: Vec<f64> = self.errors.values.values().copied().collect();
        finite("errors.values", &values)?;
        let offsets: Vec<f64> = self.controller_offsets.values().copied().collect();
        finite("controller_offsets", &offsets)?;
        Ok(())
    }

    /// The nominal robot model: the `robot` file, or the embedded IRB2000.
    pub fn robot_model(&self) -> Result<RobotModelFile> {
        match &self.robot {
            None => RobotModelFile::from_toml(crate::IRB2000_TOML, "configs/robots/irb2000.toml")
                .map_err(|e| Error::Config(format!("embedded IRB2000 model: {e}"))),
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|e| {
                    Error::Config(format!(
                        "virtual-cell controller settings: robot = \"{}\": cannot read it: {e}",
                        path.display()
                    ))
                })?;
                RobotModelFile::from_toml(&text, &path.display().to_string())
                    .map_err(|e| Error::Config(format!("virtual-cell robot model: {e}")))
            }
        }
    }

    /// The error σ in internal units (mm, rad).
    pub fn error_sigma(&self) -> ErrorSigma {
        ErrorSigma {
            length: self.errors.length_sigma,
            angle: self.errors.angle_sigma.to_radians(),
        }
    }

    /// The true errors δ for `chain` (mm / rad): seeded draws, with `errors.values` replacing
    /// the named ones. An unknown name is an error listing the valid ones.
    pub fn true_errors(&self, chain: &Chain) -> Result<Vec<f64>> {
        let mut delta = draw_errors(chain, self.error_sigma(), self.seed);
        let parameters = chain.error_parameters();
        for (name, value) in &self.errors.values {
            let Some(i) = parameters.iter().position(|p| &p.name == name) else {
                let known: Vec<&str> = parameters.iter().map(|p| p.name.as_str()).collect();
                return Err(Error::Config(format!(
                    "virtual-cell controller settings: errors.values.\"{name}\": not an error \
                     parameter of the model (expected one of {})",
                    known.join(", ")
                )));
            };
            delta[i] = if parameters[i].kind.is_rotation() {
                value.to_radians()
            } else {
                *value
            };
        }
        Ok(delta)
    }

    /// The controller's own nominal model: `nominal` with `controller_offsets` folded in.
    pub fn controller_model(&self, nominal: &RobotModelFile) -> Result<RobotModelFile> {
        if self.controller_offsets.is_empty() {
            return Ok(nominal.clone());
        }
        let names: Vec<String> = self.controller_offsets.keys().cloned().collect();
        let marked = nominal.with_identified(&names).map_err(|e| {
            Error::Config(format!(
                "virtual-cell controller settings: controller_offsets: {e}"
            ))
        })?;
        let delta: Vec<f64> = marked
            .chain()
            .error_parameters()
            .iter()
            .map(|p| {
                let value = self.controller_offsets.get(&p.name).copied().unwrap_or(0.0);
                if p.kind.is_rotation() {
                    value.to_radians()
                } else {
                    value
                }
            })
            .collect();
        Ok(marked.with_delta(&delta))
    }
}

impl SimulatedRobot {
    /// The robot the settings describe: their model, seeded errors (plus explicit values),
    /// base placement and compliance. See [`ControllerSettings`] for the defaults.
    pub fn from_settings(settings: &ControllerSettings) -> Result<SimulatedRobot> {
        let nominal = settings.robot_model()?;
        let delta = settings.true_errors(nominal.chain())?;
        let compliance = settings
            .compliance
            .to_model(nominal.chain().joint_count())?;
        SimulatedRobot::new(nominal, delta, settings.base.isometry(), compliance)
    }
}
