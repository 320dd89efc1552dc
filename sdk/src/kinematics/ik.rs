//! Inverse kinematics for any chain: damped least squares on the full pose or the position.

use std::fmt;
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::{DVector, Isometry3, Matrix6xX, Vector3, Vector6};

use super::chain::Chain;
use super::link::JointKind;
use super::prepared::PreparedChain;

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
///
/// Prepares an [`InverseKinematics`] for the one solve; a loop over many targets of one chain
/// keeps one and calls [`InverseKinematics::solve_into`], which allocates nothing.
pub fn inverse_kinematics(
    chain: &Chain,
    target: &Isometry3<f64>,
    seed: &[f64],
    delta: &[f64],
    options: &IkOptions,
) -> Result<Vec<f64>, IkError> {
    InverseKinematics::new(chain, delta, options).solve(target, seed)
}

/// Damped least-squares inverse kinematics of one chain, prepared once and solved for many
/// targets with no allocation per solve: the chain with δ folded in, its joint limits, and the
/// Jacobian and step buffers.
#[derive(Debug, Clone)]
pub struct InverseKinematics {
    /// The chain with δ folded into its nominal values and its joint steps (only) marked
    /// identify, so that its parameter Jacobian is the joint Jacobian of the original chain,
    /// computed into a reused buffer; prepared, as δ is fixed for every solve.
    joints: PreparedChain,
    limits: Vec<(f64, f64)>,
    /// The joints' kinds, for the multi-start's branch-aware starts.
    kinds: Vec<JointKind>,
    options: IkOptions,
    /// Weighted Jacobian at the current joints, and at the trial joints.
    jacobian: Matrix6xX<f64>,
    trial_jacobian: Matrix6xX<f64>,
    step: DVector<f64>,
    trial: Vec<f64>,
    /// The joints the last solve ended at and the TCP pose there, at which `jacobian` was
    /// taken: a solve started from them (a warm start from the previous solution) needs no
    /// walk down the chain before its first step.
    last: Vec<f64>,
    last_pose: Option<Isometry3<f64>>,
    /// A second solver for the multi-start's other thread, made at its first use.
    twin: Option<Box<InverseKinematics>>,
}

impl InverseKinematics {
    /// The solver of `chain` with error parameters `delta` (empty = zero).
    ///
    /// # Panics
    /// When `delta` is neither empty nor one value per error parameter.
    pub fn new(chain: &Chain, delta: &[f64], options: &IkOptions) -> InverseKinematics {
        let mut joints = chain.with_delta(delta);
        for link in &mut joints.links {
            let joint_step = link.joint.as_ref().map(|j| j.step);
            for (i, step) in link.steps.iter_mut().enumerate() {
                step.identify = joint_step == Some(i);
            }
        }
        // The compliances are folded in too: no Jacobian columns of their own.
        for jc in &mut joints.compliance.joints {
            jc.identify = false;
        }
        let joints = joints.prepare(&[]);
        let limits = chain.joint_limits();
        let n = limits.len();
        InverseKinematics {
            joints,
            limits,
            kinds: chain.joint_kinds(),
            options: options.clone(),
            jacobian: Matrix6xX::zeros(n),
            trial_jacobian: Matrix6xX::zeros(n),
            step: DVector::zeros(n),
            trial: vec![0.0; n],
            last: vec![0.0; n],
            last_pose: None,
            twin: None,
        }
    }

    /// Number of joints.
    pub fn joint_count(&self) -> usize {
        self.limits.len()
    }

    /// The settings in use.
    pub fn options(&self) -> &IkOptions {
        &self.options
    }

    /// TCP pose (mm) of the chain (with its δ) at joints `q` (rad / mm).
    pub fn forward(&self, q: &[f64]) -> Isometry3<f64> {
        self.joints.forward(q)
    }

    /// Joints reaching `target` from `seed`, as [`inverse_kinematics`].
    pub fn solve(&mut self, target: &Isometry3<f64>, seed: &[f64]) -> Result<Vec<f64>, IkError> {
        let mut q = vec![0.0; self.joint_count()];
        self.solve_into(target, seed, &mut q).map(|()| q)
    }

    /// Joints reaching `target` from `seed`, written to `q` (on an error, the closest joints
    /// found). Allocates nothing.
    ///
    /// # Panics
    /// When `seed` or `q` do not have one value per joint.
    pub fn solve_into(
        &mut self,
        target: &Isometry3<f64>,
        seed: &[f64],
        q: &mut [f64],
    ) -> Result<(), IkError> {
        let result = self.iterate(target, seed, q);
        self.last.copy_from_slice(q);
        result
    }

    fn iterate(
        &mut self,
        target: &Isometry3<f64>,
        seed: &[f64],
        q: &mut [f64],
    ) -> Result<(), IkError> {
        let n = self.joint_count();
        assert_eq!(
            seed.len(),
            n,
            "seed has {} joints, the chain {n}",
            seed.len()
        );
        assert_eq!(
            q.len(),
            n,
            "joint buffer has {} values, the chain {n}",
            q.len()
        );
        let options = &self.options;
        let converged = |ep: f64, ew: f64| {
            ep <= options.tolerance_mm && (options.position_only || ew <= options.tolerance_rad)
        };

        q.copy_from_slice(seed);
        clamp(q, &self.limits);
        let start = match self.last_pose {
            Some(pose) if self.last == q => pose,
            _ => walk(&self.joints, q, options.position_only, &mut self.jacobian),
        };
        self.last_pose = Some(start);
        let (mut e, mut ep, mut ew) = residual(target, &start, options.position_only);
        let mut cost = e.norm_squared();
        let mut lambda = options.damping.max(1e-9);
        let mut stalled = 0usize;
        let mut checkpoint = cost;
        for iteration in 1..=options.max_iterations {
            if converged(ep, ew) {
                return Ok(());
            }
            // dq = Jᵀ (J Jᵀ + λ² I)⁻¹ e: well defined at singularities and for redundant
            // chains. Position-only rows 3..6 of J and e are zero, which leaves the position
            // block of the solve as it would be alone.
            if !damped_step(&self.jacobian, lambda, &e, &mut self.step) {
                lambda *= 10.0;
                continue;
            }
            for ((t, a), b) in self.trial.iter_mut().zip(q.iter()).zip(self.step.iter()) {
                *t = a + b;
            }
            clamp(&mut self.trial, &self.limits);
            let pose = walk(
                &self.joints,
                &self.trial,
                options.position_only,
                &mut self.trial_jacobian,
            );
            let (te, tep, tew) = residual(target, &pose, options.position_only);
            let tcost = te.norm_squared();
            if tcost < cost {
                let gain = (cost - tcost) / cost.max(f64::MIN_POSITIVE);
                q.copy_from_slice(&self.trial);
                std::mem::swap(&mut self.jacobian, &mut self.trial_jacobian);
                self.last_pose = Some(pose);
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
                return Err(settled_error(q, &self.limits, ep, ew));
            }
        }
        if converged(ep, ew) {
            return Ok(());
        }
        Err(IkError::NoConvergence {
            iterations: options.max_iterations,
            position_error: ep,
            orientation_error: ew,
        })
    }
}

/// The damped least-squares step dq = Jᵀ (J Jᵀ + λ² I)⁻¹ e into `dq`; false when the Cholesky
/// factorisation of J Jᵀ + λ² I fails.
///
/// On the Jacobian's column-major slice, with the operations of nalgebra's row dot products,
/// `Cholesky::new(..).solve(..)` and `tr_mul_to` in their order (so the same bits), but
/// without their generic views: most of an iteration's arithmetic outside the chain walk.
fn damped_step(j: &Matrix6xX<f64>, lambda: f64, e: &Vector6<f64>, dq: &mut DVector<f64>) -> bool {
    let columns = || {
        j.as_slice()
            .chunks_exact(6)
            .map(|c| <&[f64; 6]>::try_from(c).expect("6 rows"))
    };
    // The lower triangle of J Jᵀ + λ² I, row by row: l[r][c] for c ≤ r. Each entry sums its
    // products column by column, as a row dot product does; column by column outside, so
    // that the 21 sums of one column are independent.
    let mut l = [[0.0f64; 6]; 6];
    for column in columns() {
        for r in 0..6 {
            for c in 0..=r {
                l[r][c] += column[r] * column[c];
            }
        }
    }
    for (r, row) in l.iter_mut().enumerate() {
        row[r] += lambda * lambda;
    }
    // Cholesky, column by column (nalgebra's `new_internal`).
    for c in 0..6 {
        for k in 0..c {
            let factor = -l[c][k];
            for row in l.iter_mut().skip(c) {
                row[c] += factor * row[k];
            }
        }
        let diag = l[c][c];
        let Some(denom) = (diag > 0.0).then(|| diag.sqrt()) else {
            return false;
        };
        l[c][c] = denom;
        for row in l.iter_mut().skip(c + 1) {
            row[c] /= denom;
        }
    }
    // L y = e forward, then Lᵀ x = y backward.
    let mut y: [f64; 6] = (*e).into();
    for i in 0..6 {
        let coeff = y[i] / l[i][i];
        y[i] = coeff;
        for r in i + 1..6 {
            y[r] += -coeff * l[r][i];
        }
    }
    for i in (0..6).rev() {
        let mut dot = 0.0;
        for r in i + 1..6 {
            dot += l[r][i] * y[r];
        }
        y[i] = (y[i] - dot) / l[i][i];
    }
    for (d, column) in dq.iter_mut().zip(columns()) {
        let mut dot = 0.0;
        for (a, b) in column.iter().zip(&y) {
            dot += a * b;
        }
        *d = dot;
    }
    true
}

fn clamp(q: &mut [f64], limits: &[(f64, f64)]) {
    for (v, &(lo, hi)) in q.iter_mut().zip(limits) {
        *v = v.clamp(lo, hi);
    }
}

/// The TCP pose at `q`, and the weighted joint Jacobian there into `jacobian` (`joints`'
/// parameter Jacobian, see [`InverseKinematics`]; rotation rows × [`ROTATION_WEIGHT_MM`], or
/// zero for `position_only`).
fn walk(
    joints: &PreparedChain,
    q: &[f64],
    position_only: bool,
    jacobian: &mut Matrix6xX<f64>,
) -> Isometry3<f64> {
    let pose = joints.parameter_jacobian_into(q, jacobian);
    let mut rotation_rows = jacobian.fixed_rows_mut::<3>(3);
    if position_only {
        rotation_rows.fill(0.0);
    } else {
        rotation_rows *= ROTATION_WEIGHT_MM;
    }
    pose
}

/// The weighted residual [dp; w·dφ] of `pose` against `target`, and its position (mm) and
/// orientation (rad) sizes.
fn residual(
    target: &Isometry3<f64>,
    pose: &Isometry3<f64>,
    position_only: bool,
) -> (Vector6<f64>, f64, f64) {
    let dp: Vector3<f64> = target.translation.vector - pose.translation.vector;
    let dw: Vector3<f64> = (target.rotation * pose.rotation.inverse()).scaled_axis();
    let mut e = Vector6::zeros();
    e.fixed_rows_mut::<3>(0).copy_from(&dp);
    if !position_only {
        e.fixed_rows_mut::<3>(3)
            .copy_from(&(dw * ROTATION_WEIGHT_MM));
    }
    (e, dp.norm(), dw.norm())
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

/// Settings of [`inverse_kinematics_nearest`].
#[derive(Debug, Clone, PartialEq)]
pub struct MultiStartOptions {
    /// Settings of every single solve; its `max_iterations` bounds each start.
    pub ik: IkOptions,
    /// Starts tried after the previous joints and their wrist flip, spread over joint 1's
    /// reach, each with the elbow up and down (0 = only the previous joints and the flip).
    pub extra_starts: usize,
    /// A solution from the previous joints that moves a joint further than this (rad / mm)
    /// is compared with the other starts' solutions; a nearer one wins.
    pub jump: f64,
}

impl Default for MultiStartOptions {
    fn default() -> Self {
        MultiStartOptions {
            ik: IkOptions {
                max_iterations: 100,
                ..IkOptions::default()
            },
            extra_starts: 4,
            jump: 0.5,
        }
    }
}

/// Joints reaching `target` nearest to `previous` (largest joint difference, rad / mm): IK
/// from `previous` first; when that fails or jumps further than the options' `jump`, from the branch-aware starts of [`ik_starts`]
/// (wrist flipped, elbow up and down, joint 1 turned towards the target), each bounded by the
/// options' iteration count, and the solution nearest `previous` wins. The error is that of
/// the start that came closest.
pub fn inverse_kinematics_nearest(
    chain: &Chain,
    target: &Isometry3<f64>,
    previous: &[f64],
    delta: &[f64],
    options: &MultiStartOptions,
) -> Result<Vec<f64>, IkError> {
    InverseKinematics::new(chain, delta, &options.ik).solve_nearest(
        target,
        previous,
        options.extra_starts,
        options.jump,
    )
}

impl InverseKinematics {
    /// Joints reaching `target` nearest to `previous`, as [`inverse_kinematics_nearest`] with
    /// `extra_starts` and `jump` of its [`MultiStartOptions`]: a loop over many targets of one
    /// chain keeps one solver (prepared once, warm from the last solve).
    pub fn solve_nearest(
        &mut self,
        target: &Isometry3<f64>,
        previous: &[f64],
        extra_starts: usize,
        jump: f64,
    ) -> Result<Vec<f64>, IkError> {
        let threads = crate::solver::normal::cores().min(2);
        self.solve_nearest_on(target, previous, extra_starts, jump, threads)
    }

    /// [`InverseKinematics::solve_nearest`] with the other starts solved on up to `threads`
    /// threads (each solve is a function of its target and start alone, and the results are
    /// weighed in the starts' order: the outcome is the single thread's).
    fn solve_nearest_on(
        &mut self,
        target: &Isometry3<f64>,
        previous: &[f64],
        extra_starts: usize,
        jump: f64,
        threads: usize,
    ) -> Result<Vec<f64>, IkError> {
        let (mut best, mut best_error) = match self.solve(target, previous) {
            Ok(q) => {
                let d = joint_distance(&q, previous);
                if d <= jump {
                    return Ok(q);
                }
                (Some((d, q)), None)
            }
            Err(e) => (None, Some(e)),
        };
        let starts = starts(&self.limits, &self.kinds, target, previous, extra_starts);
        for solved in self.solve_all(target, &starts, threads) {
            match solved {
                Ok(q) => {
                    let d = joint_distance(&q, previous);
                    if best.as_ref().is_none_or(|(bd, _)| d < *bd) {
                        best = Some((d, q));
                    }
                }
                Err(e) => {
                    if best_error
                        .as_ref()
                        .is_none_or(|b| remaining(&e) < remaining(b))
                    {
                        best_error = Some(e);
                    }
                }
            }
        }
        match (best, best_error) {
            (Some((_, q)), _) => Ok(q),
            (None, Some(e)) => Err(e),
            (None, None) => unreachable!("a failed first solve leaves its error"),
        }
    }

    /// The solve of `target` from every one of `starts`, in their order; with two threads, the
    /// second on a twin of this solver (kept for the next call), the starts taken in turn.
    fn solve_all(
        &mut self,
        target: &Isometry3<f64>,
        starts: &[Vec<f64>],
        threads: usize,
    ) -> Vec<Result<Vec<f64>, IkError>> {
        if threads < 2 || starts.len() < 2 {
            return starts.iter().map(|s| self.solve(target, s)).collect();
        }
        let mut twin = self.twin.take().unwrap_or_else(|| {
            Box::new(InverseKinematics {
                twin: None,
                ..self.clone()
            })
        });
        let next = AtomicUsize::new(0);
        let work = |ik: &mut InverseKinematics| {
            let mut done = Vec::new();
            loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(start) = starts.get(k) else {
                    break done;
                };
                done.push((k, ik.solve(target, start)));
            }
        };
        let mut solved = std::thread::scope(|scope| {
            let other = scope.spawn(|| work(&mut twin));
            let mut solved = work(self);
            solved.extend(
                other
                    .join()
                    .unwrap_or_else(|p| std::panic::resume_unwind(p)),
            );
            solved
        });
        self.twin = Some(twin);
        solved.sort_by_key(|(k, _)| *k);
        solved.into_iter().map(|(_, r)| r).collect()
    }
}

/// Largest absolute joint difference (rad / mm).
pub fn joint_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn remaining(e: &IkError) -> f64 {
    match e {
        IkError::Unreachable {
            position_error,
            orientation_error,
        }
        | IkError::NoConvergence {
            position_error,
            orientation_error,
            ..
        } => position_error + orientation_error * ROTATION_WEIGHT_MM,
        IkError::JointLimit { position_error, .. } => *position_error,
    }
}

/// Starts for a multi-start IK, in the order tried: the wrist flip of `previous` (a 6R arm's
/// spherical wrist reaches the same pose with q4 + π, −q5, q6 + π), then `extra` values of
/// joint 1 (towards the target and spread over its range) each with the elbow up and down
/// (joint 3 at a quarter and three quarters of its range, joint 2 mid-range), with the
/// wrist of `previous` and its flip. Every start lies inside the joint limits.
pub fn ik_starts(
    chain: &Chain,
    target: &Isometry3<f64>,
    previous: &[f64],
    extra: usize,
) -> Vec<Vec<f64>> {
    starts(
        &chain.joint_limits(),
        &chain.joint_kinds(),
        target,
        previous,
        extra,
    )
}

/// [`ik_starts`] of a chain with joint `limits` and `kinds`.
fn starts(
    limits: &[(f64, f64)],
    kinds: &[JointKind],
    target: &Isometry3<f64>,
    previous: &[f64],
    extra: usize,
) -> Vec<Vec<f64>> {
    use std::f64::consts::PI;
    let n = limits.len();
    let clamp = |mut q: Vec<f64>| -> Vec<f64> {
        for (v, &(lo, hi)) in q.iter_mut().zip(limits) {
            *v = v.clamp(lo, hi);
        }
        q
    };
    // An angle moved by ±π, whichever stays inside the limits (or nearer to them).
    let turn = |v: f64, (lo, hi): (f64, f64)| -> f64 {
        if v + PI <= hi {
            v + PI
        } else if v - PI >= lo {
            v - PI
        } else {
            v
        }
    };
    let revolute = |i: usize| matches!(kinds.get(i), Some(JointKind::Revolute));
    let six_r = n >= 6 && (0..6).all(revolute);
    let flip = |q: &[f64]| -> Option<Vec<f64>> {
        six_r.then(|| {
            let mut f = q.to_vec();
            f[3] = turn(q[3], limits[3]);
            f[4] = -q[4];
            f[5] = turn(q[5], limits[5]);
            clamp(f)
        })
    };
    let mut starts = Vec::new();
    starts.extend(flip(previous));
    if n >= 3 && (0..3).all(revolute) && extra > 0 {
        let p = target.translation.vector;
        let (lo1, hi1) = limits[0];
        let toward = p.y.atan2(p.x);
        let mut q1s = vec![toward, turn(toward, limits[0])];
        for k in 0..extra.saturating_sub(2) {
            q1s.push(lo1 + (hi1 - lo1) * (k as f64 + 0.5) / (extra - 2) as f64);
        }
        q1s.truncate(extra);
        let mid = |(lo, hi): (f64, f64)| 0.5 * (lo + hi);
        for q1 in q1s {
            for elbow in [0.25, 0.75] {
                let mut q = previous.to_vec();
                q[0] = q1;
                q[1] = mid(limits[1]);
                q[2] = limits[2].0 + elbow * (limits[2].1 - limits[2].0);
                let q = clamp(q);
                starts.extend(flip(&q));
                starts.push(q);
            }
        }
    }
    starts
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::*;
    use crate::kinematics::compliance::{Compliance, JointCompliance, Mass};
    use crate::kinematics::tests::irb2000;

    /// The damped step is the one nalgebra's generic operations gave, bit for bit: J Jᵀ from
    /// row dot products, `Cholesky::new(..).solve(..)`, `tr_mul_to`; including the λ at which
    /// the factorisation fails (a rank-deficient J and λ = 0) and chains of 4 and 7 joints.
    #[test]
    fn damped_step_is_nalgebras_bit_for_bit() {
        use nalgebra::{Cholesky, Matrix6};
        use rand::{Rng, SeedableRng};
        use rand_chacha::ChaCha8Rng;
        let reference = |j: &Matrix6xX<f64>, lambda: f64, e: &Vector6<f64>| {
            let mut jjt = Matrix6::from_fn(|r, c| j.row(r).dot(&j.row(c)));
            for i in 0..6 {
                jjt[(i, i)] += lambda * lambda;
            }
            let y = Cholesky::new(jjt).map(|c| c.solve(e))?;
            let mut dq = DVector::zeros(j.ncols());
            j.tr_mul_to(&y, &mut dq);
            Some(dq)
        };
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut compared, mut failed) = (0, 0);
        for round in 0..3000 {
            let n = [6, 6, 4, 7][round % 4];
            let mut j = Matrix6xX::from_fn(n, |_, _| rng.random_range(-800.0..800.0));
            if round % 5 == 0 {
                // Two equal columns and no damping: J Jᵀ is singular for n ≤ 6.
                let c = j.column(0).into_owned();
                j.set_column(1, &c);
            }
            let lambda = match round % 5 {
                0 => 0.0,
                1 => 1e-9,
                _ => 10f64.powf(rng.random_range(-4.0..3.0)),
            };
            let e = Vector6::from_fn(|_, _| rng.random_range(-50.0..50.0));
            let mut dq = DVector::zeros(n);
            let ok = damped_step(&j, lambda, &e, &mut dq);
            match reference(&j, lambda, &e) {
                Some(expected) => {
                    assert!(ok, "round {round}: the reference factorised");
                    assert_eq!(dq, expected, "round {round}");
                    compared += 1;
                }
                None => {
                    assert!(!ok, "round {round}: the reference failed");
                    failed += 1;
                }
            }
        }
        assert!(
            compared > 2000 && failed > 50,
            "{compared} compared, {failed} failed"
        );
    }

    /// The multi-start on two threads finds what it finds on one, solution and error alike,
    /// over targets at the planner's tilts, many out of reach or beyond a joint limit.
    #[test]
    fn two_threads_find_what_one_finds() {
        use rand::{Rng, SeedableRng};
        use rand_chacha::ChaCha8Rng;
        let chain = irb2000();
        let options = MultiStartOptions::default();
        let mut one = InverseKinematics::new(&chain, &[], &options.ik);
        let mut two = InverseKinematics::new(&chain, &[], &options.ik);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut failed, mut multi) = (0, 0);
        let mut previous = vec![0.0, 0.3, 0.2, 0.0, 0.8, 0.0];
        for _ in 0..120 {
            let q: Vec<f64> = previous
                .iter()
                .map(|v| v + rng.random_range(-1.2..1.2))
                .collect();
            let mut target = chain.forward(&q, &[]);
            target.translation.vector.x += rng.random_range(-400.0..400.0);
            let a = one.solve_nearest_on(&target, &previous, 4, 0.5, 1);
            let b = two.solve_nearest_on(&target, &previous, 4, 0.5, 2);
            assert_eq!(a, b);
            multi += usize::from(one.solve(&target, &previous).is_err());
            match a {
                Ok(q) => previous = q,
                Err(_) => failed += 1,
            }
        }
        assert!(
            failed > 10 && multi > 20,
            "{failed} failed, {multi} multi-start"
        );
    }

    /// A chain identifying a compliance: its δ is folded in like the geometric ones, and the
    /// solve matches the loaded arm's pose.
    #[test]
    fn ik_reaches_the_loaded_pose_of_a_compliant_chain() {
        let chain = irb2000().with_compliance(Compliance {
            payload: Some(Mass {
                kg: 30.0,
                com: Vector3::new(0.0, 0.0, 50.0),
            }),
            joints: vec![JointCompliance {
                joint: 1,
                value: 1e-6,
                identify: true,
                name: "2.c".into(),
            }],
            ..Compliance::default()
        });
        let mut delta = vec![0.0; chain.error_parameter_count()];
        delta[3] = 1e-3;
        delta[25] = 5e-7;
        let q = [0.3, 0.4, -0.2, 0.5, 0.6, -0.4];
        let target = chain.forward(&q, &delta);
        let rigid = Chain::new(chain.links.clone()).forward(&q, &delta[..25]);
        assert!((target.translation.vector - rigid.translation.vector).norm() > 0.1);
        let seed: Vec<f64> = q.iter().map(|v| v + 0.05).collect();
        let mut ik = InverseKinematics::new(&chain, &delta, &IkOptions::default());
        let sol = ik.solve(&target, &seed).unwrap();
        assert_eq!(ik.forward(&sol), chain.forward(&sol, &delta));
        let reached = chain.forward(&sol, &delta);
        assert!((reached.translation.vector - target.translation.vector).norm() < 1e-6);
    }
}
