//! A frame defined by three measured points, as a laser tracker measures a tool carrying three
//! reflectors: origin at the first, x axis towards the second, the third in the xy plane.

use crate::{Error, Result};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion};

/// Smallest distance (mm) of the points from each other and of `in_xy` from the x axis: below
/// it the frame's axes are set by the measurement noise, not by the points.
pub const MIN_SPREAD_MM: f64 = 1.0;

/// Three points of a rigid body and the frame they define.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThreePointFrame {
    /// The frame in the points' coordinates (mm): origin at `origin`, x axis towards `on_x`,
    /// z = x × (`in_xy` − `origin`) normalised, y = z × x.
    pub pose: Isometry3<f64>,
    /// |on_x − origin| (mm).
    pub x_length: f64,
    /// Coordinates of `in_xy` along the frame's x and y axes (mm); y > 0.
    pub in_xy_at: [f64; 2],
}

impl ThreePointFrame {
    /// The frame of `origin`, `on_x` and `in_xy` (mm). Fails when a point is not finite or the
    /// three are closer than [`MIN_SPREAD_MM`] to being one point or one line.
    pub fn new(origin: Point3<f64>, on_x: Point3<f64>, in_xy: Point3<f64>) -> Result<Self> {
        let finite = |p: &Point3<f64>| p.iter().all(|v| v.is_finite());
        if !(finite(&origin) && finite(&on_x) && finite(&in_xy)) {
            return Err(Error::Invalid(
                "three-point frame: a point has a non-finite coordinate".into(),
            ));
        }
        let u = on_x - origin;
        let x_length = u.norm();
        if x_length < MIN_SPREAD_MM {
            return Err(Error::Invalid(format!(
                "three-point frame: the x-axis point is {x_length:.4} mm from the origin, expected at least {MIN_SPREAD_MM} mm"
            )));
        }
        let x = u / x_length;
        let v = in_xy - origin;
        let normal = x.cross(&v);
        let height = normal.norm();
        if height < MIN_SPREAD_MM {
            return Err(Error::Invalid(format!(
                "three-point frame: the xy-plane point is {height:.4} mm from the x axis, expected at least {MIN_SPREAD_MM} mm"
            )));
        }
        let z = normal / height;
        let y = z.cross(&x);
        let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
        Ok(ThreePointFrame {
            pose: Isometry3::from_parts(
                Translation3::from(origin.coords),
                UnitQuaternion::from_rotation_matrix(&rotation),
            ),
            x_length,
            in_xy_at: [v.dot(&x), height],
        })
    }

    /// Standard deviation (rad) of the frame's small rotation about its own x, y and z axes
    /// when every coordinate of the three points has independent noise of σ `sigma_mm` (mm),
    /// to first order. About y and z the x axis tilts by the x-axis point's error across it
    /// (√2·σ/|x|); about x the plane turns by the xy-plane point's error out of it, less the
    /// part the x axis's own tilt takes along.
    pub fn rotation_sigma(&self, sigma_mm: f64) -> [f64; 3] {
        let length = self.x_length;
        let [a, h] = self.in_xy_at;
        let k = a / length;
        let about_x = sigma_mm * (1.0 + k * k + (1.0 - k) * (1.0 - k)).sqrt() / h;
        let about_yz = sigma_mm * 2f64.sqrt() / length;
        [about_x, about_yz, about_yz]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;

    fn pose() -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(-500.0, -1500.0, 500.0),
            UnitQuaternion::from_euler_angles(0.4, -1.1, 2.6),
        )
    }

    /// Points at nest coordinates (mm) placed by `pose`.
    fn placed(pose: &Isometry3<f64>, local: [[f64; 3]; 3]) -> [Point3<f64>; 3] {
        local.map(|[x, y, z]| pose * Point3::new(x, y, z))
    }

    const NEST: [[f64; 3]; 3] = [[0.0, 0.0, 0.0], [250.0, 0.0, 0.0], [240.0, 250.0, 0.0]];

    #[test]
    fn recovers_the_frame_the_points_were_placed_by() {
        let truth = pose();
        let [o, x, p] = placed(&truth, NEST);
        let frame = ThreePointFrame::new(o, x, p).unwrap();
        let d = frame.pose.inverse() * truth;
        assert!(d.translation.vector.norm() < 1e-9, "{d}");
        assert!(d.rotation.angle() < 1e-12, "{}", d.rotation.angle());
        assert!((frame.x_length - 250.0).abs() < 1e-9);
        assert!((frame.in_xy_at[0] - 240.0).abs() < 1e-9);
        assert!((frame.in_xy_at[1] - 250.0).abs() < 1e-9);
    }

    #[test]
    fn a_third_point_off_the_plane_only_sets_the_plane_not_the_x_axis() {
        let truth = pose();
        let [o, x, _] = placed(&truth, NEST);
        // Out of the xy plane: the plane (through x) turns, the x axis does not.
        let p = truth * Point3::new(100.0, 200.0, 200.0);
        let frame = ThreePointFrame::new(o, x, p).unwrap();
        let x_axis = frame.pose.rotation * Vector3::x();
        assert!((x_axis - truth.rotation * Vector3::x()).norm() < 1e-12);
        let turned = (truth.rotation.inverse() * frame.pose.rotation).scaled_axis();
        assert!((turned - Vector3::new(45f64.to_radians(), 0.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn degenerate_points_are_refused_with_the_distance() {
        let o = Point3::new(0.0, 0.0, 0.0);
        let near = Point3::new(0.5, 0.0, 0.0);
        let e = ThreePointFrame::new(o, near, Point3::new(0.0, 100.0, 0.0)).unwrap_err();
        assert!(e.to_string().contains("0.5000 mm from the origin"), "{e}");
        let x = Point3::new(100.0, 0.0, 0.0);
        let e = ThreePointFrame::new(o, x, Point3::new(300.0, 0.2, 0.0)).unwrap_err();
        assert!(e.to_string().contains("0.2000 mm from the x axis"), "{e}");
        let e = ThreePointFrame::new(o, x, Point3::new(f64::NAN, 1.0, 0.0)).unwrap_err();
        assert!(e.to_string().contains("non-finite"), "{e}");
    }

    /// The stated σ of the rotation matches the spread of frames built from noisy points.
    #[test]
    fn rotation_sigma_matches_the_spread_of_noisy_frames() {
        let truth = pose();
        let exact = placed(&truth, NEST);
        let frame = ThreePointFrame::new(exact[0], exact[1], exact[2]).unwrap();
        let sigma = 0.05;
        let stated = frame.rotation_sigma(sigma);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let normal = |rng: &mut rand_chacha::ChaCha8Rng| -> f64 { rng.sample(StandardNormal) };
        let n = 20_000;
        let mut sum_sq = Vector3::zeros();
        for _ in 0..n {
            let noisy = exact.map(|p| {
                p + Vector3::new(normal(&mut rng), normal(&mut rng), normal(&mut rng)) * sigma
            });
            let f = ThreePointFrame::new(noisy[0], noisy[1], noisy[2]).unwrap();
            // The small rotation in the frame's own axes.
            let w = (frame.pose.rotation.inverse() * f.pose.rotation).scaled_axis();
            sum_sq += w.component_mul(&w);
        }
        for axis in 0..3 {
            let measured = (sum_sq[axis] / n as f64).sqrt();
            let ratio = measured / stated[axis];
            assert!(
                (ratio - 1.0).abs() < 0.03,
                "axis {axis}: stated {:e} rad, measured {measured:e} rad",
                stated[axis]
            );
        }
    }
}
