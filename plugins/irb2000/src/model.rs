//! The ABB IRB2000 kinematic model of Table 1, served as a [`RobotModel`].

use robcal_sdk::model::RobotModelFile;
use robcal_sdk::{Result, RobotModel};

/// The shipped robot TOML of the IRB2000 (`configs/robots/irb2000.toml`), Table 1 verbatim.
pub const IRB2000_TOML: &str = include_str!("../../../configs/robots/irb2000.toml");

/// The IRB2000 model of Table 1 (25 error parameters, six revolute joints).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Irb2000Model;

impl Irb2000Model {
    /// The model; it has no settings.
    pub fn new() -> Self {
        Irb2000Model
    }

    /// The parsed model (chain, mapping, bounds).
    pub fn model(&self) -> RobotModelFile {
        RobotModelFile::from_toml(IRB2000_TOML, "irb2000.toml")
            .expect("the shipped irb2000.toml is checked by the tests")
    }
}

impl RobotModel for Irb2000Model {
    fn description(&self) -> Result<String> {
        Ok(IRB2000_TOML.to_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn description_parses_and_gives_the_check_pose() {
        let text = Irb2000Model::new().description().unwrap();
        let m = RobotModelFile::from_toml(&text, "irb2000").unwrap();
        assert_eq!(m.chain().error_parameters().len(), 25);
        let p = m.chain().forward(&[0.0; 6], &[]).translation.vector;
        let err = ((p.x - 950.0).powi(2) + p.y.powi(2) + (p.z - 1585.0).powi(2)).sqrt();
        assert!(err < 1e-3, "TCP at q = 0: {p:?}");
    }
}
