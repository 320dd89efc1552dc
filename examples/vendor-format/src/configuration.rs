//! ACME's configuration letters: wrist `N` (axis 5 at or above 0°) or `F` (flipped, below 0°),
//! elbow `U` (the wrist centre on the side of the lower arm it is on at the zero joints) or
//! `D`, shoulder `T` (the wrist centre in front of axis 1) or `B` (behind it); `*` names no
//! configuration. The shoulder and elbow come from the SDK's arm geometry, axis 5 through the
//! model's joint mapping (the controller's axis).

use robcal_sdk::kinematics::arm::Arm;
use robcal_sdk::model::RobotModelFile;
use robcal_sdk::{
    ConfigurationReading, ConfigurationRequest, Error, Result, SolutionConfiguration,
};

/// A configuration: wrist flipped, elbow up, shoulder in front.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Configuration {
    /// `F`: axis 5 below 0°.
    pub flipped: bool,
    /// `U`: the elbow as at the zero joints.
    pub up: bool,
    /// `T`: the wrist centre in front of axis 1.
    pub front: bool,
}

impl Configuration {
    /// The configuration `text` names (`None` for `*`).
    pub fn parse(text: &str) -> std::result::Result<Option<Configuration>, String> {
        if text == "*" {
            return Ok(None);
        }
        let letters: Vec<char> = text.chars().map(|c| c.to_ascii_uppercase()).collect();
        let [
            wrist @ ('N' | 'F'),
            elbow @ ('U' | 'D'),
            shoulder @ ('T' | 'B'),
        ] = letters[..]
        else {
            return Err(format!(
                "configuration `{text}`: expected N or F, U or D, T or B (e.g. NUT), or *"
            ));
        };
        Ok(Some(Configuration {
            flipped: wrist == 'F',
            up: elbow == 'U',
            front: shoulder == 'T',
        }))
    }
}

impl std::fmt::Display for Configuration {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let pick = |yes: bool, a: char, b: char| if yes { a } else { b };
        write!(
            f,
            "{}{}{}",
            pick(self.flipped, 'F', 'N'),
            pick(self.up, 'U', 'D'),
            pick(self.front, 'T', 'B')
        )
    }
}

/// Each target's configuration read on its solutions. A configuration on a robot that is not
/// a six-axis arm cannot be read: an error, not a guess.
pub fn read(request: &ConfigurationRequest) -> Result<Vec<Result<ConfigurationReading>>> {
    let model = RobotModelFile::from_toml(&request.nominal, "the nominal model")
        .map_err(|e| Error::Config(e.to_string()))?;
    let arm = Arm::new(model.chain());
    let of = |arm: &Arm, q: &[f64]| -> Result<Configuration> {
        if q.len() != 6 {
            return Err(Error::Invalid(format!("a solution of {} joints", q.len())));
        }
        let sides = arm.configuration(q);
        Ok(Configuration {
            flipped: model.mapping().to_controller(q)[4] < 0.0,
            up: sides.elbow_as_at_zero,
            front: !sides.shoulder_behind,
        })
    };
    Ok(request
        .targets
        .iter()
        .map(|target| {
            let Some(named) =
                Configuration::parse(&target.configuration).map_err(Error::Invalid)?
            else {
                return Ok(ConfigurationReading::default());
            };
            let Some(arm) = &arm else {
                return Err(Error::Invalid(format!(
                    "configuration `{named}`: the robot is not a six-axis arm"
                )));
            };
            let solutions = target
                .solutions
                .iter()
                .map(|q| {
                    let found = of(arm, q)?;
                    Ok(SolutionConfiguration {
                        configuration: found.to_string(),
                        matches: found == named,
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
    use crate::{AcmePoints, RobcalPlugin};
    use robcal_sdk::testing::InProcess;
    use robcal_sdk::{ProgramFormat, TargetSolutions};

    const IRB2000: &str = include_str!("../../../configs/robots/irb2000.toml");
    const SCARA: &str = include_str!("../../../configs/robots/scara.toml");

    #[test]
    fn letters_are_read_and_refused_with_what_is_expected() {
        let nut = Configuration::parse("nut").unwrap().unwrap();
        assert_eq!(nut.to_string(), "NUT");
        assert_eq!(Configuration::parse("*"), Ok(None));
        for bad in ["NU", "UNT", "NUTS", ""] {
            let err = Configuration::parse(bad).unwrap_err();
            assert!(
                err.contains("expected N or F, U or D, T or B"),
                "{bad}: {err}"
            );
        }
    }

    /// Through the ABI, as robcal sees the format: the wrist of each solution of an IRB2000,
    /// and a configuration on a SCARA refused.
    #[test]
    fn reads_the_configuration_of_each_solution_through_the_abi() {
        let plugin = InProcess::<RobcalPlugin>::new().unwrap();
        let format = plugin
            .create::<dyn ProgramFormat>("acme-points", "")
            .unwrap();
        assert_eq!(format.extensions().unwrap(), ["pts"]);
        let q = vec![0.3, 0.2, 0.1, 0.5, 0.6, 0.2];
        let pi = std::f64::consts::PI;
        let flipped = vec![q[0], q[1], q[2], q[3] - pi, -q[4], q[5] + pi];
        let request = |nominal: &str, configuration: &str| ConfigurationRequest {
            nominal: nominal.into(),
            targets: vec![TargetSolutions {
                configuration: configuration.into(),
                solutions: vec![q.clone(), flipped.clone()],
            }],
        };
        let readings = format.configurations(&request(IRB2000, "FUT")).unwrap();
        assert_eq!(
            readings,
            AcmePoints.configurations(&request(IRB2000, "FUT")).unwrap()
        );
        let reading = readings[0].clone().unwrap();
        assert_eq!(reading.named.as_deref(), Some("FUT"));
        let found: Vec<(&str, bool)> = reading
            .solutions
            .iter()
            .map(|s| (s.configuration.as_str(), s.matches))
            .collect();
        assert_eq!(found, [("NUT", false), ("FUT", true)]);
        let any = format.configurations(&request(SCARA, "*")).unwrap();
        assert_eq!(any[0], Ok(ConfigurationReading::default()));
        let err = format.configurations(&request(SCARA, "NUT")).unwrap()[0]
            .clone()
            .unwrap_err()
            .to_string();
        assert!(err.contains("the robot is not a six-axis arm"), "{err}");
    }
}
