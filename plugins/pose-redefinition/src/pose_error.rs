//! The pose error [dx dy dz φx φy φz] and the Eq. 7 correction built from it.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use robcal_sdk::kinematics::fixed_xyz_from_rotation;

/// The error of an `actual` pose against a `reference` pose, expressed in the reference pose's
/// own frame: `reference⁻¹ · actual = Trans(d) · Rz(φz)·Ry(φy)·Rx(φx)`.
///
/// φ is the fixed-axis XYZ decomposition of the error rotation. That choice makes the rotation
/// part of Eq. 7, `Rx(−φx)·Ry(−φy)·Rz(−φz)`, the exact inverse of the error rotation (the small-
/// angle vector would agree only to first order); only the order of translation and rotation in
/// Eq. 7 remains linearised, a term of size |d|·|φ|.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseError {
    /// Position error d = (dx, dy, dz) in the reference frame (mm).
    pub translation: Vector3<f64>,
    /// Orientation error φ = (φx, φy, φz), fixed-axis XYZ angles (rad).
    pub rotation: [f64; 3],
}

impl PoseError {
    /// The error of `actual` against `reference`, in the reference pose's frame.
    pub fn between(reference: &Isometry3<f64>, actual: &Isometry3<f64>) -> PoseError {
        let error = reference.inverse() * actual;
        PoseError {
            translation: error.translation.vector,
            rotation: fixed_xyz_from_rotation(&error.rotation),
        }
    }

    /// The Eq. 7 correction `Tx(−dx)·Ty(−dy)·Tz(−dz)·Rx(−φx)·Ry(−φy)·Rz(−φz)`, to be multiplied
    /// on the right of the pose whose frame the error is expressed in.
    pub fn correction(&self) -> Isometry3<f64> {
        let [phi_x, phi_y, phi_z] = self.rotation;
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -phi_x)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -phi_y)
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -phi_z);
        Isometry3::from_parts(Translation3::from(-self.translation), rotation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use robcal_sdk::kinematics::rotation_from_fixed_xyz;

    fn pose(p: [f64; 3], r: [f64; 3]) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            rotation_from_fixed_xyz(r[0], r[1], r[2]),
        )
    }

    #[test]
    fn error_is_expressed_in_the_reference_frame() {
        // Reference rotated 90° about z: a world +x offset is −y in the reference frame.
        let reference = pose([100.0, 0.0, 0.0], [0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let actual = pose([101.0, 0.0, 0.0], [0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let e = PoseError::between(&reference, &actual);
        assert!(
            (e.translation - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-12,
            "{e:?}"
        );
        assert!(e.rotation.iter().all(|a| a.abs() < 1e-12));
    }

    #[test]
    fn rotation_part_of_the_correction_is_the_exact_inverse() {
        let reference = pose([500.0, 200.0, 1200.0], [0.3, -0.7, 1.1]);
        let actual = reference * pose([0.0; 3], [0.01, -0.02, 0.015]);
        let c = PoseError::between(&reference, &actual).correction();
        let back = actual * c;
        assert!(back.rotation.angle_to(&reference.rotation) < 1e-14);
    }

    #[test]
    fn correction_is_exact_for_a_pure_translation_and_second_order_otherwise() {
        let reference = pose([500.0, 200.0, 1200.0], [0.3, -0.7, 1.1]);
        let translated = reference * pose([0.8, -0.5, 0.3], [0.0; 3]);
        let c = PoseError::between(&reference, &translated).correction();
        assert!(
            ((translated * c).translation.vector - reference.translation.vector).norm() < 1e-12
        );

        // d ≈ 1 mm, φ ≈ 2e-3 rad: the translation/rotation order costs ≈ |d|·|φ| ≈ 2 µm.
        let both = reference * pose([0.8, -0.5, 0.3], [1e-3, -2e-3, 5e-4]);
        let e = PoseError::between(&reference, &both);
        let miss =
            ((both * e.correction()).translation.vector - reference.translation.vector).norm();
        let bound = e.translation.norm() * 3e-3;
        assert!(miss > 0.0 && miss < bound, "miss {miss} bound {bound}");
    }
}
