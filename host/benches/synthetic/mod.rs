//! The synthetic IRB2000 data the benchmarks share: random errors (0.5 mm / 0.25°, seed 3),
//! the base 2 m away, 0.05 mm noise, at random joints (seed 5).

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use robcal_sdk::model::RobotModelFile;
use robcal_virtual_cell::robot::ErrorSigma;
use robcal_virtual_cell::synthetic::{Scenario, SyntheticRow, random_joints};

/// The shipped IRB2000 model (Table 1).
pub fn irb2000() -> RobotModelFile {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/robots/irb2000.toml");
    robcal::io::load_robot(&path).expect("the IRB2000 model")
}

/// `n` synthetic measurements of `model`.
pub fn rows(model: &RobotModelFile, n: usize) -> Vec<SyntheticRow> {
    let base = Isometry3::from_parts(
        Translation3::new(2000.0, 0.0, -600.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.8),
    );
    let sigma = ErrorSigma {
        length: 0.5,
        angle: 0.25f64.to_radians(),
    };
    let mut scenario = Scenario::with_random_errors(model.chain().clone(), sigma, 3, base);
    scenario.noise_sigma = 0.05;
    scenario
        .generate(&random_joints(model.chain(), n, 5))
        .expect("synthetic rows")
}
