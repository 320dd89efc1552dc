//! Candidate poses: orientations drawn within a cone about the nominal one, solved by
//! multi-start IK and kept only when feasible (`super::feasibility`).

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use robcal_sdk::kinematics::Chain;

use super::feasibility::Feasibility;

/// The orientations a plan may use: a cone of tool-axis tilts about a nominal orientation and
/// a range of turns about the tool axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientationRange {
    /// The cone's axis (TCP orientation in the base frame).
    pub nominal: UnitQuaternion<f64>,
    /// The tool axis in the TCP frame (unit).
    pub tool_axis: Unit<Vector3<f64>>,
    /// Largest tilt of the tool axis (rad).
    pub cone: f64,
    /// Largest turn about the tool axis, either way (rad).
    pub turn: f64,
}

impl OrientationRange {
    /// Whether the range holds only the nominal orientation.
    pub fn is_fixed(&self) -> bool {
        self.cone <= 0.0 && self.turn <= 0.0
    }

    /// A random orientation in the range: tilt directions uniform, tilts uniform over the
    /// cone's spherical cap, turns uniform.
    pub fn draw(&self, rng: &mut ChaCha8Rng) -> UnitQuaternion<f64> {
        if self.is_fixed() {
            return self.nominal;
        }
        let a = self.tool_axis.into_inner();
        // Two unit vectors perpendicular to the tool axis.
        let helper = if a.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let e1 = a.cross(&helper).normalize();
        let e2 = a.cross(&e1);
        let phi = rng.random_range(0.0..std::f64::consts::TAU);
        let cos_tilt = rng.random_range(self.cone.cos()..=1.0);
        let tilt = cos_tilt.clamp(-1.0, 1.0).acos();
        let tilt_axis = Unit::new_normalize(e1 * phi.cos() + e2 * phi.sin());
        let turn = if self.turn > 0.0 {
            rng.random_range(-self.turn..=self.turn)
        } else {
            0.0
        };
        self.nominal
            * UnitQuaternion::from_axis_angle(&tilt_axis, tilt)
            * UnitQuaternion::from_axis_angle(&self.tool_axis, turn)
    }
}

/// The last joint's axis in the TCP frame at joints `q`: the tool axis of a wrist.
pub fn tool_axis(chain: &Chain, q: &[f64]) -> Unit<Vector3<f64>> {
    let (pose, j) = chain.joint_jacobian(q, &[]);
    let n = chain.joint_count();
    let w: Vector3<f64> = j.fixed_view::<3, 1>(3, n - 1).into();
    let local = pose.rotation.inverse() * w;
    Unit::try_new(local, 1e-9).unwrap_or(Vector3::z_axis())
}

/// One feasible candidate pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// TCP target in the nominal base frame (mm).
    pub target: Isometry3<f64>,
    /// Model joints (rad / mm).
    pub joints: Vec<f64>,
}

/// Why no orientation worked at a position: the last reason met.
#[derive(Debug, Clone, PartialEq)]
pub struct NoFeasiblePose {
    /// Orientations tried.
    pub tried: usize,
    /// The last failure, as text.
    pub reason: String,
}

/// The candidates at each of `positions` in turn ([`candidates_at`]), each position's IK
/// started from the first candidate of the one before (`start` at the first). An error names
/// the index of the first position with no feasible pose.
#[allow(clippy::too_many_arguments)]
pub fn candidates_along(
    ik: &mut super::PlanningIk,
    chain: &Chain,
    positions: &[Point3<f64>],
    range: &OrientationRange,
    feasibility: &Feasibility,
    count: usize,
    attempts: usize,
    start: &[f64],
    rng: &mut ChaCha8Rng,
) -> Result<Vec<Vec<Candidate>>, (usize, NoFeasiblePose)> {
    let mut seed = start.to_vec();
    let mut pool = Vec::with_capacity(positions.len());
    for (k, position) in positions.iter().enumerate() {
        let candidates = candidates_at(
            ik,
            chain,
            *position,
            range,
            feasibility,
            count,
            attempts,
            &seed,
            rng,
        )
        .map_err(|e| (k, e))?;
        seed.clone_from(&candidates[0].joints);
        pool.push(candidates);
    }
    Ok(pool)
}

/// Up to `count` feasible candidates at `position`: the nominal orientation first (when
/// feasible), then random ones from `range`, each solved by `ik` (a [`super::PlanningIk`] of
/// `chain`) from the previous solution, then `start`; at most `attempts` orientations are
/// tried. An error only when none is feasible.
#[allow(clippy::too_many_arguments)]
pub fn candidates_at(
    ik: &mut super::PlanningIk,
    chain: &Chain,
    position: Point3<f64>,
    range: &OrientationRange,
    feasibility: &Feasibility,
    count: usize,
    attempts: usize,
    start: &[f64],
    rng: &mut ChaCha8Rng,
) -> Result<Vec<Candidate>, NoFeasiblePose> {
    let mut out: Vec<Candidate> = Vec::with_capacity(count);
    let mut reason = String::new();
    let mut previous = start.to_vec();
    for k in 0..attempts.max(1) {
        if out.len() >= count {
            break;
        }
        let rotation = if k == 0 {
            range.nominal
        } else {
            range.draw(rng)
        };
        let target = Isometry3::from_parts(Translation3::from(position.coords), rotation);
        match ik.solve(&target, &previous, start) {
            Ok(q) => match feasibility.check(chain, &q) {
                Ok(()) => {
                    previous = q.clone();
                    out.push(Candidate { target, joints: q });
                }
                Err(e) => reason = e.to_string(),
            },
            Err(e) => reason = e.to_string(),
        }
        if range.is_fixed() && k == 0 {
            break;
        }
    }
    if out.is_empty() {
        return Err(NoFeasiblePose {
            tried: if range.is_fixed() { 1 } else { attempts.max(1) },
            reason,
        });
    }
    Ok(out)
}
