//! The normal equations of a least-squares problem at one point: the residuals r, JᵀJ and Jᵀr,
//! accumulated over blocks of rows so that the m × n Jacobian is never formed.
//!
//! A problem with many rows fills [`RowBlock`]s (in parallel over chunks of its rows with
//! [`NormalEquations::accumulate`]); any other problem gets them from its dense
//! [`Evaluation`] through [`NormalEquations::from_evaluation`].

use std::ops::Range;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::{DMatrix, DVector};

use crate::{Error, Evaluation, Result};

/// Rows per block: the block's n columns (n·ROWS·8 bytes, 100 kB for 25 parameters) stay in the
/// cache while all n(n+1)/2 column products are accumulated over it.
const ROWS: usize = 512;

/// Column stride of a [`RowBlock`]: ROWS padded so that the columns do not all fall on the
/// same cache sets (a stride of 4 kB would).
const STRIDE: usize = ROWS + 8;

/// Items (poses) per chunk of [`NormalEquations::accumulate`]: large enough that a thread's
/// start (tens of µs) is small against its chunks, small enough to balance two cores.
pub const CHUNK_ITEMS: usize = 256;

/// Residuals, normal matrix and gradient of a least-squares problem at one point x.
#[derive(Debug, Clone, PartialEq)]
pub struct NormalEquations {
    /// Residual vector r(x), length m (units of the residuals, e.g. mm).
    pub residuals: Vec<f64>,
    /// JᵀJ, n × n, symmetric.
    pub normal: DMatrix<f64>,
    /// The gradient Jᵀr of ½‖r‖², length n.
    pub gradient: DVector<f64>,
}

impl NormalEquations {
    /// No rows yet, for `n` parameters.
    pub fn zeros(n: usize) -> Self {
        NormalEquations {
            residuals: Vec::new(),
            normal: DMatrix::zeros(n, n),
            gradient: DVector::zeros(n),
        }
    }

    /// From a dense evaluation; an error when the Jacobian has not one row per residual.
    pub fn from_evaluation(evaluation: &Evaluation) -> Result<Self> {
        let jacobian = &evaluation.jacobian;
        let (m, n) = jacobian.shape();
        let r = &evaluation.residuals;
        if m != r.len() {
            return Err(Error::Invalid(format!(
                "Jacobian has {m} rows but there are {} residuals",
                r.len()
            )));
        }
        let mut out = NormalEquations::zeros(n);
        let mut start = 0;
        while start < m {
            let end = (start + ROWS).min(m);
            add_block(jacobian.as_slice(), m, start..end, &r[start..end], &mut out);
            start = end;
        }
        out.mirror();
        out.residuals = r.clone();
        Ok(out)
    }

    /// Number of parameters n.
    pub fn parameter_count(&self) -> usize {
        self.gradient.len()
    }

    /// The cost ½‖r‖².
    pub fn cost(&self) -> f64 {
        0.5 * self.residuals.iter().map(|r| r * r).sum::<f64>()
    }

    /// Appends one row: `residual` and its Jacobian row `row` (length n). O(n²): for the few
    /// rows (priors) that come after the blocks.
    pub fn push_row(&mut self, residual: f64, row: &[f64]) {
        let n = self.parameter_count();
        assert_eq!(row.len(), n, "one Jacobian entry per parameter");
        for p in 0..n {
            if row[p] == 0.0 {
                continue;
            }
            self.gradient[p] += row[p] * residual;
            for q in 0..n {
                self.normal[(q, p)] += row[q] * row[p];
            }
        }
        self.residuals.push(residual);
    }

    /// Appends the rows of `other` after those of `self` (same n).
    pub fn append(&mut self, other: NormalEquations) {
        assert_eq!(
            self.parameter_count(),
            other.parameter_count(),
            "same parameters"
        );
        self.normal += other.normal;
        self.gradient += other.gradient;
        self.residuals.extend(other.residuals);
    }

    /// The normal equations of `count` items (e.g. poses) of rows: `fill(range, block)` pushes
    /// the rows of the items in `range`, in order, into `block` (see [`accumulate_rows`]).
    pub fn accumulate<F>(n: usize, count: usize, fill: F) -> Result<Self>
    where
        F: Fn(Range<usize>, &mut RowBlock) -> Result<()> + Sync,
    {
        accumulate_rows(n, count, fill)
    }

    fn mirror(&mut self) {
        let n = self.parameter_count();
        for p in 0..n {
            for q in 0..p {
                self.normal[(p, q)] = self.normal[(q, p)];
            }
        }
    }
}

/// What a [`RowBlock`] folds its rows into: the normal equations, or a triangular factor
/// ([`super::TriangularFactor`]).
pub trait RowSink: Sized + Send {
    /// No rows yet, for `n` parameters.
    fn empty(n: usize) -> Self;
    /// Adds rows `rows` of the column-major Jacobian `data` (column stride `stride`) with their
    /// residuals `r`.
    fn add_rows(&mut self, data: &[f64], stride: usize, rows: Range<usize>, r: &[f64]);
    /// The rows of `other` after those of `self` (same n).
    fn append(&mut self, other: Self);
    /// Done: `residuals` are every residual pushed, in order.
    fn finish(self, residuals: Vec<f64>) -> Self;
}

impl RowSink for NormalEquations {
    fn empty(n: usize) -> Self {
        NormalEquations::zeros(n)
    }

    fn add_rows(&mut self, data: &[f64], stride: usize, rows: Range<usize>, r: &[f64]) {
        add_block(data, stride, rows, r, self);
    }

    fn append(&mut self, other: Self) {
        NormalEquations::append(self, other);
    }

    fn finish(mut self, residuals: Vec<f64>) -> Self {
        self.mirror();
        self.residuals = residuals;
        self
    }
}

/// The rows of `count` items (e.g. poses) folded into `S`: `fill(range, block)` pushes the rows
/// of the items in `range`, in order, into `block`. The items are cut into chunks of
/// [`CHUNK_ITEMS`] that the cores take in turn (a core slowed by other work takes fewer); the
/// chunks' results are joined in item order, so the result does not depend on the number of
/// cores or on which core took which chunk. The first error of a chunk (in item order) is the
/// result.
pub fn accumulate_rows<S, F>(n: usize, count: usize, fill: F) -> Result<S>
where
    S: RowSink,
    F: Fn(Range<usize>, &mut RowBlock<S>) -> Result<()> + Sync,
{
    let chunks = count.div_ceil(CHUNK_ITEMS).max(1);
    let run = |chunk: usize| -> Result<S> {
        let mut block = RowBlock::new(n);
        fill(
            chunk * CHUNK_ITEMS..((chunk + 1) * CHUNK_ITEMS).min(count),
            &mut block,
        )?;
        Ok(block.finish())
    };
    let threads = cores().min(chunks);
    let mut parts: Vec<(usize, Result<S>)> = if threads == 1 {
        (0..chunks).map(|c| (c, run(c))).collect()
    } else {
        let next = AtomicUsize::new(0);
        let work = || {
            let mut done = Vec::new();
            loop {
                let chunk = next.fetch_add(1, Ordering::Relaxed);
                if chunk >= chunks {
                    break done;
                }
                done.push((chunk, run(chunk)));
            }
        };
        std::thread::scope(|scope| {
            let handles: Vec<_> = (1..threads).map(|_| scope.spawn(work)).collect();
            let mut parts = work();
            for handle in handles {
                // A panic in `fill` is raised again on the caller's thread, where the ABI
                // guard turns it into an error.
                parts.extend(
                    handle
                        .join()
                        .unwrap_or_else(|p| std::panic::resume_unwind(p)),
                );
            }
            parts
        })
    };
    parts.sort_by_key(|(chunk, _)| *chunk);
    let mut parts = parts.into_iter().map(|(_, part)| part);
    let mut out = parts.next().expect("at least one chunk")?;
    for part in parts {
        out.append(part?);
    }
    Ok(out)
}

/// The cores this process may use (at least 1), asked once.
pub(crate) fn cores() -> usize {
    static CORES: OnceLock<usize> = OnceLock::new();
    *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |c| c.get()))
}

/// A block of rows [J | r], stored column by column and folded into its [`RowSink`] (the
/// normal equations by default) each time it fills, so that memory stays O(n·512 + m) whatever
/// the number of rows m.
#[derive(Debug, Clone)]
pub struct RowBlock<S = NormalEquations> {
    n: usize,
    rows: usize,
    /// ROWS × n, column-major with column stride STRIDE.
    jacobian: Vec<f64>,
    /// Every residual pushed so far, in order.
    residuals: Vec<f64>,
    /// The folded blocks.
    sums: S,
}

impl<S: RowSink> RowBlock<S> {
    /// An empty block for `n` parameters.
    pub fn new(n: usize) -> Self {
        RowBlock {
            n,
            rows: 0,
            jacobian: vec![0.0; STRIDE * n],
            residuals: Vec::new(),
            sums: S::empty(n),
        }
    }

    /// Appends one row: `residual` and its Jacobian entries `row(j)` for j in 0..n.
    #[inline]
    pub fn push(&mut self, residual: f64, row: impl Fn(usize) -> f64) {
        for j in 0..self.n {
            self.jacobian[j * STRIDE + self.rows] = row(j);
        }
        self.residuals.push(residual);
        self.rows += 1;
        if self.rows == ROWS {
            self.fold();
        }
    }

    fn fold(&mut self) {
        let end = self.residuals.len();
        let r = &self.residuals[end - self.rows..end];
        self.sums.add_rows(&self.jacobian, STRIDE, 0..self.rows, r);
        self.rows = 0;
    }

    /// Every row pushed, folded.
    pub fn finish(mut self) -> S {
        if self.rows > 0 {
            self.fold();
        }
        self.sums.finish(self.residuals)
    }
}

/// Adds rows `rows` of the column-major Jacobian `data` (column stride `stride`) with their
/// residuals `r` to the upper triangle of `out.normal` and to `out.gradient`.
fn add_block(
    data: &[f64],
    stride: usize,
    rows: Range<usize>,
    r: &[f64],
    out: &mut NormalEquations,
) {
    let n = out.parameter_count();
    let dot = dot_kernel();
    for p in 0..n {
        let cp = &data[p * stride + rows.start..p * stride + rows.end];
        for q in 0..=p {
            let cq = &data[q * stride + rows.start..q * stride + rows.end];
            out.normal[(q, p)] += dot(cp, cq);
        }
        out.gradient[p] += dot(cp, r);
    }
}

/// The fastest dot product this CPU runs: fused multiply-adds on four lanes where it has AVX2
/// and FMA (about a third of the instructions of the portable form), else [`dot`].
fn dot_kernel() -> fn(&[f64], &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: only returned where the CPU has the features `dot_fma` is compiled for.
        return |a, b| unsafe { dot_fma(a, b) };
    }
    dot
}

/// [`dot`] with AVX2 fused multiply-adds, sixteen independent sums.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn dot_fma(a: &[f64], b: &[f64]) -> f64 {
    use std::arch::x86_64::{
        _mm256_add_pd, _mm256_fmadd_pd, _mm256_loadu_pd, _mm256_setzero_pd, _mm256_storeu_pd,
    };
    let n = a.len().min(b.len());
    let mut acc = [_mm256_setzero_pd(); 4];
    let mut k = 0;
    while k + 16 <= n {
        for (j, acc) in acc.iter_mut().enumerate() {
            // SAFETY: k + 4j + 4 ≤ k + 16 ≤ n: the four entries are within both slices.
            let (x, y) = unsafe {
                (
                    _mm256_loadu_pd(a.as_ptr().add(k + 4 * j)),
                    _mm256_loadu_pd(b.as_ptr().add(k + 4 * j)),
                )
            };
            *acc = _mm256_fmadd_pd(x, y, *acc);
        }
        k += 16;
    }
    let sum = _mm256_add_pd(_mm256_add_pd(acc[0], acc[1]), _mm256_add_pd(acc[2], acc[3]));
    let mut lanes = [0.0; 4];
    // SAFETY: `lanes` holds the four f64 the store writes.
    unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), sum) };
    let tail: f64 = a[k..n].iter().zip(&b[k..n]).map(|(x, y)| x * y).sum();
    lanes.iter().sum::<f64>() + tail
}

/// A dot product with eight independent sums, so that the compiler can vectorise it (about four
/// times faster than a plain sum for columns of 512).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    acc.iter().sum::<f64>() + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dense(m: usize, n: usize) -> Evaluation {
        Evaluation {
            residuals: (0..m).map(|i| ((i * 7) % 13) as f64 - 6.0).collect(),
            jacobian: DMatrix::from_fn(m, n, |i, k| ((i * 31 + k * 17) % 23) as f64 - 11.5),
        }
    }

    fn assert_matches(got: &NormalEquations, e: &Evaluation) {
        let j = &e.jacobian;
        let r = DVector::from_column_slice(&e.residuals);
        let normal = j.tr_mul(j);
        let gradient = j.tr_mul(&r);
        let scale = normal.amax().max(1.0);
        assert!((&got.normal - &normal).amax() <= 1e-12 * scale);
        assert!((&got.gradient - &gradient).amax() <= 1e-12 * gradient.amax().max(1.0));
        assert_eq!(got.normal, got.normal.transpose());
        assert_eq!(got.residuals, e.residuals);
        assert!((got.cost() - 0.5 * r.norm_squared()).abs() <= 1e-12 * r.norm_squared());
    }

    #[test]
    fn dense_form_matches_the_plain_products() {
        // Sizes that leave partial blocks and partial chunks of eight.
        for (m, n) in [(1, 1), (7, 3), (1031, 5), (2 * ROWS + 13, 4)] {
            let e = dense(m, n);
            assert_matches(&NormalEquations::from_evaluation(&e).unwrap(), &e);
        }
    }

    #[test]
    fn the_dot_kernel_is_the_plain_sum() {
        for len in [0, 1, 7, 16, 17, 33, 512] {
            let a: Vec<f64> = (0..len).map(|i| (i as f64 * 0.37).sin()).collect();
            let b: Vec<f64> = (0..len).map(|i| (i as f64 * 1.3).cos()).collect();
            let plain: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            let got = dot_kernel()(&a, &b);
            assert!(
                (got - plain).abs() <= 1e-13 * len as f64,
                "{len}: {got} vs {plain}"
            );
            assert!((dot(&a, &b) - plain).abs() <= 1e-13 * len as f64, "{len}");
        }
    }

    #[test]
    fn a_jacobian_of_the_wrong_height_is_an_error() {
        let mut e = dense(5, 2);
        e.residuals.pop();
        let err = NormalEquations::from_evaluation(&e).unwrap_err();
        assert!(
            err.to_string().contains("5 rows but there are 4 residuals"),
            "{err}"
        );
    }

    #[test]
    fn row_blocks_in_parallel_chunks_match_the_dense_form() {
        // Three rows per item, as a position residual per pose; several chunks.
        let items = 3 * CHUNK_ITEMS + 5;
        let n = 6;
        let e = dense(3 * items, n);
        let got = NormalEquations::accumulate(n, items, |range, block| {
            for i in range {
                for k in 0..3 {
                    let row = 3 * i + k;
                    block.push(e.residuals[row], |j| e.jacobian[(row, j)]);
                }
            }
            Ok(())
        })
        .unwrap();
        assert_matches(&got, &e);
    }

    #[test]
    fn an_error_in_a_chunk_is_the_result() {
        let items = 4 * CHUNK_ITEMS;
        let got = NormalEquations::accumulate(2, items, |range, block| {
            if range.start >= CHUNK_ITEMS {
                return Err(crate::Error::Numerical(format!("chunk at {}", range.start)));
            }
            block.push(1.0, |_| 1.0);
            Ok(())
        });
        // The first failing chunk in item order, whichever core finished first.
        assert!(
            matches!(&got, Err(crate::Error::Numerical(m)) if m == "chunk at 256"),
            "{got:?}"
        );
    }

    #[test]
    fn pushed_rows_follow_the_blocks() {
        let e = dense(40, 3);
        let mut got = NormalEquations::from_evaluation(&Evaluation {
            residuals: e.residuals[..38].to_vec(),
            jacobian: e.jacobian.rows(0, 38).into_owned(),
        })
        .unwrap();
        for i in 38..40 {
            let row: Vec<f64> = e.jacobian.row(i).iter().copied().collect();
            got.push_row(e.residuals[i], &row);
        }
        assert_matches(&got, &e);
    }
}
