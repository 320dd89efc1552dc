//! Serial chains of links: forward kinematics and the analytic Jacobians.

use nalgebra::{Isometry3, Matrix3, Matrix6xX, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::compliance::{Compliance, JointCompliance, gravity_torques};
use super::link::{Joint, JointKind, Link};
use super::step::StepKind;

/// What an error parameter corrects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ParameterClass {
    /// A step's nominal value (mm or rad).
    Geometric,
    /// A joint's compliance under gravity (rad/(N·m)); see [`super::compliance`].
    Compliance,
}

/// One identified error parameter δ: a step whose nominal value is corrected, or a joint's
/// compliance.
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorParameter {
    /// `"<link>.<step>"`, or `"<link>.c"` for a compliance.
    pub name: String,
    /// Geometric or compliance.
    pub class: ParameterClass,
    /// The kind of the step (translation δ in mm, rotation δ in rad); for a compliance, the
    /// kind of the joint's step (δ in rad/(N·m)).
    pub kind: StepKind,
    /// Index of the link in the chain.
    pub link: usize,
    /// Index of the step in the link.
    pub step: usize,
    /// Nominal value of the step (mm or rad).
    pub nominal: f64,
}

/// A serial kinematic chain: base link first, tool link last.
///
/// With compliant joints ([`Chain::compliance`]) every pose is that of the loaded arm: joint
/// j stands at q_j + c_j·τ_j(q), τ the gravity torques of the undeflected chain.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    /// The links, base first.
    pub links: Vec<Link>,
    /// Masses, payload, gravity and joint compliances (none: a rigid chain).
    pub compliance: Compliance,
}

/// A frame being walked down the chain: rotation and origin in the world (base-of-chain) frame.
#[derive(Clone, Copy)]
pub(super) struct Frame {
    /// The rotation's columns.
    r: [Vector3<f64>; 3],
    pub(super) p: Vector3<f64>,
}

/// The two axes a rotation about axis `i` (0 = x) turns, in the order of its sine's sign.
const TURNED: [(usize, usize); 3] = [(1, 2), (2, 0), (0, 1)];

impl Frame {
    pub(super) fn identity() -> Frame {
        Frame {
            r: [Vector3::x(), Vector3::y(), Vector3::z()],
            p: Vector3::zeros(),
        }
    }

    /// Right-multiplies by one elementary transform. Rotations touch only the two columns
    /// orthogonal to their axis, so no 3×3 product is needed.
    #[inline]
    pub(super) fn apply(&mut self, kind: StepKind, value: f64) {
        // Nominal zeros are common (Table 1 has many); skipping them saves a sin_cos.
        if value == 0.0 {
            return;
        }
        let i = kind.axis();
        if kind.is_rotation() {
            let (s, c) = value.sin_cos();
            self.rotate(i, s, c);
        } else {
            self.translate(i, value);
        }
    }

    /// Right-multiplies by a rotation about axis `i` (0 = x) of sine `s` and cosine `c`.
    #[inline]
    pub(super) fn rotate(&mut self, i: usize, s: f64, c: f64) {
        let (j, k) = TURNED[i];
        let (cj, ck) = (self.r[j], self.r[k]);
        self.r[j] = cj * c + ck * s;
        self.r[k] = ck * c - cj * s;
    }

    /// Right-multiplies by a translation of `value` (mm) along axis `i` (0 = x).
    #[inline]
    pub(super) fn translate(&mut self, i: usize, value: f64) {
        self.p += self.r[i] * value;
    }

    /// The step's axis in the world frame (unit vector).
    #[inline]
    fn axis(&self, kind: StepKind) -> Vector3<f64> {
        self.r[kind.axis()]
    }

    pub(super) fn isometry(&self) -> Isometry3<f64> {
        let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&self.r));
        Isometry3::from_parts(
            Translation3::from(self.p),
            UnitQuaternion::from_rotation_matrix(&rotation),
        )
    }
}

/// A walk down the chain at given joints with the geometric part of δ fixed: the chain's own
/// ([`Chain::walk`]) or a [`PreparedChain`](super::PreparedChain)'s.
pub(super) trait Walk {
    /// Walks at joints `q` (as the arm stands), calling `visit(frame after the step, kind,
    /// δ index, joint index)` for every step that carries a δ or a joint (others may be
    /// skipped), and returns the TCP frame.
    fn walk(
        &self,
        q: &[f64],
        visit: impl FnMut(&Frame, StepKind, Option<usize>, Option<usize>),
    ) -> Frame;
}

/// The chain's own walk with the geometric part of δ.
struct Unprepared<'a> {
    chain: &'a Chain,
    geometric: &'a [f64],
}

impl Walk for Unprepared<'_> {
    #[inline]
    fn walk(
        &self,
        q: &[f64],
        visit: impl FnMut(&Frame, StepKind, Option<usize>, Option<usize>),
    ) -> Frame {
        self.chain.walk(q, self.geometric, visit)
    }
}

impl Chain {
    /// A chain of the given links, base first.
    pub fn new(links: Vec<Link>) -> Chain {
        Chain {
            links,
            compliance: Compliance::default(),
        }
    }

    /// The same chain with masses and joint compliances.
    pub fn with_compliance(mut self, compliance: Compliance) -> Chain {
        self.compliance = compliance;
        self
    }

    /// Number of geometric error parameters (steps marked identify): they come first in δ.
    pub fn geometric_parameter_count(&self) -> usize {
        self.links
            .iter()
            .map(|l| l.steps.iter().filter(|s| s.identify).count())
            .sum()
    }

    /// Gravity torques (N·m per joint) of the undeflected chain at `q` with δ (see
    /// [`gravity_torques`]).
    pub fn gravity_torques(&self, q: &[f64], delta: &[f64]) -> Vec<f64> {
        gravity_torques(&self.links, &self.compliance, q, self.split(delta).0)
    }

    /// δ split into its geometric and compliance parts (each empty when `delta` is). The
    /// compliances come last; the walk checks the geometric part's length, so a rigid chain
    /// pays nothing here.
    ///
    /// # Panics
    /// When `delta` is shorter than the compliance part.
    fn split<'a>(&self, delta: &'a [f64]) -> (&'a [f64], &'a [f64]) {
        if delta.is_empty() || self.compliance.joints.is_empty() {
            return (delta, &[]);
        }
        let n = self.compliance.identified_count();
        assert!(
            delta.len() >= n,
            "δ vector has {} values, the chain has more error parameters",
            delta.len()
        );
        delta.split_at(delta.len() - n)
    }

    /// The joints as the loaded arm stands, q + c·τ(q), and τ (N·m) when the chain has compliant
    /// joints and either a compliance is non-zero or `need_tau`; `None` for a rigid chain.
    pub(super) fn loaded(
        &self,
        q: &[f64],
        delta: &[f64],
        need_tau: bool,
    ) -> Option<(Vec<f64>, Vec<f64>)> {
        let comp = &self.compliance;
        if comp.joints.is_empty() {
            return None;
        }
        let (geo, dc) = self.split(delta);
        // c_j = nominal + δ, δ taken in order by the identified ones; no allocation until
        // a deflection or τ is needed (the hot loops of IK and identification).
        let values = || {
            let mut k = 0;
            comp.joints.iter().map(move |jc| {
                let mut c = jc.value;
                if jc.identify {
                    c += dc.get(k).copied().unwrap_or(0.0);
                    k += 1;
                }
                c
            })
        };
        if !need_tau && values().all(|c| c == 0.0) {
            return None;
        }
        let tau = gravity_torques(&self.links, comp, q, geo);
        let mut qd = q.to_vec();
        for (jc, c) in comp.joints.iter().zip(values()) {
            if let Some(v) = qd.get_mut(jc.joint) {
                *v += c * tau[jc.joint];
            }
        }
        Some((qd, tau))
    }

    /// Number of joints (links that carry one).
    pub fn joint_count(&self) -> usize {
        self.links.iter().filter(|l| l.joint.is_some()).count()
    }

    /// The kind of every joint, in chain order.
    pub fn joint_kinds(&self) -> Vec<JointKind> {
        self.joints().map(|j| j.kind).collect()
    }

    /// The limits of every joint (rad or mm), in chain order.
    pub fn joint_limits(&self) -> Vec<(f64, f64)> {
        self.joints().map(|j| j.limits).collect()
    }

    fn joints(&self) -> impl Iterator<Item = &Joint> {
        self.links.iter().filter_map(|l| l.joint.as_ref())
    }

    /// Steps marked identify, in chain order: the layout of every δ vector.
    pub fn error_parameters(&self) -> Vec<ErrorParameter> {
        let mut out = Vec::new();
        for (li, link) in self.links.iter().enumerate() {
            for (si, step) in link.steps.iter().enumerate() {
                if step.identify {
                    out.push(ErrorParameter {
                        name: step.name.clone(),
                        class: ParameterClass::Geometric,
                        kind: step.kind,
                        link: li,
                        step: si,
                        nominal: step.value,
                    });
                }
            }
        }
        let joint_links: Vec<(usize, usize, StepKind)> = self
            .links
            .iter()
            .enumerate()
            .filter_map(|(li, l)| l.joint.as_ref().map(|j| (li, j.step, l.steps[j.step].kind)))
            .collect();
        for jc in self.compliance.joints.iter().filter(|j| j.identify) {
            let (link, step, kind) = joint_links[jc.joint];
            out.push(ErrorParameter {
                name: jc.name.clone(),
                class: ParameterClass::Compliance,
                kind,
                link,
                step,
                nominal: jc.value,
            });
        }
        out
    }

    /// Number of error parameters: steps marked identify, then identified compliances.
    pub fn error_parameter_count(&self) -> usize {
        self.geometric_parameter_count() + self.compliance.identified_count()
    }

    /// Walks the chain at joints `q` (as the arm stands) with the geometric part of δ, calling
    /// `visit(frame after the step, kind, δ index, joint index)` for every step. A step's axis and (for rotations) its origin are the same before and after
    /// the step itself, so the frame after it serves both Jacobians.
    ///
    /// # Panics
    /// When `q` is not `joint_count()` long or `delta` neither empty nor
    /// `error_parameter_count()` long.
    #[inline]
    fn walk(
        &self,
        q: &[f64],
        delta: &[f64],
        mut visit: impl FnMut(&Frame, StepKind, Option<usize>, Option<usize>),
    ) -> Frame {
        assert_eq!(
            q.len(),
            self.joint_count(),
            "joint vector has {} values, the chain has {} joints",
            q.len(),
            self.joint_count()
        );
        let mut frame = Frame::identity();
        let mut d = 0usize;
        let mut j = 0usize;
        for link in &self.links {
            let joint_step = link.joint.as_ref().map(|jt| jt.step);
            for (si, step) in link.steps.iter().enumerate() {
                let mut value = step.value;
                let d_index = if step.identify {
                    if !delta.is_empty() {
                        value += delta[d];
                    }
                    d += 1;
                    Some(d - 1)
                } else {
                    None
                };
                let j_index = if joint_step == Some(si) {
                    value += q[j];
                    j += 1;
                    Some(j - 1)
                } else {
                    None
                };
                frame.apply(step.kind, value);
                visit(&frame, step.kind, d_index, j_index);
            }
        }
        assert!(
            delta.is_empty() || delta.len() == d,
            "δ vector has {} geometric values, the chain has {d} geometric error parameters",
            delta.len()
        );
        frame
    }

    /// Checks δ's length: empty, or one value per error parameter.
    fn check_delta(&self, delta: &[f64]) {
        let n = self.error_parameter_count();
        assert!(
            delta.is_empty() || delta.len() == n,
            "δ vector has {} values, the chain has {n} error parameters",
            delta.len()
        );
    }

    /// The chain's own walk with the geometric part of `delta`.
    fn unprepared<'a>(&'a self, delta: &'a [f64]) -> Unprepared<'a> {
        Unprepared {
            chain: self,
            geometric: self.split(delta).0,
        }
    }

    /// TCP pose (mm) for joints `q` (rad/mm) and error parameters `delta` (same order as
    /// [`Chain::error_parameters`]; an empty slice means all zero).
    ///
    /// # Panics
    /// When `q` or `delta` have the wrong length.
    pub fn forward(&self, q: &[f64], delta: &[f64]) -> Isometry3<f64> {
        let loaded = self.loaded(q, delta, false);
        let q = loaded.as_ref().map_or(q, |(qd, _)| qd);
        self.unprepared(delta).walk(q, |_, _, _, _| {}).isometry()
    }

    /// TCP position only (mm), cheaper than [`Chain::forward`].
    pub fn position(&self, q: &[f64], delta: &[f64]) -> Vector3<f64> {
        let loaded = self.loaded(q, delta, false);
        let q = loaded.as_ref().map_or(q, |(qd, _)| qd);
        self.unprepared(delta).walk(q, |_, _, _, _| {}).p
    }

    /// Pose and the 6×n analytic Jacobian w.r.t. δ: rows 0..3 ∂p (mm per mm or rad), rows 3..6
    /// the orientation as a small rotation vector in the world (base-of-chain) frame
    /// (rad per mm or rad).
    pub fn parameter_jacobian(&self, q: &[f64], delta: &[f64]) -> (Isometry3<f64>, Matrix6xX<f64>) {
        let mut jac = Matrix6xX::zeros(self.error_parameter_count());
        let pose = self.parameter_jacobian_into(q, delta, &mut jac);
        (pose, jac)
    }

    /// [`Chain::parameter_jacobian`] into a caller's 6×n matrix (overwritten), so that a loop
    /// over many poses allocates nothing. Returns the pose.
    ///
    /// # Panics
    /// When `jac` does not have one column per error parameter, or `q`/`delta` have the wrong
    /// length.
    pub fn parameter_jacobian_into(
        &self,
        q: &[f64],
        delta: &[f64],
        jac: &mut Matrix6xX<f64>,
    ) -> Isometry3<f64> {
        self.check_jacobian(jac);
        let identified = self.compliance.identified_count();
        let loaded = self.loaded(q, delta, identified > 0);
        parameter_jacobian_walk(
            &self.unprepared(delta),
            q,
            loaded.as_ref(),
            &self.compliance.joints,
            jac,
        )
    }

    /// Checks that `jac` has one column per error parameter.
    pub(super) fn check_jacobian(&self, jac: &Matrix6xX<f64>) {
        let n = self.error_parameter_count();
        assert_eq!(
            jac.ncols(),
            n,
            "Jacobian has {} columns, the chain {n} error parameters",
            jac.ncols()
        );
    }

    /// Pose and the 6 × joint_count analytic Jacobian w.r.t. the joints, laid out as
    /// [`Chain::parameter_jacobian`].
    pub fn joint_jacobian(&self, q: &[f64], delta: &[f64]) -> (Isometry3<f64>, Matrix6xX<f64>) {
        let mut jac = Matrix6xX::zeros(self.joint_count());
        let loaded = self.loaded(q, delta, false);
        let q = loaded.as_ref().map_or(q, |(qd, _)| qd);
        // The deflection's own change with q (∂(c·τ)/∂q, relative size c·|∂τ/∂q| ≪ 1e-3) is
        // left out: the Jacobian at the loaded pose is what a Newton step needs.
        let end = self.walk(q, self.split(delta).0, |frame, kind, _, j| {
            if let Some(col) = j {
                store_axis(&mut jac, col, frame, kind, 1.0);
            }
        });
        finish_jacobian(&mut jac, &end.p);
        (end.isometry(), jac)
    }

    /// A copy with δ folded into the nominal values (the identify flags are kept).
    ///
    /// # Panics
    /// When `delta` is neither empty nor `error_parameter_count()` long.
    pub fn with_delta(&self, delta: &[f64]) -> Chain {
        self.check_delta(delta);
        let mut out = self.clone();
        if delta.is_empty() {
            return out;
        }
        let mut d = 0;
        for step in out.links.iter_mut().flat_map(|l| l.steps.iter_mut()) {
            if step.identify {
                step.value += delta[d];
                d += 1;
            }
        }
        for jc in out.compliance.joints.iter_mut().filter(|j| j.identify) {
            jc.value += delta[d];
            d += 1;
        }
        out
    }
}

/// The parameter Jacobian's walk (see [`Chain::parameter_jacobian_into`]) into `jac`
/// (overwritten, one column per error parameter, the identified compliances last) at joints
/// `q`, with `loaded` the loaded arm's joints and torques when the chain is compliant.
pub(super) fn parameter_jacobian_walk(
    walk: &impl Walk,
    q: &[f64],
    loaded: Option<&(Vec<f64>, Vec<f64>)>,
    compliance: &[JointCompliance],
    jac: &mut Matrix6xX<f64>,
) -> Isometry3<f64> {
    jac.fill(0.0);
    let n = jac.ncols();
    let q = loaded.map_or(q, |(qd, _)| qd);
    // ∂P/∂c_j = τ_j·(∂P/∂q_j): the joint's column scaled by its torque (τ does not
    // depend on c). Only a chain identifying compliances builds this table.
    let identified = compliance.iter().filter(|jc| jc.identify).count();
    let compliance_col: Option<Vec<Option<(usize, f64)>>> = match loaded {
        Some((_, tau)) if identified > 0 => {
            let first = n - identified;
            let mut cols = vec![None; q.len()];
            let ids = compliance.iter().filter(|jc| jc.identify);
            for (k, jc) in ids.enumerate() {
                cols[jc.joint] = Some((first + k, tau[jc.joint]));
            }
            Some(cols)
        }
        _ => None,
    };
    let end = walk.walk(q, |frame, kind, d, j| {
        if let Some(col) = d {
            store_axis(jac, col, frame, kind, 1.0);
        }
        if let (Some(cols), Some(j)) = (&compliance_col, j)
            && let Some((col, tau)) = cols[j]
        {
            store_axis(jac, col, frame, kind, tau);
        }
    });
    finish_jacobian(jac, &end.p);
    end.isometry()
}

/// Stores what is known of a column during the walk: the axis a in rows 3..6 for a rotation
/// (and −a×o in rows 0..3, o the step's origin), the axis a in rows 0..3 for a translation;
/// a scaled by `scale`.
#[inline]
fn store_axis(jac: &mut Matrix6xX<f64>, col: usize, frame: &Frame, kind: StepKind, scale: f64) {
    let a = frame.axis(kind) * scale;
    let c = &mut jac.as_mut_slice()[6 * col..6 * col + 6];
    if kind.is_rotation() {
        let minus_a_cross_o = -a.cross(&frame.p);
        c[..3].copy_from_slice(minus_a_cross_o.as_slice());
        c[3..].copy_from_slice(a.as_slice());
    } else {
        c[..3].copy_from_slice(a.as_slice());
    }
}

/// Completes ∂p = a×(p−o) = a×p − a×o once the TCP position p is known; translation columns
/// have a zero rotation part, so the same update leaves them unchanged.
#[inline]
fn finish_jacobian(jac: &mut Matrix6xX<f64>, p: &Vector3<f64>) {
    for c in jac.as_mut_slice().chunks_exact_mut(6) {
        let add = Vector3::new(c[3], c[4], c[5]).cross(p);
        for (top, add) in c[..3].iter_mut().zip(add.iter()) {
            *top += add;
        }
    }
}
