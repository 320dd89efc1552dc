//! Rotation parameterisations used by files and by base registration.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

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

/// The inverse right Jacobian of SO(3) at the rotation vector `phi` (rad): to first order
/// `log(exp(φ)·exp(ε)) = φ + J_r⁻¹(φ)·ε`. An orientation residual `r = log(R_m·R_pᵀ)` moves by
/// `−J_r⁻¹(r)·ω` when the predicted rotation turns by the small world-frame rotation `ω`.
pub fn so3_right_jacobian_inverse(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta = phi.norm();
    let hat = phi.cross_matrix();
    // 1/θ² − (1 + cos θ)/(2θ sin θ), which tends to 1/12 as θ → 0.
    let c = if theta < 1e-4 {
        1.0 / 12.0 + theta * theta / 720.0
    } else {
        1.0 / (theta * theta) - (1.0 + theta.cos()) / (2.0 * theta * theta.sin())
    };
    Matrix3::identity() + 0.5 * hat + c * hat * hat
}

/// Rotation from intrinsic XYZ angles (rad): R = Rx(a)·Ry(b)·Rz(c), the order of the base
/// link's steps Rx·Ry·Rz.
pub fn rotation_from_intrinsic_xyz(a: f64, b: f64, c: f64) -> UnitQuaternion<f64> {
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
