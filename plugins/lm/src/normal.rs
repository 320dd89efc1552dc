//! The normal matrix JᵀJ of a tall Jacobian, the solver's largest cost per iteration.

use nalgebra::DMatrix;

/// Rows per block: the block's n columns (n·ROWS·8 bytes, 100 kB for 25 parameters) stay in
/// the cache while all n(n+1)/2 column products are accumulated over it.
const ROWS: usize = 512;

/// JᵀJ for the m × n `jacobian`: only the upper triangle is computed and mirrored, each
/// product with eight independent sums so that the compiler can vectorise it (a plain
/// `tr_mul` is about four times slower for 30 000 × 25).
pub(crate) fn normal_matrix(jacobian: &DMatrix<f64>) -> DMatrix<f64> {
    let (m, n) = jacobian.shape();
    let data = jacobian.as_slice();
    let mut a = DMatrix::zeros(n, n);
    let mut start = 0;
    while start < m {
        let end = (start + ROWS).min(m);
        for p in 0..n {
            let cp = &data[p * m + start..p * m + end];
            for q in 0..=p {
                let cq = &data[q * m + start..q * m + end];
                a[(q, p)] += dot(cp, cq);
            }
        }
        start = end;
    }
    for p in 0..n {
        for q in 0..p {
            a[(p, q)] = a[(q, p)];
        }
    }
    a
}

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

    #[test]
    fn matches_the_plain_product() {
        // Sizes that leave partial blocks and partial chunks.
        for (m, n) in [(1, 1), (7, 3), (1031, 5), (2 * ROWS + 13, 4)] {
            let j = DMatrix::from_fn(m, n, |i, k| ((i * 31 + k * 17) % 23) as f64 - 11.5);
            let expected = j.tr_mul(&j);
            let got = normal_matrix(&j);
            assert!(
                (&got - &expected).amax() <= 1e-12 * expected.amax(),
                "{m}×{n}"
            );
            assert_eq!(got, got.transpose());
        }
    }
}
