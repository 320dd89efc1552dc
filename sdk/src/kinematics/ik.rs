//! Inverse kinematics for any chain: damped least squares on the full pose or the position.

use std::fmt;

use nalgebra::{DMatrix, DVector, Isometry3, Vector3};

use super::chain::Chain;

/// Settings of [`inverse_kinematics`].
#[derive(Debug, Clone, PartialEq)]
pub struct IkOptions {
    /// Maximum number of damped least-squares iterations.
    pub max_iterations: usize,
    /// Position tolerance (mm).
    pub tolerance_mm: f64,
    /// Orientation tolerance (rad); ignored when `position_only`.
    pub tolerance_rad: f64,
    /// Initial damping λ (mm); adapted during the iteration, Levenberg–Marquardt style.
    pub damping: f64,
    /// Match the TCP position only, leaving the orientation free.
    pub position_only: bool,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            max_iterations: 200,
            tolerance_mm: 1e-7,
            tolerance_rad: 1e-10,
            damping: 1.0,
            position_only: false,
        }
    }
}

/// Why the inverse kinematics failed.
#[derive(Debug, Clone, PartialEq)]
pub enum IkError {
    /// The iteration settled at a pose that is not the target, with every joint inside its
    /// limits: the target is out of reach (or only reachable from another seed).
    Unreachable {
        /// Remaining position error (mm).
        position_error: f64,
        /// Remaining orientation error (rad).
        orientation_error: f64,
    },
    /// The target would need a joint beyond its limit.
    JointLimit {
        /// Index of the joint held at its limit.
        joint: usize,
        /// The limit it is held at (rad or mm).
        limit: f64,
        /// Remaining position error (mm).
        position_error: f64,
    },
    /// The iteration limit was reached while the error was still falling.
    NoConvergence {
        /// Iterations done.
        iterations: usize,
        /// Remaining position error (mm).
        position_error: f64,
        /// Remaining orientation error (rad).
        orientation_error: f64,
    },
}

impl fmt::Display for IkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IkError::Unreachable {
                position_error,
                orientation_error,
            } => write!(
                f,
                "target unreachable: the closest pose found is {position_error:.3} mm and \
                 {:.4}° away",
                orientation_error.to_degrees()
            ),
            IkError::JointLimit {
                joint,
                limit,
                position_error,
            } => write!(
                f,
                "target needs joint {} beyond its limit {limit:.4} (rad or mm); closest pose \
                 within limits is {position_error:.3} mm away",
                joint + 1
            ),
            IkError::NoConvergence {
                iterations,
                position_error,
                orientation_error,
            } => write!(
                f,
                "inverse kinematics did not converge in {iterations} iterations \
                 ({position_error:.3e} mm, {orientation_error:.3e} rad left)"
            ),
        }
    }
}

impl std::error::Error for IkError {}

/// Orientation error is weighed as a length of this many mm per rad, so that position and
/// orientation rows have comparable size in the damped solve.
const ROTATION_WEIGHT_MM: f64 = 500.0;

/// Joints (rad/mm) that bring the TCP of `chain` (with error parameters `delta`, empty = zero)
/// to `target`, by damped least squares from `seed`, within the joint limits.
pub fn inverse_kinematics(
    chain: &Chain,
    target: &Isometry3<f64>,
    seed: &[f64],
    delta: &[f64],
    options: &IkOptions,
) -> Result<Vec<f64>, IkError> {
    let limits = chain.joint_limits();
    let n = limits.len();
    let rows = if options.position_only { 3 } else { 6 };
    let clamp = |q: &mut [f64]| {
        for (v, &(lo, hi)) in q.iter_mut().zip(&limits) {
            *v = v.clamp(lo, hi);
        }
    };
    let residual = |q: &[f64]| -> (DVector<f64>, f64, f64) {
        let pose = chain.forward(q, delta);
        let dp: Vector3<f64> = target.translation.vector - pose.translation.vector;
        let dw: Vector3<f64> = (target.rotation * pose.rotation.inverse()).scaled_axis();
        let mut e = DVector::zeros(rows);
        e.fixed_rows_mut::<3>(0).copy_from(&dp);
        if rows == 6 {
            e.fixed_rows_mut::<3>(3)
                .copy_from(&(dw * ROTATION_WEIGHT_MM));
        }
        (e, dp.norm(), dw.norm())
    };
    let converged = |ep: f64, ew: f64| {
        ep <= options.tolerance_mm && (options.position_only || ew <= options.tolerance_rad)
    };

    let mut q = seed.to_vec();
    assert_eq!(q.len(), n, "seed has {} joints, the chain {n}", q.len());
    clamp(&mut q);
    let (mut e, mut ep, mut ew) = residual(&q);
    let mut cost = e.norm_squared();
    let mut lambda = options.damping.max(1e-9);
    let mut stalled = 0usize;
    let mut checkpoint = cost;
    for iteration in 1..=options.max_iterations {
        if converged(ep, ew) {
            return Ok(q);
        }
        let (_, jac) = chain.joint_jacobian(&q, delta);
        let mut j = DMatrix::zeros(rows, n);
        j.copy_from(&jac.rows(0, rows));
        if rows == 6 {
            let mut w = j.rows_mut(3, 3);
            w *= ROTATION_WEIGHT_MM;
        }
        // dq = Jᵀ (J Jᵀ + λ² I)⁻¹ e: well defined at singularities and for redundant chains.
        let mut jjt = &j * j.transpose();
        for i in 0..rows {
            jjt[(i, i)] += lambda * lambda;
        }
        let Some(y) = jjt.cholesky().map(|c| c.solve(&e)) else {
            lambda *= 10.0;
            continue;
        };
        let dq = j.transpose() * y;
        let mut trial: Vec<f64> = q.iter().zip(dq.iter()).map(|(a, b)| a + b).collect();
        clamp(&mut trial);
        let (te, tep, tew) = residual(&trial);
        let tcost = te.norm_squared();
        if tcost < cost {
            let gain = (cost - tcost) / cost.max(f64::MIN_POSITIVE);
            q = trial;
            (e, ep, ew, cost) = (te, tep, tew, tcost);
            lambda = (lambda * 0.3).max(1e-9);
            // Tiny relative gains over many iterations: settled short of the target.
            stalled = if gain < 1e-6 { stalled + 1 } else { 0 };
        } else {
            lambda *= 4.0;
            stalled += 1;
        }
        // Progress over a window of iterations: damped steps towards a target out of reach
        // keep gaining a little for a long time, which is no reason to carry on.
        let window_stalled = iteration % 20 == 0 && {
            let little = checkpoint - cost < 1e-3 * checkpoint;
            checkpoint = cost;
            little
        };
        if stalled >= 20 || window_stalled || lambda > 1e9 {
            return Err(settled_error(&q, &limits, ep, ew));
        }
    }
    if converged(ep, ew) {
        return Ok(q);
    }
    Err(IkError::NoConvergence {
        iterations: options.max_iterations,
        position_error: ep,
        orientation_error: ew,
    })
}

/// The error for an iteration that stopped improving short of the target.
fn settled_error(q: &[f64], limits: &[(f64, f64)], ep: f64, ew: f64) -> IkError {
    for (i, (&v, &(lo, hi))) in q.iter().zip(limits).enumerate() {
        let tol = 1e-9 * (hi - lo).abs().max(1.0);
        if (v - lo).abs() <= tol || (v - hi).abs() <= tol {
            return IkError::JointLimit {
                joint: i,
                limit: if (v - lo).abs() <= tol { lo } else { hi },
                position_error: ep,
            };
        }
    }
    IkError::Unreachable {
        position_error: ep,
        orientation_error: ew,
    }
}
