//! The reach of a six-axis arm's wrist centre from its shoulder, as joint 3 allows it.
//!
//! In a 6R chain whose axes 1 and 2 meet at a point S (the shoulder) and whose axes 4, 5 and 6
//! meet at a point W (the wrist centre), the distance |W − S| depends on joint 3 alone: joints
//! 1 and 2 turn everything after them about axes through S, which leaves |W − S| as it is, and
//! joints 4–6 turn about axes through W, which leaves W where it is. Joint 3 turns W about
//! axis 3, so |W − S|² = k₀ + k₁·cos q₃ + k₂·sin q₃ exactly. W sits at a fixed offset in the
//! TCP frame, so a target pose fixes the W it needs. A target whose W is farther from S, or
//! nearer, than any q₃ in a range allows is reached by no joints with q₃ in that range: no
//! inverse kinematics from any start can find them.

use std::f64::consts::{PI, TAU};

use nalgebra::{Isometry3, Vector3};

use super::chain::Chain;
use super::link::JointKind;

/// Axes closer than this are taken to meet (mm).
const MEET_MM: f64 = 1e-9;

/// The wrist centre's distance from the shoulder as a function of joint 3, for a chain with a
/// shoulder and a spherical wrist (see the module's documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct WristReach {
    /// S in the chain's base frame (mm).
    shoulder: Vector3<f64>,
    /// W in the TCP frame (mm): W = p + R·offset for a TCP pose (R, p).
    offset: Vector3<f64>,
    /// |W − S|² = k₀ + k₁·cos q₃ + k₂·sin q₃ (mm²).
    k: [f64; 3],
    /// What rounding can add to a squared distance computed here (mm²).
    rounding: f64,
}

impl WristReach {
    /// The reach of `chain`'s wrist at its nominal values (δ = 0); `None` unless the chain has
    /// six revolute joints, no compliance that moves it, axes 1 and 2 that meet and axes 4, 5
    /// and 6 that meet.
    pub fn new(chain: &Chain) -> Option<WristReach> {
        let kinds = chain.joint_kinds();
        if kinds.len() != 6 || kinds.iter().any(|k| *k != JointKind::Revolute) {
            return None;
        }
        if chain.compliance.joints.iter().any(|j| j.value != 0.0) {
            return None;
        }
        let q0 = [0.0; 6];
        let (pose, jacobian) = chain.joint_jacobian(&q0, &[]);
        let p = pose.translation.vector;
        // Joint i's axis line: a point on it and its direction (the Jacobian's linear column
        // is w × (p − o), so p + w × v lies on the axis).
        let axis = |i: usize| -> (Vector3<f64>, Vector3<f64>) {
            let w: Vector3<f64> = jacobian.fixed_view::<3, 1>(3, i).into();
            let v: Vector3<f64> = jacobian.fixed_view::<3, 1>(0, i).into();
            (p + w.cross(&v), w)
        };
        let shoulder = meeting_point(axis(0), axis(1))?;
        let wrist = meeting_point(axis(3), axis(4))?;
        let (o6, w6) = axis(5);
        if distance_to_line(wrist, o6, w6) > MEET_MM {
            return None;
        }
        let offset = pose.rotation.inverse() * (wrist - p);
        let mut reach = WristReach {
            shoulder,
            offset,
            k: [0.0; 3],
            rounding: 0.0,
        };
        let h =
            |q3: f64| reach.squared_distance(&chain.forward(&[0.0, 0.0, q3, 0.0, 0.0, 0.0], &[]));
        let (h0, h90, h180) = (h(0.0), h(0.5 * PI), h(PI));
        let k0 = 0.5 * (h0 + h180);
        reach.k = [k0, 0.5 * (h0 - h180), h90 - k0];
        let scale = k0.abs() + reach.amplitude();
        reach.rounding = 1e-9 * scale.max(1.0);
        // The geometry says the sinusoid is exact; rounding aside, check it at other joints.
        for q in [
            [0.3f64, -0.4, 1.1, 0.7, -0.9, 2.0],
            [-2.0, 1.2, -0.6, -1.5, 0.4, -0.3],
        ] {
            let expected = reach.k[0] + reach.k[1] * q[2].cos() + reach.k[2] * q[2].sin();
            let actual = reach.squared_distance(&chain.forward(&q, &[]));
            if (actual - expected).abs() > 0.01 * reach.rounding {
                return None;
            }
        }
        Some(reach)
    }

    fn amplitude(&self) -> f64 {
        self.k[1].hypot(self.k[2])
    }

    /// |W − S|² (mm²) for the TCP at `pose`.
    fn squared_distance(&self, pose: &Isometry3<f64>) -> f64 {
        let wrist = pose.translation.vector + pose.rotation * self.offset;
        (wrist - self.shoulder).norm_squared()
    }

    /// The smallest and largest |W − S|² (mm²) over q₃ in [lo, hi] (rad).
    fn squared_range(&self, (lo, hi): (f64, f64)) -> (f64, f64) {
        let [k0, k1, k2] = self.k;
        let at = |t: f64| k0 + k1 * t.cos() + k2 * t.sin();
        let (a, b) = (at(lo), at(hi));
        let (mut min, mut max) = (a.min(b), a.max(b));
        let amplitude = self.amplitude();
        // k₀ + A·cos(t − φ): largest at φ + 2πn, smallest at φ + π + 2πn. The range is
        // widened a little so that rounding never drops an extremum just inside it.
        let phi = k2.atan2(k1);
        let inside = |c: f64| {
            let (lo, hi) = (lo - 1e-9, hi + 1e-9);
            c + ((lo - c) / TAU).ceil() * TAU <= hi
        };
        if inside(phi) {
            max = k0 + amplitude;
        }
        if inside(phi + PI) {
            min = k0 - amplitude;
        }
        (min, max)
    }

    /// Whether joints with q₃ in `q3` (rad) can bring the TCP within `tolerance_mm` and
    /// `tolerance_rad` of `target`: an error only when the wrist centre the target asks for is
    /// out of the reach that range of q₃ gives, by more than the tolerances and rounding.
    ///
    /// A pose within the tolerances of the target (position error ≤ `tolerance_mm`, rotation
    /// angle θ ≤ `tolerance_rad`) puts its wrist centre within `tolerance_mm` + θ·|offset| of
    /// the target's, and that wrist centre is at a distance from S that some q₃ in range gives.
    pub fn check(
        &self,
        target: &Isometry3<f64>,
        q3: (f64, f64),
        tolerance_mm: f64,
        tolerance_rad: f64,
    ) -> Result<(), OutOfReach> {
        let slack = tolerance_mm + tolerance_rad * self.offset.norm() + 10.0 * MEET_MM;
        let d = self.squared_distance(target).sqrt();
        let (min, max) = self.squared_range(q3);
        let near = (d - slack).max(0.0);
        let far = d + slack;
        if near * near <= max + self.rounding && far * far >= min - self.rounding {
            return Ok(());
        }
        Err(OutOfReach {
            distance_mm: d,
            nearest_mm: min.max(0.0).sqrt(),
            farthest_mm: max.max(0.0).sqrt(),
        })
    }
}

/// A target whose wrist centre no joint 3 in range reaches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutOfReach {
    /// The target's wrist centre from the shoulder (mm).
    pub distance_mm: f64,
    /// The nearest and farthest the range of joint 3 puts the wrist centre (mm).
    pub nearest_mm: f64,
    /// See `nearest_mm` (mm).
    pub farthest_mm: f64,
}

impl std::fmt::Display for OutOfReach {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the wrist centre would be {:.1} mm from the shoulder; joint 3 within its limits \
             puts it {:.1}–{:.1} mm away",
            self.distance_mm, self.nearest_mm, self.farthest_mm
        )
    }
}

impl std::error::Error for OutOfReach {}

/// The point where two lines (point, unit direction) meet, within [`MEET_MM`]; `None` for
/// lines that are parallel or pass each other.
fn meeting_point(
    (o, w): (Vector3<f64>, Vector3<f64>),
    (p, u): (Vector3<f64>, Vector3<f64>),
) -> Option<Vector3<f64>> {
    let b = w.dot(&u);
    let denom = 1.0 - b * b;
    if denom < 1e-12 {
        return None;
    }
    let r = o - p;
    let t = (b * u.dot(&r) - w.dot(&r)) / denom;
    let s = (u.dot(&r) - b * w.dot(&r)) / denom;
    let (a, c) = (o + w * t, p + u * s);
    ((a - c).norm() <= MEET_MM).then(|| 0.5 * (a + c))
}

fn distance_to_line(x: Vector3<f64>, o: Vector3<f64>, w: Vector3<f64>) -> f64 {
    let r = x - o;
    (r - w * w.dot(&r)).norm()
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::kinematics::ik::{IkOptions, InverseKinematics};
    use crate::kinematics::tests::{irb2000, scara};

    /// The IRB2000's shoulder and wrist: |W − S| is the same at any joints with the same q₃,
    /// the sinusoid's value.
    #[test]
    fn the_irb2000s_wrist_distance_depends_on_joint_3_alone() {
        let chain = irb2000();
        let reach = WristReach::new(&chain).expect("a shoulder and a spherical wrist");
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..200 {
            let q: Vec<f64> = (0..6).map(|_| rng.random_range(-3.0..3.0)).collect();
            let h = reach.squared_distance(&chain.forward(&q, &[]));
            let model = reach.k[0] + reach.k[1] * q[2].cos() + reach.k[2] * q[2].sin();
            assert!((h - model).abs() < 1e-6, "{h} vs {model}");
            let (min, max) = reach.squared_range((q[2] - 0.1, q[2] + 0.1));
            assert!(min <= h + 1e-6 && h <= max + 1e-6);
        }
        // The range over all of q₃ is the sinusoid's.
        let (min, max) = reach.squared_range((-PI, PI));
        assert!((max - min - 2.0 * reach.amplitude()).abs() < 1e-6);
    }

    /// A target is refused only when no q₃ in range reaches it, and every target refused is
    /// one the inverse kinematics (a solver from many starts, joint 3 held to the range)
    /// fails on; targets admitted include reachable ones.
    #[test]
    fn a_refused_target_is_one_no_start_reaches() {
        let chain = irb2000();
        let reach = WristReach::new(&chain).unwrap();
        let options = IkOptions::default();
        let q3 = chain.joint_limits()[2];
        let mut ik = InverseKinematics::new(&chain, &[], &options);
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let (mut refused, mut admitted) = (0, 0);
        for _ in 0..60 {
            // Joints with q₃ beyond its limits by up to 40°, or inside them.
            let mut q: Vec<f64> = (0..6).map(|_| rng.random_range(-1.5..1.5)).collect();
            q[2] = rng.random_range(q3.0 - 0.7..q3.1 + 0.7);
            let target = chain.forward(&q, &[]);
            let inside = q[2] >= q3.0 && q[2] <= q3.1;
            let ok = reach
                .check(&target, q3, options.tolerance_mm, options.tolerance_rad)
                .is_ok();
            if inside {
                assert!(ok, "a reachable target refused: {q:?}");
                admitted += 1;
                continue;
            }
            if ok {
                continue;
            }
            refused += 1;
            for _ in 0..30 {
                let seed: Vec<f64> = (0..6).map(|_| rng.random_range(-3.0..3.0)).collect();
                assert!(
                    ik.solve(&target, &seed).is_err(),
                    "reached {q:?} from {seed:?}"
                );
            }
        }
        assert!(
            refused > 5 && admitted > 5,
            "{refused} refused, {admitted} admitted"
        );
    }

    #[test]
    fn only_a_shoulder_and_spherical_wrist_have_a_reach() {
        assert!(WristReach::new(&scara()).is_none());
        // Axis 6 1 mm off the crossing of axes 4 and 5: no spherical wrist.
        let mut chain = irb2000();
        chain.links[6].steps[2].value = 1.0;
        assert!(WristReach::new(&chain).is_none());
        // Axis 2 150 mm off axis 1: no shoulder point.
        let mut chain = irb2000();
        chain.links[2].steps[2].value = 150.0;
        assert!(WristReach::new(&chain).is_none());
    }
}
