//! Identifiability of error parameters from a stacked Jacobian: singular values, numerical
//! rank, observability indices and the groups of parameters the data cannot tell apart.

use nalgebra::DMatrix;
use serde::Serialize;

/// What the singular value decomposition of a stacked identification Jacobian says.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Identifiability {
    /// Singular values, largest first (units of the Jacobian: mm per mm or per rad).
    pub singular_values: Vec<f64>,
    /// Numerical rank: singular values above `σmax · max(m, n) · ε`.
    pub rank: usize,
    /// Number of parameters n (columns).
    pub parameters: usize,
    /// σmax / σmin (infinite when rank-deficient).
    pub condition_number: f64,
    /// O1 = (∏σ)^(1/n) / √m.
    pub o1: f64,
    /// O2 = σmin / σmax, the inverse condition number.
    pub o2: f64,
    /// O3 = σmin.
    pub o3: f64,
    /// O4 = σmin² / σmax, the noise amplification index.
    pub o4: f64,
    /// Groups of parameter names that move the TCP in linearly dependent ways (each group
    /// touches the null space together); empty when the rank is full.
    pub groups: Vec<Vec<String>>,
    /// Parameters [`minimal_set`] drops: one per null-space dimension (n − rank names).
    pub unidentifiable: Vec<String>,
}

/// A parameter belongs to the null space when its squared component in the null-space
/// projector exceeds this (of 1 for a parameter wholly in the null space).
const NULL_SPACE_SHARE: f64 = 1e-6;

/// Tolerance for the numerical rank of a matrix with singular values `sv` (largest first)
/// and `rows` rows: the usual `σmax · max(m, n) · ε`.
fn rank_tolerance(sv: &[f64], rows: usize) -> f64 {
    let n = sv.len();
    sv.first().copied().unwrap_or(0.0) * rows.max(n) as f64 * f64::EPSILON
}

/// Reduces the m×n Jacobian to its n×n triangular factor R (same singular values and null
/// space as J), so that the SVDs below are small whatever the number of poses.
fn reduce(jacobian: &DMatrix<f64>) -> DMatrix<f64> {
    if jacobian.iter().any(|v| !v.is_finite()) {
        // Householder QR of non-finite data is meaningless; [`svd`] reads it as zero.
        return DMatrix::zeros(jacobian.ncols(), jacobian.ncols());
    }
    if jacobian.nrows() > jacobian.ncols() {
        jacobian.clone().qr().r()
    } else {
        jacobian.clone()
    }
}

/// Iteration cap of every SVD here: nalgebra's default (0) iterates until convergence, which
/// never comes for some non-finite or badly scaled matrices.
const SVD_MAX_ITERATIONS: usize = 1000;

/// Singular values (descending) and the right singular vectors (columns of V, same order).
/// A matrix with a non-finite entry, or one whose SVD does not converge within
/// [`SVD_MAX_ITERATIONS`], is treated as the zero matrix: nothing is identifiable from it.
fn svd(matrix: &DMatrix<f64>) -> (Vec<f64>, DMatrix<f64>) {
    let n = matrix.ncols();
    let zero = || (vec![0.0; n], DMatrix::identity(n, n));
    if matrix.iter().any(|v| !v.is_finite()) {
        return zero();
    }
    // A square copy so that V has all n columns even when the matrix has fewer rows.
    let mut square = DMatrix::zeros(n.max(matrix.nrows()), n);
    square.rows_mut(0, matrix.nrows()).copy_from(matrix);
    let Some(svd) =
        nalgebra::linalg::SVD::try_new(square, false, true, f64::EPSILON, SVD_MAX_ITERATIONS)
    else {
        return zero();
    };
    let Some(v_t) = svd.v_t else {
        return zero();
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    let values = order.iter().map(|&i| svd.singular_values[i]).collect();
    let mut v = DMatrix::zeros(n, n);
    for (col, &i) in order.iter().enumerate() {
        v.set_column(col, &v_t.row(i).transpose());
    }
    (values, v)
}

/// Analyses a stacked Jacobian (m rows of ∂residual, one column per parameter, named by
/// `names`).
///
/// # Panics
/// When `names.len()` differs from the number of columns.
pub fn analyze(jacobian: &DMatrix<f64>, names: &[String]) -> Identifiability {
    let (_, dropped) = minimal_set(jacobian, names);
    summarise(reduce(jacobian), jacobian.nrows(), names, 0.0, dropped)
}

/// The SVD summary of an n×n reduced Jacobian (`rows` rows originally); singular values below
/// the numerical tolerance or `relative_tolerance · σmax` count as zero.
fn summarise(
    reduced: DMatrix<f64>,
    rows: usize,
    names: &[String],
    relative_tolerance: f64,
    dropped: Vec<String>,
) -> Identifiability {
    let (m, n) = (rows, reduced.ncols());
    assert_eq!(
        names.len(),
        n,
        "{} names for {n} Jacobian columns",
        names.len()
    );
    let (sv, v) = svd(&reduced);
    let smax = sv.first().copied().unwrap_or(0.0);
    let smin = sv.last().copied().unwrap_or(0.0);
    let tol = rank_tolerance(&sv, m).max(relative_tolerance * smax);
    let rank = sv.iter().filter(|&&s| s > tol).count();
    let o1 = if n == 0 || m == 0 {
        0.0
    } else {
        // Geometric mean through logs: the product of 25 singular values overflows easily.
        (sv.iter()
            .map(|s| s.max(f64::MIN_POSITIVE).ln())
            .sum::<f64>()
            / n as f64)
            .exp()
            / (m as f64).sqrt()
    };
    Identifiability {
        rank,
        parameters: n,
        condition_number: if rank < n || smin == 0.0 {
            f64::INFINITY
        } else {
            smax / smin
        },
        o1,
        o2: if smax > 0.0 { smin / smax } else { 0.0 },
        o3: smin,
        o4: if smax > 0.0 { smin * smin / smax } else { 0.0 },
        groups: null_space_groups(&v, rank, names),
        unidentifiable: dropped,
        singular_values: sv,
    }
}

/// [`analyze`] at the precision of real data: the columns are scaled to unit norm (so mm and
/// rad parameters count alike) and singular values below `relative_tolerance · σmax` count as
/// zero, as in [`minimal_set_with_tolerance`]. The rank is then the number of directions the
/// data can determine, and the groups name the parameters of every direction they cannot.
///
/// # Panics
/// When `names.len()` differs from the number of columns.
pub fn analyze_with_tolerance(
    jacobian: &DMatrix<f64>,
    names: &[String],
    relative_tolerance: f64,
) -> Identifiability {
    analyze_factor(jacobian, jacobian.nrows(), names, relative_tolerance)
}

/// [`analyze_with_tolerance`] of a Jacobian of `rows` rows given by its triangular factor R
/// (or by any matrix with J's singular values, right singular vectors and column norms): the
/// observability index O1 divides by √rows.
///
/// # Panics
/// When `names.len()` differs from the number of columns.
pub fn analyze_factor(
    factor: &DMatrix<f64>,
    rows: usize,
    names: &[String],
    relative_tolerance: f64,
) -> Identifiability {
    let jacobian = factor;
    let mut scaled = reduce(jacobian);
    for mut c in scaled.column_iter_mut() {
        let norm = c.norm();
        if norm > 0.0 {
            c /= norm;
        }
    }
    let (_, dropped) = minimal_set_with_tolerance(jacobian, names, relative_tolerance);
    summarise(scaled, rows, names, relative_tolerance, dropped)
}

/// Groups the parameters by the null space spanned by the columns `rank..n` of V: the
/// projector P = N·Nᵀ does not depend on which basis of the null space the SVD returned;
/// parameters i, j are in one group when P_ij is significant.
fn null_space_groups(v: &DMatrix<f64>, rank: usize, names: &[String]) -> Vec<Vec<String>> {
    let n = v.ncols();
    if rank >= n {
        return Vec::new();
    }
    let null = v.columns(rank, n - rank);
    let p = null * null.transpose();
    let involved: Vec<usize> = (0..n).filter(|&i| p[(i, i)] > NULL_SPACE_SHARE).collect();
    // Union–find over the involved parameters.
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for (a, &i) in involved.iter().enumerate() {
        for &j in &involved[a + 1..] {
            if p[(i, j)].powi(2) > NULL_SPACE_SHARE * p[(i, i)] * p[(j, j)] {
                let (ri, rj) = (root(&mut parent, i), root(&mut parent, j));
                parent[ri.max(rj)] = ri.min(rj);
            }
        }
    }
    let mut groups: Vec<Vec<String>> = Vec::new();
    let mut group_of_root: Vec<Option<usize>> = vec![None; n];
    for &i in &involved {
        let r = root(&mut parent, i);
        let g = *group_of_root[r].get_or_insert_with(|| {
            groups.push(Vec::new());
            groups.len() - 1
        });
        groups[g].push(names[i].clone());
    }
    groups
}

/// A minimal identifiable set: walks the parameters in order and keeps each one that raises
/// the rank of those kept so far (columns scaled to unit norm, so mm and rad columns are
/// treated alike). Returns the kept column indices and the names of the dropped parameters.
/// Earlier parameters win, so in a chain-ordered δ the base-side member of a group is kept.
///
/// # Panics
/// When `names.len()` differs from the number of columns.
pub fn minimal_set(jacobian: &DMatrix<f64>, names: &[String]) -> (Vec<usize>, Vec<String>) {
    minimal_set_with_tolerance(jacobian, names, 0.0)
}

/// [`minimal_set`] with a floor on the relative singular value a kept parameter must add:
/// a parameter is dropped when, with the columns scaled to unit norm, the smallest singular
/// value of the kept set would fall below `relative_tolerance` (or the numerical rank
/// tolerance, if larger). Noise in the data is amplified by about the inverse of that value
/// along the weakest direction, so a floor such as 1e-4 keeps only directions the data can
/// actually determine.
///
/// # Panics
/// When `names.len()` differs from the number of columns.
pub fn minimal_set_with_tolerance(
    jacobian: &DMatrix<f64>,
    names: &[String],
    relative_tolerance: f64,
) -> (Vec<usize>, Vec<String>) {
    let (m, n) = jacobian.shape();
    assert_eq!(
        names.len(),
        n,
        "{} names for {n} Jacobian columns",
        names.len()
    );
    let mut scaled = reduce(jacobian);
    for mut c in scaled.column_iter_mut() {
        let norm = c.norm();
        if norm > 0.0 {
            c /= norm;
        }
    }
    let full_sv = svd(&scaled).0;
    let largest = full_sv.first().copied().unwrap_or(0.0);
    let tol = rank_tolerance(&full_sv, m)
        .max(1e-10)
        .max(relative_tolerance * largest);
    let mut kept: Vec<usize> = Vec::new();
    let mut dropped = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let mut trial = kept.clone();
        trial.push(i);
        let sub = scaled.select_columns(&trial);
        let sv = svd(&sub).0;
        if sv.iter().filter(|&&s| s > tol).count() == trial.len() {
            kept = trial;
        } else {
            dropped.push(name.clone());
        }
    }
    (kept, dropped)
}
