//! Where the device should find the TCP of the next point: the nominal model's prediction
//! mapped into the device frame by a rigid registration (Kabsch) of the points acquired so far.
//!
//! The nominal model misses by a few mm, well within what a laser tracker's beam locks onto
//! (its `lock_radius_mm` / capture range), so the tracker can point at the predicted position
//! instead of searching. Before enough points determine the device frame there is no
//! prediction and the device searches.

use nalgebra::Point3;
use robcal_sdk::kinematics::Chain;
use robcal_sdk::kinematics::registration::kabsch;

/// Points acquired before a prediction is made: a rotation needs three points off one line;
/// the fourth guards against a nearly degenerate first triangle.
pub const MIN_POINTS: usize = 4;

/// The acquired points as the nominal model predicts them (robot base frame, mm) and as the
/// device measured them (device frame, mm).
#[derive(Debug, Clone, Default)]
pub struct ExpectedPosition {
    predicted: Vec<Point3<f64>>,
    measured: Vec<Point3<f64>>,
}

impl ExpectedPosition {
    /// Records an acquired point: model joints `q` (rad / mm) and the measured position.
    pub fn record(&mut self, chain: &Chain, q: &[f64], measured: Point3<f64>) {
        self.predicted.push(tcp(chain, q));
        self.measured.push(measured);
    }

    /// The expected TCP position at model joints `q`, in the device frame (mm); `None` while
    /// fewer than [`MIN_POINTS`] points are recorded or they do not determine a rotation.
    pub fn at(&self, chain: &Chain, q: &[f64]) -> Option<Point3<f64>> {
        if self.predicted.len() < MIN_POINTS {
            return None;
        }
        let device_from_base = kabsch(&self.predicted, &self.measured).ok()?;
        Some(device_from_base * tcp(chain, q))
    }
}

fn tcp(chain: &Chain, q: &[f64]) -> Point3<f64> {
    Point3::from(chain.forward(q, &[]).translation.vector)
}

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, Vector3};
    use robcal_sdk::model::RobotModelFile;

    use super::*;

    fn irb2000() -> Chain {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../configs/robots/irb2000.toml"
        ))
        .unwrap();
        RobotModelFile::from_toml(&text, "irb2000.toml")
            .unwrap()
            .chain()
            .clone()
    }

    #[test]
    fn predicts_in_the_device_frame_after_four_points_that_determine_a_rotation() {
        let chain = irb2000();
        let device_from_base = Isometry3::new(
            Vector3::new(2000.0, 100.0, -600.0),
            Vector3::new(0.01, -0.02, 2.3),
        );
        let q = |i: usize| -> Vec<f64> {
            let t = i as f64;
            vec![
                0.3 * t.sin(),
                0.2 + 0.05 * t,
                0.1 * t.cos(),
                0.2,
                0.8 - 0.03 * t,
                0.1 * t,
            ]
        };
        let mut e = ExpectedPosition::default();
        for i in 0..MIN_POINTS {
            assert_eq!(e.at(&chain, &q(i)), None, "point {i}");
            e.record(&chain, &q(i), device_from_base * tcp(&chain, &q(i)));
        }
        let want = device_from_base * tcp(&chain, &q(9));
        let got = e.at(&chain, &q(9)).expect("a prediction");
        assert!((got - want).norm() < 1e-6, "{got} vs {want}");

        // Four measurements at one pose determine no rotation: no prediction.
        let mut same = ExpectedPosition::default();
        for _ in 0..MIN_POINTS {
            same.record(&chain, &q(1), Point3::new(1.0, 2.0, 3.0));
        }
        assert_eq!(same.at(&chain, &q(2)), None);
    }
}
