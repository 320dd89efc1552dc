//! Rotation parameterisations used by files and by base registration.

use nalgebra::UnitQuaternion;

/// Rotation from fixed-axis XYZ angles (rad): R = Rz(rz)·Ry(ry)·Rx(rx), the convention of the
/// `rx,ry,rz` columns of CSV files.
pub fn rotation_from_fixed_xyz(rx: f64, ry: f64, rz: f64) -> UnitQuaternion<f64> {
    // nalgebra's roll-pitch-yaw is exactly Rz(yaw)·Ry(pitch)·Rx(roll).
    UnitQuaternion::from_euler_angles(rx, ry, rz)
}

/// Fixed-axis XYZ angles `[rx, ry, rz]` (rad) with R = Rz(rz)·Ry(ry)·Rx(rx);
/// ry ∈ [−π/2, π/2].
pub fn fixed_xyz_from_rotation(r: &UnitQuaternion<f64>) -> [f64; 3] {
    let (rx, ry, rz) = r.euler_angles();
    [rx, ry, rz]
}

/// Rotation from intrinsic XYZ angles (rad): R = Rx(a)·Ry(b)·Rz(c), the order of the base
/// link's steps Rx·Ry·Rz.
pub fn rotation_from_intrinsic_xyz(a: f64, b: f64, c: f64) -> UnitQuaternion<f64> {
    use nalgebra::Vector3;
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), a)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), b)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), c)
}

/// Intrinsic XYZ angles `[a, b, c]` (rad) with R = Rx(a)·Ry(b)·Rz(c); b ∈ [−π/2, π/2].
/// Seeds the base link Rx·Ry·Rz from a registration.
pub fn intrinsic_xyz_from_rotation(r: &UnitQuaternion<f64>) -> [f64; 3] {
    // Rᵀ = Rz(−c)·Ry(−b)·Rx(−a) is a fixed-axis XYZ rotation with angles (−a, −b, −c).
    let [x, y, z] = fixed_xyz_from_rotation(&r.inverse());
    [-x, -y, -z]
}
