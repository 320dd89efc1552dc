//! The text of a URDF `<origin>`: rpy from a rotation, near the angles the file had, and
//! numbers rounded so that rounding noise is not written.

use std::f64::consts::{PI, TAU};

use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::parse::UrdfJoint;

/// Decimal places of a written number (m, rad). 1e-12 m is 1e-9 mm, and 1e-12 rad moves a
/// point 2 m away by 2e-9 mm: far below any measurement, and far above the rounding noise
/// (about 1e-17) of the products the numbers come from, which is what this drops.
const DECIMALS: usize = 12;

/// Largest matrix-element difference for which an rpy triple is taken to give the rotation.
const EXACT: f64 = 1e-14;

/// A number (m or rad) as written in an attribute: [`DECIMALS`] places, trailing zeros, a
/// trailing point and the sign of zero dropped (`0.1`, `-0.0004`, `0`), never an exponent.
pub(crate) fn number(v: f64) -> String {
    let fixed = format!("{v:.DECIMALS$}");
    let short = fixed.trim_end_matches('0').trim_end_matches('.');
    if short == "-0" {
        "0".to_owned()
    } else {
        short.to_owned()
    }
}

/// Three numbers as an `xyz` or `rpy` value. A number that rounds to the one already written
/// in `original` (the attribute's current text) is kept as written there, so an unchanged
/// `1.5707963267948966` stays so.
pub(crate) fn three(values: [f64; 3], original: Option<&str>) -> String {
    let tokens: Vec<&str> = original.map_or(Vec::new(), |t| t.split_whitespace().collect());
    let kept = |i: usize, v: f64| -> Option<String> {
        let token = tokens.get(i).filter(|_| tokens.len() == 3)?;
        let old: f64 = token.parse().ok()?;
        (number(old) == number(v)).then(|| (*token).to_owned())
    };
    let texts: Vec<String> = values
        .iter()
        .enumerate()
        .map(|(i, &v)| kept(i, v).unwrap_or_else(|| number(v)))
        .collect();
    texts.join(" ")
}

/// Pose (mm) of a URDF joint's origin in its parent link: Trans(xyz)·Rz(y)·Ry(p)·Rx(r).
pub(crate) fn joint_origin(j: &UrdfJoint) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(Vector3::from(j.xyz) * 1000.0),
        UnitQuaternion::from_rotation_matrix(&rotation(j.rpy)),
    )
}

/// `a` plus the multiple of 2π that brings it nearest `near`.
fn wrapped(a: f64, near: f64) -> f64 {
    a + TAU * ((near - a) / TAU).round()
}

fn rotation([r, p, y]: [f64; 3]) -> Rotation3<f64> {
    Rotation3::from_euler_angles(r, p, y)
}

/// URDF rpy (rad; R = Rz(y)·Ry(p)·Rx(r)) of `r`: of the triples that give `r` to rounding,
/// the one nearest `reference` (the joint's rpy before calibration). Two triples give every
/// rotation, (r, p, y) and (r + π, π − p, y + π), and at pitch ±90° only y ∓ r is defined; taking
/// the nearest keeps the angles where they were when a calibration moves pitch across ±90°
/// (the UR arms' origins sit at 90°) or yaw across ±180°, instead of jumping by π.
pub(crate) fn rpy_near(r: &Rotation3<f64>, reference: [f64; 3]) -> [f64; 3] {
    let m = r.matrix();
    let cos_pitch = m[(0, 0)].hypot(m[(1, 0)]);
    let pitch = (-m[(2, 0)]).atan2(cos_pitch);
    let roll = m[(2, 1)].atan2(m[(2, 2)]);
    let yaw = m[(1, 0)].atan2(m[(0, 0)]);
    let flipped = if pitch >= 0.0 {
        PI - pitch
    } else {
        -PI - pitch
    };
    // At pitch ±90°, R = Rz(y ∓ r)·Ry(±90°): keep the reference's roll, the rest in yaw.
    let psi = (-m[(0, 1)]).atan2(m[(1, 1)]);
    let r0 = reference[0];
    let locked = [r0, pitch, if pitch > 0.0 { psi + r0 } else { psi - r0 }];
    let candidates = [[roll, pitch, yaw], [roll + PI, flipped, yaw + PI], locked];
    let near = |c: [f64; 3]| -> [f64; 3] { [0, 1, 2].map(|i| wrapped(c[i], reference[i])) };
    let error = |c: [f64; 3]| (rotation(c).matrix() - m).amax();
    let distance = |c: [f64; 3]| (0..3).map(|i| (c[i] - reference[i]).abs()).sum::<f64>();
    // Exact triples by distance; if rounding made none exact, the most accurate.
    let key = |c: [f64; 3]| {
        let e = error(c);
        if e <= EXACT { (0, distance(c)) } else { (1, e) }
    };
    candidates
        .into_iter()
        .map(near)
        .min_by(|a, b| {
            key(*a)
                .partial_cmp(&key(*b))
                .unwrap_or(std::cmp::Ordering::Equal)
        })
        .unwrap_or([roll, pitch, yaw])
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn reproduces(rot: &Rotation3<f64>, rpy: [f64; 3]) -> f64 {
        // Matrix elements, not `angle_to` (an acos, itself only good to about 1e-8 here).
        (rot.matrix() - rotation(rpy).matrix()).amax()
    }

    #[test]
    fn rpy_recovers_the_rotation_also_at_gimbal_lock() {
        for rpy in [
            [0.3, -0.4, 2.9],
            [-3.0, 1.2, -0.1],
            [0.0, FRAC_PI_2, 0.7],
            [0.2, -FRAC_PI_2, 0.7],
            [1.0, FRAC_PI_2 - 1e-9, -0.5],
        ] {
            let rot = rotation(rpy);
            for reference in [[0.0; 3], rpy, [2.0, -1.0, 3.0]] {
                let got = rpy_near(&rot, reference);
                let diff = reproduces(&rot, got);
                assert!(diff < 1e-14, "{rpy:?} → {got:?}: {diff}");
            }
            // With its own angles as the reference, a rotation gives them back.
            let got = rpy_near(&rot, rpy);
            for i in 0..3 {
                assert!((got[i] - rpy[i]).abs() < 1e-7, "{rpy:?} → {got:?}");
            }
        }
    }

    #[test]
    fn rpy_stays_near_the_reference_when_pitch_crosses_90_degrees() {
        // The UR10's shoulder origin: pitch 90° (as xacro writes pi/2 with pi = 3.14159265).
        for (r0, p0, y0) in [(0.0, 1.570796325, 0.0), (0.3, -FRAC_PI_2, -0.2)] {
            for t in [-1e-3, -1e-6, -1e-9, 0.0, 1e-9, 1e-6, 1e-3] {
                let rot = rotation([r0, p0 + t, y0]);
                let got = rpy_near(&rot, [r0, p0, y0]);
                assert!(reproduces(&rot, got) < 1e-14, "{t}: {got:?}");
                // Only y ∓ r is defined near the lock; pitch must follow t, and nothing jumps.
                assert!((got[1] - (p0 + t)).abs() < 1e-9, "{t}: {got:?}");
                assert!((got[0] - r0).abs() < 1e-3, "{t}: {got:?}");
                assert!((got[2] - y0).abs() < 1e-3, "{t}: {got:?}");
            }
        }
        // Yaw across ±180°: stays on the reference's side.
        let got = rpy_near(&rotation([0.0, 0.0, PI + 1e-4]), [0.0, 0.0, PI]);
        assert!((got[2] - (PI + 1e-4)).abs() < 1e-12, "{got:?}");
    }

    #[test]
    fn numbers_are_rounded_and_unchanged_ones_kept_as_written() {
        assert_eq!(number(0.15 + 1.2e-17), "0.15");
        assert_eq!(number(-1.2e-17), "0");
        assert_eq!(number(1e-17), "0");
        assert_eq!(number(-0.000_412_345_678_901_23), "-0.000412345679");
        assert_eq!(number(2.0), "2");
        assert_eq!(number(1e-5), "0.00001");
        assert_eq!(
            three(
                [1e-18, FRAC_PI_2 + 1e-17, 0.05],
                Some("0 1.5707963267948966 0.05")
            ),
            "0 1.5707963267948966 0.05"
        );
        assert_eq!(
            three([0.1, 0.0, 0.6150004], Some("0.1 0 0.615")),
            "0.1 0 0.6150004"
        );
        assert_eq!(three([0.1, -0.0, 0.2], None), "0.1 0 0.2");
    }
}
