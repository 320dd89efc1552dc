//! Rigid registration of point sets (Kabsch): the best-fit base placement of a model's
//! predicted positions onto measured ones.

use crate::{Error, Result};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// The rigid transform T minimising Σᵢ ‖T·fromᵢ − toᵢ‖² (Kabsch, by nalgebra's SVD).
///
/// Needs at least three corresponding points, not all on one line.
pub fn kabsch(from: &[Point3<f64>], to: &[Point3<f64>]) -> Result<Isometry3<f64>> {
    if from.len() != to.len() {
        return Err(Error::Invalid(format!(
            "rigid fit: {} source points but {} target points",
            from.len(),
            to.len()
        )));
    }
    if from.len() < 3 {
        return Err(Error::Invalid(format!(
            "rigid fit: needs at least 3 point pairs, got {}",
            from.len()
        )));
    }
    let n = from.len() as f64;
    let centroid = |points: &[Point3<f64>]| -> Vector3<f64> {
        points.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n
    };
    let (ca, cb) = (centroid(from), centroid(to));
    let h: Matrix3<f64> = from
        .iter()
        .zip(to)
        .map(|(a, b)| (a.coords - ca) * (b.coords - cb).transpose())
        .sum();
    if !h.iter().all(|v| v.is_finite()) {
        return Err(Error::Numerical(
            "rigid fit: a point has a non-finite coordinate".into(),
        ));
    }
    // Capped: nalgebra's default iterates until convergence.
    let svd = nalgebra::linalg::SVD::try_new(h, true, true, f64::EPSILON, 1000)
        .ok_or_else(|| Error::Numerical("rigid fit: SVD did not converge".into()))?;
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(Error::Numerical("rigid fit: SVD did not converge".into()));
    };
    let s = svd.singular_values;
    // Two non-zero singular values are needed; the third may vanish for coplanar points.
    let mut sorted = [s[0], s[1], s[2]];
    sorted.sort_by(|a, b| b.total_cmp(a));
    if !sorted.iter().all(|v| v.is_finite()) || sorted[1] <= 1e-12 * sorted[0] || sorted[0] <= 0.0 {
        return Err(Error::Numerical(
            "rigid fit: the points are (nearly) collinear, the rotation is undetermined".into(),
        ));
    }
    let v = v_t.transpose();
    // Guard against a reflection: force det(R) = +1.
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let t = cb - rotation * ca;
    Ok(Isometry3::from_parts(Translation3::from(t), rotation))
}

/// Mean distance ‖transform·fromᵢ − toᵢ‖ (mm) over the pairs: Eq. 8's Ē.
pub fn mean_distance(transform: &Isometry3<f64>, from: &[Point3<f64>], to: &[Point3<f64>]) -> f64 {
    let sum: f64 = from
        .iter()
        .zip(to)
        .map(|(a, b)| (transform * a - b).norm())
        .sum();
    sum / from.len().min(to.len()).max(1) as f64
}
