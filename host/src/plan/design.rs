//! Optimal experiment design: one orientation per calibration position, chosen from that
//! position's feasible candidates to maximise an observability criterion on the column-scaled
//! position Jacobian of the model's error parameters, by greedy addition and exchange
//! (DETMAX-style).

use nalgebra::{DMatrix, SymmetricEigen};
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
    pub fn new(chain: &Chain, joints: &[Vec<Vec<f64>>], guard: f64) -> DesignSpace {
        let raw: Vec<Vec<DMatrix<f64>>> = joints
            .iter()
            .map(|c| c.iter().map(|q| position_jacobian(chain, q)).collect())
            .collect();
        let n = chain.error_parameter_count();
        let mut norms = vec![0.0; n];
        for b in raw.iter().flatten() {
            for (c, norm) in norms.iter_mut().enumerate() {
                *norm += b.column(c).norm_squared();
            }
        }
        let scale: Vec<f64> = norms
            .iter()
            .map(|s| if *s > 0.0 { 1.0 / s.sqrt() } else { 0.0 })
            .collect();
        let s = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(scale.clone()));
        let mut info = DMatrix::zeros(n, n);
        for b in raw.iter().flatten() {
            let bs = b * &s;
            info += bs.transpose() * bs;
        }
        let eig = SymmetricEigen::new(info);
        let max = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
        let keep: Vec<usize> = (0..n)
            .filter(|&i| eig.eigenvalues[i] > (guard * guard) * max)
            .collect();
        let basis = eig.eigenvectors.select_columns(&keep);
        let blocks = raw
            .iter()
            .map(|c| c.iter().map(|b| b * &s * &basis).collect())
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
    pub fn select(&self, criterion: Criterion) -> Vec<usize> {
        let r = self.dimension();
        let total: f64 = self.blocks.iter().flatten().map(|b| b.norm_squared()).sum();
        let ridge = 1e-9 * total.max(1e-300) / r.max(1) as f64;
        let mut m = DMatrix::identity(r, r) * ridge;
        let mut choice = Vec::with_capacity(self.blocks.len());
        for blocks in &self.blocks {
            let best = best_of(blocks, &m, Criterion::D, 3);
            m += blocks[best].transpose() * &blocks[best];
            choice.push(best);
        }
        m -= DMatrix::identity(r, r) * ridge;
        let rows = 3 * choice.len();
        let mut current = criterion.value(&m, rows);
        // Each pass costs an eigen decomposition per candidate under O2–O4: fewer of them.
        let passes = if matches!(criterion, Criterion::D | Criterion::O1) {
            20
        } else {
            4
        };
        for _pass in 0..passes {
            let mut improved = false;
            for (i, blocks) in self.blocks.iter().enumerate() {
                let without = &m - blocks[choice[i]].transpose() * &blocks[choice[i]];
                let best = best_of(blocks, &without, criterion, rows);
                let with = &without + blocks[best].transpose() * &blocks[best];
                let value = criterion.value(&with, rows);
                if best != choice[i] && value > current + 1e-12 * current.abs().max(1e-12) {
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
