//! The simulated tracker's error model: angle encoders, distance meter, refraction.
//!
//! Deliberately simple: independent Gaussian errors on the spherical coordinates of the
//! reflector (horizontal angle, zenith angle, distance) plus the distance scale error of a
//! refractive index computed from the wrong air, and a Gaussian rotation of a 6-DoF probe's
//! orientation. No systematic tracker errors (offsets, axis tilts) are modelled.

use nalgebra::{Point3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use robcal_sdk::{Error, Result};
use serde::Deserialize;

/// One standard deviation of each error (the `[noise]` table of the simulator).
///
/// ```toml
/// [noise]
/// angular_um = 7.5          # lateral error of the angle encoders: constant part (µm)
/// angular_um_per_m = 3.0    # … and per metre of distance (µm/m)
/// distance_um = 5.0         # interferometer / ADM distance error: constant part (µm)
/// distance_um_per_m = 0.2   # … and per metre (µm/m)
/// orientation_deg = 0.01    # 6-DoF probe orientation, per axis (deg)
/// ```
///
/// The defaults are half the maximum permissible errors Leica states for an AT960
/// (±15 µm + 6 µm/m lateral, ±10 µm distance), taken as 2σ.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErrorModel {
    /// Lateral angular error, constant part (µm).
    #[serde(default = "default_angular_um")]
    pub angular_um: f64,
    /// Lateral angular error per metre of distance (µm/m).
    #[serde(default = "default_angular_um_per_m")]
    pub angular_um_per_m: f64,
    /// Distance error, constant part (µm).
    #[serde(default = "default_distance_um")]
    pub distance_um: f64,
    /// Distance error per metre (µm/m).
    #[serde(default = "default_distance_um_per_m")]
    pub distance_um_per_m: f64,
    /// Orientation error of a 6-DoF probe, per axis (deg).
    #[serde(default = "default_orientation_deg")]
    pub orientation_deg: f64,
}

fn default_angular_um() -> f64 {
    7.5
}
fn default_angular_um_per_m() -> f64 {
    3.0
}
fn default_distance_um() -> f64 {
    5.0
}
fn default_distance_um_per_m() -> f64 {
    0.2
}
fn default_orientation_deg() -> f64 {
    0.01
}

impl Default for ErrorModel {
    fn default() -> Self {
        ErrorModel {
            angular_um: default_angular_um(),
            angular_um_per_m: default_angular_um_per_m(),
            distance_um: default_distance_um(),
            distance_um_per_m: default_distance_um_per_m(),
            orientation_deg: default_orientation_deg(),
        }
    }
}

/// What the model gives for one measurement, in the tracker's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct NoisyReading {
    /// Measured position (mm).
    pub position: Point3<f64>,
    /// Measured orientation (6-DoF).
    pub orientation: UnitQuaternion<f64>,
    /// A-priori σ per coordinate (mm) and total (mm).
    pub position_sigma: ([f64; 3], f64),
    /// A-priori orientation σ per axis (deg).
    pub orientation_sigma_deg: f64,
}

impl ErrorModel {
    /// An error-free model.
    pub const EXACT: ErrorModel = ErrorModel {
        angular_um: 0.0,
        angular_um_per_m: 0.0,
        distance_um: 0.0,
        distance_um_per_m: 0.0,
        orientation_deg: 0.0,
    };

    /// Checks that every σ is finite and not negative.
    pub fn validate(&self) -> Result<()> {
        for (key, v) in [
            ("angular_um", self.angular_um),
            ("angular_um_per_m", self.angular_um_per_m),
            ("distance_um", self.distance_um),
            ("distance_um_per_m", self.distance_um_per_m),
            ("orientation_deg", self.orientation_deg),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::Config(format!(
                    "noise.{key}: expected a standard deviation ≥ 0, got {v}"
                )));
            }
        }
        Ok(())
    }

    /// Lateral σ of the angle encoders at `distance` (mm in, mm out).
    pub fn lateral_sigma(&self, distance: f64) -> f64 {
        (self.angular_um + self.angular_um_per_m * distance / 1000.0) / 1000.0
    }

    /// σ of the distance at `distance` (mm in, mm out).
    pub fn distance_sigma(&self, distance: f64) -> f64 {
        (self.distance_um + self.distance_um_per_m * distance / 1000.0) / 1000.0
    }

    /// Measures a reflector at `position` / `orientation` (tracker frame, mm). The distance is
    /// scaled by `refraction_scale` = n(true air) / n(air set by the client).
    pub fn measure(
        &self,
        position: &Point3<f64>,
        orientation: &UnitQuaternion<f64>,
        refraction_scale: f64,
        rng: &mut impl Rng,
    ) -> NoisyReading {
        let mut normal = || -> f64 { StandardNormal.sample(rng) };
        let d = position.coords.norm();
        let lateral = self.lateral_sigma(d);
        let radial = self.distance_sigma(d);
        let rho = position.x.hypot(position.y);
        let hz = position.y.atan2(position.x);
        let zenith = if d > 0.0 {
            (position.z / d).clamp(-1.0, 1.0).acos()
        } else {
            0.0
        };
        // A lateral error of `lateral` mm is an angle of lateral / radius.
        let hz = hz
            + if rho > 1e-9 {
                normal() * lateral / rho
            } else {
                0.0
            };
        let zenith = zenith
            + if d > 1e-9 {
                normal() * lateral / d
            } else {
                0.0
            };
        let d = d * refraction_scale + normal() * radial;
        let measured = Point3::new(
            d * zenith.sin() * hz.cos(),
            d * zenith.sin() * hz.sin(),
            d * zenith.cos(),
        );
        let o = self.orientation_deg.to_radians();
        let wobble = UnitQuaternion::from_scaled_axis(Vector3::new(
            normal() * o,
            normal() * o,
            normal() * o,
        ));
        let total = (2.0 * lateral * lateral + radial * radial).sqrt();
        NoisyReading {
            position: measured,
            orientation: orientation * wobble,
            position_sigma: ([total / 3f64.sqrt(); 3], total),
            orientation_sigma_deg: self.orientation_deg,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn exact_model_with_matching_air_returns_the_truth() {
        let p = Point3::new(1200.0, -800.0, 300.0);
        let q = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let r = ErrorModel::EXACT.measure(&p, &q, 1.0, &mut rng);
        assert!((r.position - p).norm() < 1e-9, "{:?}", r.position);
        assert!(r.orientation.angle_to(&q) < 1e-12);
    }

    #[test]
    fn refraction_scales_the_distance() {
        let p = Point3::new(5000.0, 0.0, 0.0);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let set = crate::Environment::default();
        let true_air = crate::Environment {
            temperature_c: 21.0,
            ..set
        };
        let scale = true_air.refractive_index() / set.refractive_index();
        let r = ErrorModel::EXACT.measure(&p, &UnitQuaternion::identity(), scale, &mut rng);
        // 1 °C is about −1 ppm: 5 µm short at 5 m.
        let short = 5000.0 - r.position.x;
        assert!((0.004..0.006).contains(&short), "{short}");
    }

    #[test]
    fn scatter_matches_the_stated_sigma() {
        let model = ErrorModel::default();
        let p = Point3::new(3000.0, 2000.0, 500.0);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let n = 4000;
        let mut sq = 0.0;
        let mut stated = 0.0;
        for _ in 0..n {
            let r = model.measure(&p, &UnitQuaternion::identity(), 1.0, &mut rng);
            sq += (r.position - p).norm_squared();
            stated = r.position_sigma.1;
        }
        let rms = (sq / n as f64).sqrt();
        assert!(
            (rms / stated - 1.0).abs() < 0.05,
            "rms {rms} stated {stated}"
        );
    }
}
