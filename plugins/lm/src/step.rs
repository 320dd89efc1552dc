//! The damped Gauss–Newton step: solve (JᵀJ + μD) Δx = −Jᵀr.

use nalgebra::{Cholesky, DMatrix, DVector, SVD};
use robcal_sdk::{Error, Result};

/// Cholesky is trusted while (min Lᵢᵢ / max Lᵢᵢ)², a lower bound on 1/cond(A), stays above
/// this. Below it A is numerically singular (e.g. dependent columns with μ near its floor) and
/// a Cholesky solve would put rounding noise into the null direction, so the SVD takes over.
const CHOLESKY_RCOND_MIN: f64 = 1e-12;

/// Singular values of A below this fraction of the largest are dropped by the SVD solve,
/// which then gives the minimum-norm step (no motion along dependent directions).
const SVD_RCOND: f64 = 1e-12;

/// Which factorisation produced a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinearSolve {
    /// Cholesky of the damped normal matrix.
    Cholesky,
    /// Truncated SVD of the damped normal matrix (Cholesky failed or was ill-conditioned).
    Svd,
    /// Eigendecomposition of the scaled normal matrix (the trust region's step).
    Eigen,
}

/// The step Δx (length n; zero on the parameters not in `free`) for the normal matrix `jtj`
/// = JᵀJ, gradient `g` = Jᵀr, damping `mu` and the diagonal `d2` of D² (positive).
pub(crate) fn damped_step(
    jtj: &DMatrix<f64>,
    g: &DVector<f64>,
    mu: f64,
    d2: &[f64],
    free: &[bool],
) -> Result<(DVector<f64>, LinearSolve)> {
    let n = g.len();
    let index: Vec<usize> = (0..n).filter(|&i| free[i]).collect();
    let k = index.len();
    let mut step = DVector::zeros(n);
    if k == 0 {
        return Ok((step, LinearSolve::Cholesky));
    }
    let mut a = DMatrix::from_fn(k, k, |i, j| jtj[(index[i], index[j])]);
    let rhs = DVector::from_fn(k, |i, _| -g[index[i]]);
    for (i, &p) in index.iter().enumerate() {
        a[(i, i)] += mu * d2[p];
    }
    if a.iter().chain(rhs.iter()).any(|v| !v.is_finite()) {
        return Err(Error::Numerical(
            "solver lm: the normal equations hold NaN or infinity".into(),
        ));
    }

    let (reduced, method) = match Cholesky::new(a.clone()).filter(well_conditioned) {
        Some(chol) => (chol.solve(&rhs), LinearSolve::Cholesky),
        None => {
            let svd = SVD::try_new(a, true, true, f64::EPSILON, 1000).ok_or_else(|| {
                Error::Numerical(
                    "solver lm: SVD of the damped normal matrix did not converge".into(),
                )
            })?;
            let tol = SVD_RCOND * svd.singular_values.max();
            let dx = svd
                .solve(&rhs, tol)
                .map_err(|e| Error::Numerical(format!("solver lm: SVD solve failed: {e}")))?;
            (dx, LinearSolve::Svd)
        }
    };
    for (i, &p) in index.iter().enumerate() {
        step[p] = reduced[i];
    }
    Ok((step, method))
}

fn well_conditioned(chol: &Cholesky<f64, nalgebra::Dyn>) -> bool {
    let d = chol.l_dirty().diagonal();
    let (lo, hi) = (d.min(), d.max());
    hi > 0.0 && (lo / hi).powi(2) >= CHOLESKY_RCOND_MIN
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dependent_columns_take_the_svd_and_split_evenly() {
        // J = [a a]: JᵀJ singular; with μ at its floor the step must not move along (1, −1).
        let a = DVector::from_vec(vec![1.0, 2.0, 3.0]);
        let j = DMatrix::from_columns(&[a.clone(), a]);
        let r = DVector::from_vec(vec![1.0, 1.0, 1.0]);
        let (dx, method) = damped_step(
            &j.tr_mul(&j),
            &j.tr_mul(&r),
            1e-12,
            &[1.0, 1.0],
            &[true, true],
        )
        .unwrap();
        assert_eq!(method, LinearSolve::Svd);
        assert!((dx[0] - dx[1]).abs() < 1e-12 * dx[0].abs(), "{dx}");
        // Sum is the least-squares coefficient of r on a: −6/14.
        assert!((dx[0] + dx[1] + 6.0 / 14.0).abs() < 1e-9, "{dx}");
    }

    #[test]
    fn fixed_parameters_do_not_move() {
        let jtj = DMatrix::identity(3, 3);
        let g = DVector::from_vec(vec![1.0, 2.0, 3.0]);
        let (dx, _) = damped_step(&jtj, &g, 0.0, &[1.0; 3], &[true, false, true]).unwrap();
        assert_eq!(dx[1], 0.0);
        assert!((dx[0] + 1.0).abs() < 1e-15 && (dx[2] + 3.0).abs() < 1e-15);
    }
}
