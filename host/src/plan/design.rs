//! Optimal experiment design: one orientation per calibration position, chosen from that
//! position's feasible candidates to maximise an observability criterion on the column-scaled
//! position Jacobian of the model's error parameters, by greedy addition and exchange
//! (DETMAX-style). Under `D` and `O1` every candidate swap is scored by the matrix determinant
//! lemma against the inverse information matrix, which an accepted swap updates by
//! Sherman–Morrison–Woodbury: no determinant, factorisation or decomposition per candidate.

use nalgebra::{DMatrix, Matrix3, Matrix6, Matrix6xX, SymmetricEigen};
use robcal_sdk::kinematics::Chain;

use crate::job::Criterion;

impl Criterion {
    /// The criterion of an information matrix M = JᵀJ (r×r) of `rows` Jacobian rows;
    /// −∞ for a singular M under `D` and `O1`.
    pub fn value(self, m: &DMatrix<f64>, rows: usize) -> f64 {
        match self {
            Criterion::D => log_det(m),
            Criterion::O1 => 0.5 * log_det(m) / m.nrows() as f64 - 0.5 * (rows.max(1) as f64).ln(),
            _ => {
                let eig = SymmetricEigen::new(m.clone()).eigenvalues;
                let max = eig.iter().cloned().fold(0.0, f64::max).max(0.0).sqrt();
                let min = eig
                    .iter()
                    .cloned()
                    .fold(f64::INFINITY, f64::min)
                    .max(0.0)
                    .sqrt();
                if max == 0.0 {
                    return 0.0;
                }
                match self {
                    Criterion::O2 => min / max,
                    Criterion::O3 => min,
                    _ => min * min / max,
                }
            }
        }
    }
}

fn log_det(m: &DMatrix<f64>) -> f64 {
    match m.clone().cholesky() {
        Some(c) => 2.0 * c.l().diagonal().iter().map(|d| d.ln()).sum::<f64>(),
        None => f64::NEG_INFINITY,
    }
}

/// The design space: per calibration position, its candidates' scaled, projected position
/// Jacobian blocks (3×r each).
#[derive(Debug, Clone)]
pub struct DesignSpace {
    /// `blocks[position][candidate]`.
    pub blocks: Vec<Vec<DMatrix<f64>>>,
    /// Column scale of every error parameter (1 / norm over the pool).
    pub scale: Vec<f64>,
    /// Basis of the identifiable subspace (n×r, scaled parameters).
    pub basis: DMatrix<f64>,
}

/// The 3×n position Jacobian of the error parameters at model joints `q`, δ = 0.
pub fn position_jacobian(chain: &Chain, q: &[f64]) -> DMatrix<f64> {
    let (_, j) = chain.parameter_jacobian(q, &[]);
    DMatrix::from_iterator(3, j.ncols(), j.rows(0, 3).iter().cloned())
}

impl DesignSpace {
    /// Builds the space from the candidates' joints (`joints[position][candidate]`): columns
    /// scaled to unit norm over the whole pool, then projected on the subspace the pool
    /// identifies (singular values above `guard`, the identification's numerical guard, of the
    /// largest).
    ///
    /// The Jacobians come from one prepared walk; the products are nalgebra's `b * S * basis`
    /// and `Σ (bS)ᵀ(bS)` for S the diagonal scale, operation for operation, without a dense S.
    pub fn new(chain: &Chain, joints: &[Vec<Vec<f64>>], guard: f64) -> DesignSpace {
        let n = chain.error_parameter_count();
        let prepared = chain.prepare(&[]);
        let flat: Vec<&[f64]> = joints.iter().flatten().map(Vec::as_slice).collect();
        let raw: Vec<DMatrix<f64>> = in_halves(&flat, |qs| {
            let mut jacobian = Matrix6xX::zeros(n);
            qs.iter()
                .map(|q| {
                    prepared.parameter_jacobian_into(q, &mut jacobian);
                    DMatrix::from_iterator(3, n, jacobian.rows(0, 3).iter().cloned())
                })
                .collect()
        });
        let mut norms = vec![0.0; n];
        for b in &raw {
            for (c, norm) in norms.iter_mut().enumerate() {
                *norm += b.column(c).norm_squared();
            }
        }
        let scale: Vec<f64> = norms
            .iter()
            .map(|s| if *s > 0.0 { 1.0 / s.sqrt() } else { 0.0 })
            .collect();
        // Each candidate's scaled block and its Gram matrix on both cores; the Gram matrices
        // summed in the pool's order, as one running sum would.
        let scaled: Vec<(DMatrix<f64>, DMatrix<f64>)> = in_halves(&raw, |bs| {
            bs.iter()
                .map(|b| {
                    let bs = scale_columns(b, &scale);
                    let mut gram = DMatrix::zeros(n, n);
                    add_gram(&mut gram, &bs);
                    (bs, gram)
                })
                .collect()
        });
        let mut info = DMatrix::zeros(n, n);
        for (_, gram) in &scaled {
            info += gram;
        }
        let eig = SymmetricEigen::new(info);
        let max = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
        let keep: Vec<usize> = (0..n)
            .filter(|&i| eig.eigenvalues[i] > (guard * guard) * max)
            .collect();
        let basis = eig.eigenvectors.select_columns(&keep);
        let mut projected = in_halves(&scaled, |bs| {
            bs.iter().map(|(bs, _)| product(bs, &basis)).collect()
        })
        .into_iter();
        let blocks = joints
            .iter()
            .map(|c| projected.by_ref().take(c.len()).collect())
            .collect();
        DesignSpace {
            blocks,
            scale,
            basis,
        }
    }

    /// Dimension r of the identifiable subspace.
    pub fn dimension(&self) -> usize {
        self.basis.ncols()
    }

    /// Information matrix of a choice (one candidate index per position).
    pub fn information(&self, choice: &[usize]) -> DMatrix<f64> {
        let r = self.dimension();
        let mut m = DMatrix::zeros(r, r);
        for (blocks, &k) in self.blocks.iter().zip(choice) {
            m += blocks[k].transpose() * &blocks[k];
        }
        m
    }

    /// The criterion of a choice.
    pub fn value(&self, criterion: Criterion, choice: &[usize]) -> f64 {
        criterion.value(&self.information(choice), 3 * choice.len())
    }

    /// The choice maximising `criterion`: greedy D-optimal addition position by position
    /// (regularised while singular), then exchange passes until none improves. Deterministic.
    ///
    /// Under `D` and `O1` a pass scores every candidate swap by the determinant lemma against
    /// M⁻¹ (taken once per pass, updated by Woodbury on each accepted swap); under `O2`–`O4`
    /// each candidate's criterion comes from its own eigenvalues. The same choice as
    /// [`DesignSpace::select_recomputing`] but for ties within rounding.
    pub fn select(&self, criterion: Criterion) -> Vec<usize> {
        self.exchange(criterion, true)
    }

    /// [`DesignSpace::select`] with every candidate's criterion computed from its own
    /// information matrix: an inverse of the information without the position's block per
    /// position under `D`, a Cholesky factorisation per candidate under `O1`. The
    /// straightforward exchange, kept to check the fast one against.
    pub fn select_recomputing(&self, criterion: Criterion) -> Vec<usize> {
        self.exchange(criterion, false)
    }

    fn exchange(&self, criterion: Criterion, by_lemma: bool) -> Vec<usize> {
        let r = self.dimension();
        let total: f64 = self.blocks.iter().flatten().map(|b| b.norm_squared()).sum();
        let ridge = 1e-9 * total.max(1e-300) / r.max(1) as f64;
        let mut m = DMatrix::identity(r, r) * ridge;
        let mut choice = Vec::with_capacity(self.blocks.len());
        for blocks in &self.blocks {
            let best = if by_lemma {
                greedy_best(blocks, &m)
            } else {
                best_of(blocks, &m, Criterion::D, 3)
            };
            m += blocks[best].transpose() * &blocks[best];
            choice.push(best);
        }
        m -= DMatrix::identity(r, r) * ridge;
        let rows = 3 * choice.len();
        let mut current = criterion.value(&m, rows);
        let by_lemma = by_lemma && matches!(criterion, Criterion::D | Criterion::O1);
        // Each pass costs an eigen decomposition per candidate under O2–O4: fewer of them.
        let passes = if matches!(criterion, Criterion::D | Criterion::O1) {
            20
        } else {
            4
        };
        for _pass in 0..passes {
            let mut improved = false;
            // M⁻¹ afresh once per pass, so that rounding in its updates does not build up.
            let mut inverse = by_lemma
                .then(|| m.clone().cholesky().map(|c| c.inverse()))
                .flatten();
            for (i, blocks) in self.blocks.iter().enumerate() {
                let current_block = &blocks[choice[i]];
                let scored = inverse
                    .as_ref()
                    .and_then(|inv| SwapScores::new(inv, current_block))
                    .map(|scores| scores.best(blocks));
                let without = || &m - current_block.transpose() * current_block;
                let (best, capacitance) = match scored {
                    Some((best, k)) => (best, Some(k)),
                    None => (best_of(blocks, &without(), criterion, rows), None),
                };
                if best == choice[i] {
                    continue;
                }
                let with = &without() + blocks[best].transpose() * &blocks[best];
                let value = criterion.value(&with, rows);
                if value > current + 1e-12 * current.abs().max(1e-12) {
                    match (inverse.as_mut(), capacitance) {
                        (Some(inv), Some(k)) => {
                            woodbury_swap(inv, &blocks[best], current_block, &k)
                        }
                        // Scored the straightforward way (M − CᵀC singular): M⁻¹ afresh.
                        (Some(_), None) => inverse = with.clone().cholesky().map(|c| c.inverse()),
                        (None, _) => {}
                    }
                    choice[i] = best;
                    m = with;
                    current = value;
                    improved = true;
                }
            }
            if !improved {
                break;
            }
        }
        choice
    }
}

/// `f` of the first and second halves of `items` on two threads when there are two cores,
/// concatenated in order: each result is a function of its item alone.
fn in_halves<T: Sync, U: Send>(items: &[T], f: impl Fn(&[T]) -> Vec<U> + Sync) -> Vec<U> {
    static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    let cores = *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |c| c.get()));
    if cores < 2 || items.len() < 64 {
        return f(items);
    }
    let (first, second) = items.split_at(items.len() / 2);
    std::thread::scope(|scope| {
        let other = scope.spawn(|| f(second));
        let mut out = f(first);
        out.extend(
            other
                .join()
                .unwrap_or_else(|p| std::panic::resume_unwind(p)),
        );
        out
    })
}

/// `b` (3×n) with column c scaled by `scale[c]`: nalgebra's `b * S` for the diagonal S, whose
/// every entry sums n products of which n − 1 are zeros: the one product, or when that is zero
/// the sum of the zeros (its sign).
fn scale_columns(b: &DMatrix<f64>, scale: &[f64]) -> DMatrix<f64> {
    let n = b.ncols();
    DMatrix::from_fn(3, n, |i, c| {
        let p = b[(i, c)] * scale[c];
        if p != 0.0 {
            return p;
        }
        let term = |k: usize| b[(i, k)] * if k == c { scale[c] } else { 0.0 };
        (1..n).fold(term(0), |sum, k| term(k) + sum)
    })
}

/// `info += bᵀ b` for a 3×n `b`, as nalgebra forms `b.transpose() * b` (a sum over the three
/// rows, in order) and adds it.
fn add_gram(info: &mut DMatrix<f64>, b: &DMatrix<f64>) {
    let n = b.ncols();
    let bs = b.as_slice();
    let out = info.as_mut_slice();
    for j in 0..n {
        let (b0, b1, b2) = (bs[3 * j], bs[3 * j + 1], bs[3 * j + 2]);
        for i in 0..n {
            let p = bs[3 * i] * b0;
            let p = bs[3 * i + 1] * b1 + p;
            let p = bs[3 * i + 2] * b2 + p;
            out[j * n + i] += p;
        }
    }
}

/// `a * b` for a 3×n `a` and an n×m `b`, as nalgebra's product sums it (over n, in order).
/// Four output columns at a time: twelve independent sums.
fn product(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let (n, m) = (a.ncols(), b.ncols());
    let mut out = DMatrix::zeros(3, m);
    if n == 0 {
        return out;
    }
    let (a, bs) = (a.as_slice(), b.as_slice());
    let mut b_columns = bs.chunks_exact(n);
    for out4 in out.as_mut_slice().chunks_mut(12) {
        let cols = out4.len() / 3;
        let mut bj = [&bs[..0]; 4];
        for slot in bj.iter_mut().take(cols) {
            *slot = b_columns
                .next()
                .expect("one column of b per column of the product");
        }
        let mut acc = [[0.0f64; 3]; 4];
        for (c, acc) in acc.iter_mut().enumerate().take(cols) {
            for (i, v) in acc.iter_mut().enumerate() {
                *v = a[i] * bj[c][0];
            }
        }
        for (k, ak) in a.chunks_exact(3).enumerate().skip(1) {
            for (c, acc) in acc.iter_mut().enumerate().take(cols) {
                let bk = bj[c][k];
                for (v, &x) in acc.iter_mut().zip(ak) {
                    *v += x * bk;
                }
            }
        }
        for (o, acc) in out4.chunks_exact_mut(3).zip(&acc) {
            o.copy_from_slice(acc);
        }
    }
    out
}

/// The 3×3 `b * inverse * bᵀ` (`inverse` r×r, symmetric) as nalgebra's two products give it.
fn sandwich(b: &DMatrix<f64>, inverse: &DMatrix<f64>) -> Matrix3<f64> {
    let bm = product(b, inverse);
    gram3(&bm, b)
}

/// The 3×3 `x yᵀ` of two 3×r blocks, summed over r in order.
fn gram3(x: &DMatrix<f64>, y: &DMatrix<f64>) -> Matrix3<f64> {
    let r = x.ncols();
    let (xs, ys) = (x.as_slice(), y.as_slice());
    Matrix3::from_fn(|i, j| {
        (1..r).fold(xs[i] * ys[j], |sum, k| xs[3 * k + i] * ys[3 * k + j] + sum)
    })
}

/// The candidate of the greedy addition maximising det(M + BᵀB): by the determinant lemma,
/// det M · det(I + B M⁻¹ Bᵀ), with the operations of [`best_of`]'s (so the same choice).
fn greedy_best(blocks: &[DMatrix<f64>], m: &DMatrix<f64>) -> usize {
    let Some(chol) = m.clone().cholesky() else {
        return best_of(blocks, m, Criterion::D, 3);
    };
    let inverse = chol.inverse();
    let mut best = (0, f64::NEG_INFINITY);
    for (k, b) in blocks.iter().enumerate() {
        let v = determinant3(&(Matrix3::identity() + sandwich(b, &inverse)));
        if v > best.1 {
            best = (k, v);
        }
    }
    best.0
}

/// nalgebra's 3×3 determinant, by the same cofactor expansion.
fn determinant3(m: &Matrix3<f64>) -> f64 {
    let minor_m12_m23 = m[(1, 1)] * m[(2, 2)] - m[(2, 1)] * m[(1, 2)];
    let minor_m11_m23 = m[(1, 0)] * m[(2, 2)] - m[(2, 0)] * m[(1, 2)];
    let minor_m11_m22 = m[(1, 0)] * m[(2, 1)] - m[(2, 0)] * m[(1, 1)];
    m[(0, 0)] * minor_m12_m23 - m[(0, 1)] * minor_m11_m23 + m[(0, 2)] * minor_m11_m22
}

/// Swaps of one position's block C for a candidate B, scored against M⁻¹: by the determinant
/// lemma det(M − CᵀC + BᵀB) / det M = det K, K = I₆ + [B; −C] M⁻¹ [Bᵀ Cᵀ].
struct SwapScores<'a> {
    inverse: &'a DMatrix<f64>,
    current: &'a DMatrix<f64>,
    /// C M⁻¹ (3×r).
    gc: DMatrix<f64>,
    /// I − C M⁻¹ Cᵀ.
    lower_right: Matrix3<f64>,
}

impl<'a> SwapScores<'a> {
    /// `None` when M − CᵀC is singular (I − C M⁻¹ Cᵀ not positive definite): the lemma's
    /// ratios then say nothing of which candidate makes it regular.
    fn new(inverse: &'a DMatrix<f64>, current: &'a DMatrix<f64>) -> Option<SwapScores<'a>> {
        let gc = product(current, inverse);
        let lower_right = Matrix3::identity() - gram3(&gc, current);
        lower_right.cholesky()?;
        Some(SwapScores {
            inverse,
            current,
            gc,
            lower_right,
        })
    }

    /// K of the swap for `b`.
    fn capacitance(&self, b: &DMatrix<f64>) -> Matrix6<f64> {
        let gb = product(b, self.inverse);
        let mut k = Matrix6::identity();
        k.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() + gram3(&gb, b)));
        k.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&gram3(&gb, self.current));
        k.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&-gram3(&self.gc, b));
        k.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.lower_right);
        k
    }

    /// The candidate with the largest det K (the first on ties), and its K.
    fn best(&self, blocks: &[DMatrix<f64>]) -> (usize, Matrix6<f64>) {
        let mut best = (0, f64::NEG_INFINITY, Matrix6::identity());
        for (k, b) in blocks.iter().enumerate() {
            let capacitance = self.capacitance(b);
            let v = capacitance.determinant();
            if v > best.1 {
                best = (k, v, capacitance);
            }
        }
        (best.0, best.2)
    }
}

/// M⁻¹ after swapping block `c` for `b` (M' = M + U Vᵀ, U = [Bᵀ Cᵀ], V = [Bᵀ −Cᵀ]), by
/// Woodbury: M'⁻¹ = M⁻¹ − M⁻¹U K⁻¹ Vᵀ M⁻¹ with K the swap's capacitance I + Vᵀ M⁻¹ U.
fn woodbury_swap(
    inverse: &mut DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    capacitance: &Matrix6<f64>,
) {
    let Some(k_inv) = capacitance.try_inverse() else {
        // A swap the lemma scored as an improvement has det K > 1: K is regular.
        return;
    };
    let r = inverse.nrows();
    // Vᵀ M⁻¹ = [B M⁻¹; −C M⁻¹] and M⁻¹ U = (U'ᵀ M⁻¹)ᵀ with U' = [Bᵀ Cᵀ] (M⁻¹ symmetric).
    let (gb, gc) = (b * &*inverse, c * &*inverse);
    let mut left = DMatrix::zeros(6, r);
    left.rows_mut(0, 3).copy_from(&gb);
    left.rows_mut(3, 3).copy_from(&gc);
    let mut right = left.clone();
    right.rows_mut(3, 3).neg_mut();
    *inverse -= left.transpose() * (k_inv * right);
}

/// The candidate whose block added to `m` maximises `criterion` (the first on ties). Under
/// `D` with a regular `m`, by the determinant lemma: det(M + BᵀB) = det M · det(I + B M⁻¹ Bᵀ),
/// a 3×3 determinant per candidate.
fn best_of(blocks: &[DMatrix<f64>], m: &DMatrix<f64>, criterion: Criterion, rows: usize) -> usize {
    if criterion == Criterion::D
        && let Some(chol) = m.clone().cholesky()
    {
        let inverse = chol.inverse();
        let mut best = (0, f64::NEG_INFINITY);
        for (k, b) in blocks.iter().enumerate() {
            let small = DMatrix::identity(b.nrows(), b.nrows()) + b * &inverse * b.transpose();
            let v = small.determinant();
            if v > best.1 {
                best = (k, v);
            }
        }
        return best.0;
    }
    let mut best = (0, f64::NEG_INFINITY);
    for (k, b) in blocks.iter().enumerate() {
        let v = criterion.value(&(m + b.transpose() * b), rows);
        if v > best.1 {
            best = (k, v);
        }
    }
    best.0
}

#[cfg(test)]
mod tests {
    use nalgebra::DVector;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::identification::options::DEFAULT_MIN_SINGULAR_RATIO as IDENTIFIABLE_RATIO;
    use crate::test_support::irb2000_path;

    /// A pool of `positions` × `per_position` random joint vectors inside the limits.
    fn pool(chain: &Chain, positions: usize, per_position: usize, seed: u64) -> Vec<Vec<Vec<f64>>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let limits = chain.joint_limits();
        (0..positions)
            .map(|_| {
                (0..per_position)
                    .map(|_| {
                        limits
                            .iter()
                            .map(|&(lo, hi)| rng.random_range(lo..hi))
                            .collect()
                    })
                    .collect()
            })
            .collect()
    }

    /// The space is the one nalgebra's dense products give, bit for bit: the chain's own
    /// Jacobian, `b * S * basis` with S the dense diagonal scale, `Σ (bS)ᵀ(bS)`.
    #[test]
    fn design_space_is_the_dense_products_bit_for_bit() {
        let model = crate::io::load_robot(&irb2000_path()).unwrap();
        let chain = model.chain();
        let joints = pool(chain, 12, 15, 3);
        let space = DesignSpace::new(chain, &joints, IDENTIFIABLE_RATIO);
        let raw: Vec<Vec<DMatrix<f64>>> = joints
            .iter()
            .map(|c| c.iter().map(|q| position_jacobian(chain, q)).collect())
            .collect();
        let s = DMatrix::from_diagonal(&DVector::from_vec(space.scale.clone()));
        let mut info = DMatrix::zeros(s.nrows(), s.nrows());
        for b in raw.iter().flatten() {
            let bs = b * &s;
            info += bs.transpose() * bs;
        }
        let eig = SymmetricEigen::new(info);
        let max = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
        let keep: Vec<usize> = (0..s.nrows())
            .filter(|&i| eig.eigenvalues[i] > (IDENTIFIABLE_RATIO * IDENTIFIABLE_RATIO) * max)
            .collect();
        assert_eq!(space.basis, eig.eigenvectors.select_columns(&keep));
        for (fast, raw) in space.blocks.iter().flatten().zip(raw.iter().flatten()) {
            assert_eq!(*fast, raw * &s * &space.basis);
        }
    }

    /// The greedy addition's lemma is `best_of`'s, value for value.
    #[test]
    fn greedy_lemma_is_best_ofs_bit_for_bit() {
        let model = crate::io::load_robot(&irb2000_path()).unwrap();
        let space = DesignSpace::new(
            model.chain(),
            &pool(model.chain(), 6, 20, 4),
            IDENTIFIABLE_RATIO,
        );
        let r = space.dimension();
        let mut m = DMatrix::identity(r, r) * 1e-3;
        for blocks in &space.blocks {
            let inverse = m.clone().cholesky().unwrap().inverse();
            for b in blocks {
                let small = DMatrix::identity(3, 3) + b * &inverse * b.transpose();
                let fast = Matrix3::identity() + sandwich(b, &inverse);
                assert_eq!(fast.as_slice(), small.as_slice());
                assert_eq!(determinant3(&fast), small.determinant());
            }
            assert_eq!(
                greedy_best(blocks, &m),
                best_of(blocks, &m, Criterion::D, 3)
            );
            m += blocks[0].transpose() * &blocks[0];
        }
    }

    /// Scored by the lemma and updated by Woodbury, the exchange makes the choices of the
    /// straightforward one, on pools of several seeds and sizes, under `D` and `O1`; and each
    /// swap's det K is the ratio of the two information matrices' determinants.
    #[test]
    fn lemma_exchange_chooses_as_the_straightforward_one() {
        let model = crate::io::load_robot(&irb2000_path()).unwrap();
        let chain = model.chain();
        let mut swaps = 0;
        for (seed, positions, per_position) in [(1, 27, 20), (2, 12, 45), (3, 27, 8), (4, 10, 30)] {
            let space = DesignSpace::new(
                chain,
                &pool(chain, positions, per_position, seed),
                IDENTIFIABLE_RATIO,
            );
            for criterion in [Criterion::D, Criterion::O1] {
                let fast = space.select(criterion);
                assert_eq!(
                    fast,
                    space.select_recomputing(criterion),
                    "seed {seed} {criterion:?}"
                );
            }
            let start = vec![0; positions];
            let chosen = space.select(Criterion::D);
            swaps += usize::from(chosen != start);
            let m = space.information(&chosen);
            let inverse = m.clone().cholesky().unwrap().inverse();
            let scores = SwapScores::new(&inverse, &space.blocks[0][chosen[0]]).unwrap();
            for k in 0..per_position.min(6) {
                let mut swapped = chosen.clone();
                swapped[0] = k;
                let ratio = (space.value(Criterion::D, &swapped)
                    - space.value(Criterion::D, &chosen))
                .exp();
                let det = scores.capacitance(&space.blocks[0][k]).determinant();
                assert!((det - ratio).abs() < 1e-9 * ratio, "{det} vs {ratio}");
            }
        }
        assert_eq!(
            swaps, 4,
            "every pool's choice moved from the first candidates"
        );
    }
}
