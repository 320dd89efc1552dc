//! A target's configuration data — RAPID `[cf1, cf4, cf6, cfx]`, KRL `S` and `T` — read on the
//! joints of a six-axis arm.
//!
//! Both notations name an arm configuration ([`robcal_sdk::kinematics::arm`]: shoulder,
//! elbow) and the signs or quadrants of the controller's axis values (through the model's
//! joint mapping):
//! - axis quadrants (RAPID cf1, cf4, cf6): ⌊q / 90°⌋;
//! - axis signs (KRL T: bit k set when axis k + 1 is below 0°);
//! - shoulder: RAPID cfx 4, KRL S bit 0 (the overhead area);
//! - elbow: RAPID cfx 2 on the other side than at the zero joints ("behind the lower arm"),
//!   KRL S bit 1 on the zero joints' side ("A3 ≥ φ");
//! - wrist: axis 5 negative (RAPID cfx 1, KRL S bit 2).

use std::f64::consts::FRAC_PI_2;
use std::fmt::Display;

use robcal_sdk::kinematics::arm::Arm;
use robcal_sdk::model::{JointMapping, RobotModelFile};
use robcal_sdk::{
    ConfigurationReading, ConfigurationRequest, Error, Result, SolutionConfiguration,
};

/// How far (rad) an axis may be beyond a boundary of the quadrant or sign the configuration
/// gives it and still match: an axis at a boundary (a tool-down target's axis 4 at 0°) has
/// the same solution on both sides, and a compensation of a few tenths of a millimetre may
/// move it across. A controller picks the solution nearest the configuration's quadrant;
/// KUKA's ignores turn bits within ±2° of 0°.
pub const BOUNDARY_TOLERANCE: f64 = 2.0 * std::f64::consts::PI / 180.0;

/// What a configuration is read from in a joint vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmPose {
    /// The controller's axis values (rad).
    pub axes: [f64; 6],
    /// The wrist centre behind axis 1.
    pub shoulder_behind: bool,
    /// The wrist centre on the side of the line through axes 2 and 3 it is on at the zero
    /// joints.
    pub elbow_as_at_zero: bool,
    /// Axis 5 below 0°.
    pub wrist_negative: bool,
}

/// A six-axis arm with its controller's joint mapping.
pub struct ArmReader {
    arm: Arm,
    mapping: JointMapping,
}

impl ArmReader {
    /// The arm of the nominal model (robot TOML text); `None` when it is not a six-axis arm of
    /// revolute joints.
    pub fn from_model(nominal: &str) -> Result<Option<ArmReader>> {
        let model = RobotModelFile::from_toml(nominal, "the nominal model")
            .map_err(|e| Error::Config(e.to_string()))?;
        Ok(Arm::new(model.chain()).map(|arm| ArmReader {
            arm,
            mapping: model.mapping().clone(),
        }))
    }

    /// The configuration of model joints `q` (rad); an error unless there are six.
    pub fn pose(&self, q: &[f64]) -> Result<ArmPose> {
        if q.len() != 6 {
            return Err(Error::Invalid(format!(
                "a solution of {} joint values for a six-axis arm",
                q.len()
            )));
        }
        let sides = self.arm.configuration(q);
        let controller = self.mapping.to_controller(q);
        let mut axes = [0.0; 6];
        axes.copy_from_slice(&controller[..6]);
        Ok(ArmPose {
            axes,
            shoulder_behind: sides.shoulder_behind,
            elbow_as_at_zero: sides.elbow_as_at_zero,
            wrist_negative: axes[4] < 0.0,
        })
    }
}

/// ⌊q / 90°⌋.
pub fn quadrant(q: f64) -> i64 {
    (q / FRAC_PI_2).floor() as i64
}

/// Whether axis value `q` is in quadrant `cf`, within [`BOUNDARY_TOLERANCE`].
pub fn in_quadrant(q: f64, cf: i64) -> bool {
    let lo = cf as f64 * FRAC_PI_2;
    q >= lo - BOUNDARY_TOLERANCE && q < lo + FRAC_PI_2 + BOUNDARY_TOLERANCE
}

/// Whether axis value `q` has the sign named (`negative`: below 0°), within
/// [`BOUNDARY_TOLERANCE`].
pub fn has_sign(q: f64, negative: bool) -> bool {
    if negative {
        q < BOUNDARY_TOLERANCE
    } else {
        q >= -BOUNDARY_TOLERANCE
    }
}

/// A notation of configuration data.
pub trait Notation: Display + Sized {
    /// The configuration `text` names (`None` when it names none); an error says what is
    /// wrong with it.
    fn parse(text: &str) -> std::result::Result<Option<Self>, String>;
    /// The configuration of `pose` in this notation.
    fn of(pose: &ArmPose) -> Self;
    /// Whether `pose` has this configuration.
    fn matches(&self, pose: &ArmPose) -> bool;
}

/// [`robcal_sdk::ProgramFormat::configurations`] for notation `N`. A robot that is not a
/// six-axis arm has no configuration in it: every solution will do.
pub fn read<N: Notation>(
    request: &ConfigurationRequest,
) -> Result<Vec<Result<ConfigurationReading>>> {
    let arm = ArmReader::from_model(&request.nominal)?;
    Ok(request
        .targets
        .iter()
        .map(|target| {
            let named = N::parse(&target.configuration).map_err(Error::Invalid)?;
            let (Some(named), Some(arm)) = (named, &arm) else {
                return Ok(ConfigurationReading::default());
            };
            let solutions = target
                .solutions
                .iter()
                .map(|q| {
                    let pose = arm.pose(q)?;
                    Ok(SolutionConfiguration {
                        configuration: N::of(&pose).to_string(),
                        matches: named.matches(&pose),
                    })
                })
                .collect::<Result<_>>()?;
            Ok(ConfigurationReading {
                named: Some(named.to_string()),
                solutions,
            })
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::confdata::Confdata;
    use crate::status_turn::StatusTurn;
    use robcal_sdk::TargetSolutions;

    const IRB2000: &str = include_str!("../../../configs/robots/irb2000.toml");
    const SCARA: &str = include_str!("../../../configs/robots/scara.toml");
    /// Axis 1 at 17°, 4 at 29°, 5 at 34°, 6 at 11°: in front of axis 1, the elbow as at zero.
    const JOINTS: [f64; 6] = [0.3, 0.2, 0.1, 0.5, 0.6, 0.2];

    /// [`JOINTS`] in the other wrist: axes 4 and 6 half a turn round, axis 5 negated.
    fn flipped() -> Vec<f64> {
        let [q1, q2, q3, q4, q5, q6] = JOINTS;
        let pi = std::f64::consts::PI;
        vec![q1, q2, q3, q4 + pi, -q5, q6 + pi]
    }

    fn request(
        nominal: &str,
        configuration: &str,
        solutions: Vec<Vec<f64>>,
    ) -> ConfigurationRequest {
        ConfigurationRequest {
            nominal: nominal.into(),
            targets: vec![TargetSolutions {
                configuration: configuration.into(),
                solutions,
            }],
        }
    }

    fn reading<N: Notation>(configuration: &str, solutions: Vec<Vec<f64>>) -> ConfigurationReading {
        read::<N>(&request(IRB2000, configuration, solutions)).unwrap()[0]
            .clone()
            .unwrap()
    }

    fn summary(r: &ConfigurationReading) -> Vec<(&str, bool)> {
        r.solutions
            .iter()
            .map(|s| (s.configuration.as_str(), s.matches))
            .collect()
    }

    #[test]
    fn rapid_confdata_names_the_quadrants_and_the_wrist_of_a_solution() {
        let r = reading::<Confdata>(
            "[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]",
            vec![JOINTS.to_vec(), flipped()],
        );
        assert_eq!(r.named.as_deref(), Some("[0,0,0,0]"));
        assert_eq!(summary(&r), [("[0,0,0,0]", true), ("[0,2,2,1]", false)]);
        let r = reading::<Confdata>("[0,2,2,1],[9E9]", vec![JOINTS.to_vec(), flipped()]);
        assert_eq!(summary(&r), [("[0,0,0,0]", false), ("[0,2,2,1]", true)]);
        // Axis 4 one degree below 0° is still in quadrant 0 (the boundary tolerance).
        let mut near = JOINTS.to_vec();
        near[3] = -1f64.to_radians();
        let r = reading::<Confdata>("[0,0,0,0]", vec![near]);
        assert_eq!(summary(&r), [("[0,-1,0,0]", true)]);
    }

    #[test]
    fn krl_status_and_turn_name_the_arm_and_the_axis_signs_of_a_solution() {
        let r = reading::<StatusTurn>(
            "S 'B010',T 'B000000',E1 0.0",
            vec![JOINTS.to_vec(), flipped()],
        );
        assert_eq!(r.named.as_deref(), Some("S 'B010', T 'B000000'"));
        assert_eq!(
            summary(&r),
            [
                ("S 'B010', T 'B000000'", true),
                ("S 'B110', T 'B010000'", false)
            ]
        );
        // A POS without S and T names no configuration.
        assert_eq!(
            reading::<StatusTurn>("", vec![JOINTS.to_vec()]),
            ConfigurationReading::default()
        );
    }

    #[test]
    fn what_cannot_be_read_is_an_error_and_a_robot_that_is_no_six_axis_arm_has_none() {
        let readings = read::<Confdata>(&ConfigurationRequest {
            nominal: IRB2000.into(),
            targets: vec![
                TargetSolutions {
                    configuration: "[0,0,0,9]".into(),
                    solutions: vec![JOINTS.to_vec()],
                },
                TargetSolutions {
                    configuration: "[0,0,0,0]".into(),
                    solutions: vec![JOINTS[..5].to_vec()],
                },
            ],
        })
        .unwrap();
        let errors: Vec<String> = readings
            .iter()
            .map(|r| r.clone().unwrap_err().to_string())
            .collect();
        assert!(errors[0].contains("cfx 9 is not 0 to 7"), "{}", errors[0]);
        assert!(
            errors[1].contains("a solution of 5 joint values for a six-axis arm"),
            "{}",
            errors[1]
        );
        let err = read::<Confdata>(&request("links = 3", "[0,0,0,0]", vec![]))
            .unwrap_err()
            .to_string();
        assert!(err.contains("the nominal model"), "{err}");
        let scara = read::<Confdata>(&request(SCARA, "[0,0,0,0]", vec![vec![0.0; 4]])).unwrap();
        assert_eq!(scara[0], Ok(ConfigurationReading::default()));
        // Text that is no confdata is refused on any robot.
        assert!(read::<Confdata>(&request(SCARA, "[0,0]", vec![])).unwrap()[0].is_err());
    }
}
