//! The convex subproblem of one trust-region iteration, solved by Clarabel.
//!
//! ```text
//! min_Δx  ½‖JΔx + r‖² + ½μ‖Δx‖²
//! s.t.    lo ≤ x + Δx ≤ hi      (zero cone where lo = hi, nonnegative cone otherwise)
//!         ‖DΔx‖ ≤ Δ             (second-order cone)
//! ```
//!
//! Clarabel solves it in the scaled step y = DΔx, which turns the trust region into a round
//! ball and gives P a unit-scale diagonal (the parameters mix mm and rad, so JᵀJ alone is badly
//! scaled): min ½yᵀPy + qᵀy s.t. Ay + s = b, s ∈ K, with P = D⁻¹(JᵀJ + μI)D⁻¹ (upper
//! triangle) and q = D⁻¹Jᵀr, both divided by the current cost so the objective lies in about
//! [−1, 0] and Clarabel's absolute gap tolerance means the same at any residual scale.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
    SupportedConeT::{NonnegativeConeT, SecondOrderConeT, ZeroConeT},
};
use nalgebra::{DMatrix, DVector};

use robcal_sdk::{Error, Result};

use crate::bounds::BoxBounds;

/// The data of one subproblem that does not change when only the radius does.
#[derive(Debug)]
pub struct TrustRegionSubproblem<'a> {
    /// Gauss–Newton matrix JᵀJ (n × n).
    pub normal: &'a DMatrix<f64>,
    /// Gradient g = Jᵀr of the cost ½‖r‖².
    pub gradient: &'a DVector<f64>,
    /// Current cost ½‖r‖² (> 0), used to scale the objective.
    pub cost: f64,
    /// Current point, inside `bounds`.
    pub x: &'a [f64],
    /// Box bounds on x.
    pub bounds: &'a BoxBounds,
    /// Scaling D of the trust region (positive, one per parameter).
    pub scale: &'a [f64],
    /// Proximal damping μ.
    pub mu: f64,
}

impl TrustRegionSubproblem<'_> {
    /// The step Δx minimising the subproblem within trust radius `radius`.
    ///
    /// Errors when Clarabel rejects the data or ends with a status other than `Solved` or
    /// `AlmostSolved`; the message names the status.
    pub fn step(&self, radius: f64) -> Result<Vec<f64>> {
        let n = self.x.len();
        let weight = 1.0 / self.cost.max(f64::MIN_POSITIVE);
        let d = self.scale;

        // P: upper triangle of D⁻¹(JᵀJ + μI)D⁻¹ / cost, column by column.
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::with_capacity(n * (n + 1) / 2);
        let mut nzval = Vec::with_capacity(n * (n + 1) / 2);
        colptr.push(0);
        for j in 0..n {
            for i in 0..=j {
                let diagonal = if i == j { self.mu } else { 0.0 };
                rowval.push(i);
                nzval.push((self.normal[(i, j)] + diagonal) / (d[i] * d[j]) * weight);
            }
            colptr.push(rowval.len());
        }
        let p = CscMatrix::new(n, n, colptr, rowval, nzval);
        let q: Vec<f64> = self
            .gradient
            .iter()
            .zip(d)
            .map(|(g, d)| g / d * weight)
            .collect();

        // A and b, cones in order: fixed parameters, bound rows, trust region.
        let (mut rows, mut cols, mut vals, mut b) = (vec![], vec![], vec![], vec![]);
        let mut push = |col: usize, val: f64, rhs: f64, b: &mut Vec<f64>| {
            rows.push(b.len());
            cols.push(col);
            vals.push(val);
            b.push(rhs);
        };
        let lo = &self.bounds.lower;
        let hi = &self.bounds.upper;
        // y_i = D_i (lo_i − x_i) for a parameter fixed by lo = hi.
        for i in (0..n).filter(|&i| lo[i] == hi[i]) {
            push(i, 1.0, d[i] * (lo[i] - self.x[i]), &mut b);
        }
        let fixed = b.len();
        for i in (0..n).filter(|&i| lo[i] < hi[i]) {
            if hi[i].is_finite() {
                // y_i + s = D_i (hi − x_i), s ≥ 0.
                push(i, 1.0, d[i] * (hi[i] - self.x[i]), &mut b);
            }
            if lo[i].is_finite() {
                // −y_i + s = D_i (x_i − lo_i), s ≥ 0.
                push(i, -1.0, d[i] * (self.x[i] - lo[i]), &mut b);
            }
        }
        let bounded = b.len() - fixed;
        // s = (Δ, y) ∈ SOC: row 0 of the cone has A = 0, b = Δ; then −y_i + s_i = 0.
        b.push(radius);
        for i in 0..n {
            push(i, -1.0, 0.0, &mut b);
        }
        let m = b.len();
        let a = CscMatrix::new_from_triplets(m, n, rows, cols, vals);

        let mut cones: Vec<SupportedConeT<f64>> = Vec::with_capacity(3);
        if fixed > 0 {
            cones.push(ZeroConeT(fixed));
        }
        if bounded > 0 {
            cones.push(NonnegativeConeT(bounded));
        }
        cones.push(SecondOrderConeT(n + 1));

        // Tight tolerances first, so the step is accurate enough for a cost converged to
        // 1e-8 relative; near-singular P (unidentifiable parameters) can stall Clarabel there,
        // so retry once at its default tolerances before giving up.
        let tight = DefaultSettings {
            verbose: false,
            tol_gap_abs: 1e-10,
            tol_gap_rel: 1e-10,
            tol_feas: 1e-10,
            ..DefaultSettings::default()
        };
        let relaxed = DefaultSettings {
            verbose: false,
            ..DefaultSettings::default()
        };
        let mut status = SolverStatus::Unsolved;
        for settings in [tight, relaxed] {
            let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
                .map_err(|e| Error::Numerical(format!("clarabel rejected the subproblem: {e}")))?;
            solver.solve();
            status = solver.solution.status;
            if matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
                return Ok(solver
                    .solution
                    .x
                    .iter()
                    .zip(d)
                    .map(|(y, d)| y / d)
                    .collect());
            }
        }
        Err(Error::Numerical(format!(
            "clarabel subproblem ended with status {status:?} (trust radius {radius:e}, {n} \
             parameters, {bounded} bound rows, {fixed} fixed)"
        )))
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;

    fn free(n: usize) -> BoxBounds {
        let names: Vec<String> = (0..n).map(|i| format!("p{i}")).collect();
        BoxBounds::combine(
            &names,
            &vec![(f64::NEG_INFINITY, f64::INFINITY); n],
            &BTreeMap::new(),
        )
        .unwrap()
    }

    #[test]
    fn step_is_newton_inside_and_on_the_sphere_outside() {
        // ½‖JΔx + r‖² with J = diag(2, 1), r = (−4, −1): Newton step (2, 1).
        let normal = DMatrix::from_diagonal(&DVector::from_vec(vec![4.0, 1.0]));
        let gradient = DVector::from_vec(vec![-8.0, -1.0]);
        let bounds = free(2);
        let sub = TrustRegionSubproblem {
            normal: &normal,
            gradient: &gradient,
            cost: 8.5,
            x: &[0.0, 0.0],
            bounds: &bounds,
            scale: &[2.0, 1.0],
            mu: 0.0,
        };
        let inside = sub.step(100.0).unwrap();
        assert!(
            (inside[0] - 2.0).abs() < 1e-7 && (inside[1] - 1.0).abs() < 1e-7,
            "{inside:?}"
        );
        // ‖DΔx‖ of the Newton step is √17; a radius of 1 must be met exactly.
        let outside = sub.step(1.0).unwrap();
        let scaled = ((2.0 * outside[0]).powi(2) + outside[1].powi(2)).sqrt();
        assert!((scaled - 1.0).abs() < 1e-7, "‖DΔx‖ = {scaled}");
    }

    #[test]
    fn bad_status_is_named() {
        let normal = DMatrix::from_element(2, 2, f64::NAN);
        let gradient = DVector::from_vec(vec![1.0, 1.0]);
        let bounds = free(2);
        let sub = TrustRegionSubproblem {
            normal: &normal,
            gradient: &gradient,
            cost: 1.0,
            x: &[0.0, 0.0],
            bounds: &bounds,
            scale: &[1.0, 1.0],
            mu: 0.0,
        };
        let message = sub.step(1.0).unwrap_err().to_string();
        // NaN data (the solver never passes it: it rejects non-finite evaluations) is the one
        // sure way to make Clarabel end badly; its status must reach the message.
        assert!(message.contains("status NumericalError"), "{message}");
    }
}
