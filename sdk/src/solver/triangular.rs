//! The triangular factor of a least-squares problem at one point: J = QR with R upper
//! triangular (n × n), Qᵀr and ‖r‖², built block by block (a tall-skinny QR) so that the
//! m × n Jacobian is never formed.
//!
//! R has the singular values and right singular vectors of J itself, so ranks and covariances
//! taken from R keep the precision of J (noise near ε·σ_max), where the normal matrix
//! JᵀJ = RᵀR squares the condition number (noise near √ε·σ_max in the singular values). For
//! any parameter subset S, the columns R_S are a factor of J_S: (R_S)ᵀR_S = (JᵀJ)_SS.

use std::ops::Range;

use nalgebra::{DMatrix, DVector};

use super::normal::{RowBlock, RowSink, accumulate_rows};
use crate::Result;

/// R, Qᵀr and ‖r‖² of the rows folded so far.
#[derive(Debug, Clone, PartialEq)]
pub struct TriangularFactor {
    /// R, n × n, upper triangular: RᵀR = JᵀJ.
    pub r: DMatrix<f64>,
    /// The first n entries of Qᵀr: Rᵀ·qtr = Jᵀr.
    pub qtr: DVector<f64>,
    /// ‖r‖² (squared residual units, e.g. mm²).
    pub residual_ss: f64,
    /// Number of rows folded.
    pub rows: usize,
}

impl TriangularFactor {
    /// No rows yet, for `n` parameters.
    pub fn zeros(n: usize) -> Self {
        TriangularFactor {
            r: DMatrix::zeros(n, n),
            qtr: DVector::zeros(n),
            residual_ss: 0.0,
            rows: 0,
        }
    }

    /// Number of parameters n.
    pub fn parameter_count(&self) -> usize {
        self.qtr.len()
    }

    /// Folds in the rows of `jacobian` (k × n) with their residuals (k).
    ///
    /// # Panics
    /// When the sizes do not match.
    pub fn push_rows(&mut self, jacobian: &DMatrix<f64>, residuals: &[f64]) {
        let n = self.parameter_count();
        assert_eq!(jacobian.ncols(), n, "one Jacobian column per parameter");
        assert_eq!(jacobian.nrows(), residuals.len(), "one residual per row");
        self.fold(jacobian.nrows(), |i, j| jacobian[(i, j)], residuals);
    }

    /// The normal equations' matrix JᵀJ = RᵀR.
    pub fn normal(&self) -> DMatrix<f64> {
        self.r.tr_mul(&self.r)
    }

    /// The gradient Jᵀr = Rᵀ·qtr.
    pub fn gradient(&self) -> DVector<f64> {
        self.r.tr_mul(&self.qtr)
    }

    /// The factor of `count` items of rows, filled as [`accumulate_rows`] describes.
    pub fn accumulate<F>(n: usize, count: usize, fill: F) -> Result<Self>
    where
        F: Fn(Range<usize>, &mut RowBlock<TriangularFactor>) -> Result<()> + Sync,
    {
        accumulate_rows(n, count, fill)
    }

    /// Stacks R over `k` new rows (entry (i, j) by `row`) and their residuals, and
    /// re-triangularises.
    fn fold(&mut self, k: usize, row: impl Fn(usize, usize) -> f64, residuals: &[f64]) {
        let n = self.parameter_count();
        if k == 0 || n == 0 {
            self.residual_ss += residuals.iter().map(|v| v * v).sum::<f64>();
            self.rows += k;
            return;
        }
        let mut stacked = DMatrix::zeros(n + k, n);
        stacked.rows_mut(0, n).copy_from(&self.r);
        let mut rhs = DVector::zeros(n + k);
        rhs.rows_mut(0, n).copy_from(&self.qtr);
        for i in 0..k {
            for j in 0..n {
                stacked[(n + i, j)] = row(i, j);
            }
            rhs[n + i] = residuals[i];
        }
        let qr = stacked.qr();
        qr.q_tr_mul(&mut rhs);
        self.r = qr.r().rows(0, n).upper_triangle();
        self.qtr = rhs.rows(0, n).into_owned();
        self.residual_ss += residuals.iter().map(|v| v * v).sum::<f64>();
        self.rows += k;
    }
}

impl RowSink for TriangularFactor {
    fn empty(n: usize) -> Self {
        TriangularFactor::zeros(n)
    }

    fn add_rows(&mut self, data: &[f64], stride: usize, rows: Range<usize>, r: &[f64]) {
        let start = rows.start;
        self.fold(rows.len(), |i, j| data[j * stride + start + i], r);
    }

    fn append(&mut self, other: Self) {
        let rows = other.rows;
        let ss = other.residual_ss;
        let TriangularFactor { r, qtr, .. } = other;
        self.fold(r.nrows(), |i, j| r[(i, j)], qtr.as_slice());
        // The folded rows were R and Qᵀr, not the other factor's own rows: count those.
        self.rows = self.rows + rows - r.nrows();
        self.residual_ss += ss - qtr.norm_squared();
    }

    fn finish(self, _residuals: Vec<f64>) -> Self {
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(m: usize, n: usize) -> (DMatrix<f64>, Vec<f64>) {
        let j = DMatrix::from_fn(m, n, |i, k| (((i * 31 + k * 17) % 23) as f64 - 11.5) * 0.1);
        let r = (0..m).map(|i| ((i * 7) % 13) as f64 - 6.0).collect();
        (j, r)
    }

    fn assert_factor_of(f: &TriangularFactor, j: &DMatrix<f64>, r: &[f64]) {
        let rv = DVector::from_column_slice(r);
        let normal = j.tr_mul(j);
        let scale = normal.amax().max(1.0);
        assert!((f.normal() - &normal).amax() <= 1e-11 * scale);
        assert!((f.gradient() - j.tr_mul(&rv)).amax() <= 1e-11 * scale);
        assert!((f.residual_ss - rv.norm_squared()).abs() <= 1e-11 * rv.norm_squared());
        assert_eq!(f.rows, j.nrows());
        assert_eq!(f.r, f.r.upper_triangle());
    }

    #[test]
    fn chunks_and_pushed_rows_give_the_factor_of_the_whole() {
        let n = 5;
        let items = 3 * super::super::normal::CHUNK_ITEMS + 7;
        let (j, r) = rows(3 * items, n);
        let got = TriangularFactor::accumulate(n, items, |range, block| {
            for i in range {
                for k in 0..3 {
                    let row = 3 * i + k;
                    block.push(r[row], |c| j[(row, c)]);
                }
            }
            Ok(())
        })
        .unwrap();
        assert_factor_of(&got, &j, &r);
        let mut pushed = TriangularFactor::zeros(n);
        pushed.push_rows(&j.rows(0, 10).into_owned(), &r[..10]);
        pushed.push_rows(&j.rows(10, j.nrows() - 10).into_owned(), &r[10..]);
        assert_factor_of(&pushed, &j, &r);
    }

    #[test]
    fn appending_a_factor_of_fewer_rows_than_parameters() {
        let (j, r) = rows(12, 4);
        let mut a = TriangularFactor::zeros(4);
        a.push_rows(&j.rows(0, 10).into_owned(), &r[..10]);
        let mut b = TriangularFactor::zeros(4);
        b.push_rows(&j.rows(10, 2).into_owned(), &r[10..]);
        a.append(b);
        assert_factor_of(&a, &j, &r);
    }

    #[test]
    fn a_dependent_column_gives_a_singular_value_at_rounding() {
        // Columns 0 and 1 identical: J has a null direction, R keeps it to ε.
        let (mut j, r) = rows(600, 3);
        for i in 0..600 {
            j[(i, 1)] = j[(i, 0)];
        }
        let mut f = TriangularFactor::zeros(3);
        f.push_rows(&j, &r);
        let sv = f.r.singular_values();
        let smax = sv.max();
        let smin = sv.min();
        assert!(smin <= 1e-13 * smax, "{sv}");
    }
}
