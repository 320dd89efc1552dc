//! Parameter statistics at a least-squares solution: covariance, standard errors and which
//! parameters the data identify.
//!
//! With J the m × n Jacobian of the residuals at the solution and r the residuals,
//! σ̂² = ‖r‖² / (m − rank), Cov = σ̂² (JᵀJ)⁺ and the standard error of parameter i is
//! √Cov_ii (in the parameter's own unit, mm or rad). (JᵀJ)⁺ = V Σ⁻² Vᵀ is built from the SVD of
//! J itself, not of JᵀJ, so the condition number is not squared; singular values below
//! `rank_tolerance · σ_max` count as zero.
//!
//! A parameter is *identifiable* when its unit vector eᵢ lies in the row space of J, i.e. when
//! the numerical null space has no component along it. Two parameters that always enter as a
//! sum (the robot model's `B.Tz` and `1.Tz`) share a null direction and both are flagged; their
//! standard errors are then those of the minimum-norm split and mean little on their own.

use nalgebra::{DMatrix, DVector};

use crate::{Error, Result};

/// Default relative tolerance on singular values for the numerical rank (σ < 1e-10 · σ_max
/// counts as zero: such a direction would amplify noise by more than 10¹⁰).
pub const DEFAULT_RANK_TOLERANCE: f64 = 1e-10;

/// Largest null-space component eᵢ may have and still count as identifiable.
pub const IDENTIFIABILITY_TOLERANCE: f64 = 1e-6;

/// Statistics of the parameters at a solution (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterStatistics {
    /// Residual standard deviation σ̂ (units of the residuals, mm).
    pub sigma: f64,
    /// Numerical rank of J.
    pub rank: usize,
    /// Degrees of freedom m − rank.
    pub degrees_of_freedom: usize,
    /// Singular values of J, descending (length min(m, n)).
    pub singular_values: Vec<f64>,
    /// Covariance σ̂² (JᵀJ)⁺, n × n (parameter units squared).
    pub covariance: DMatrix<f64>,
    /// Standard error of each parameter, √Cov_ii (parameter units: mm or rad).
    pub standard_errors: Vec<f64>,
    /// Whether each parameter is separately identifiable (outside the numerical null space).
    pub identifiable: Vec<bool>,
    /// Orthonormal basis of the numerical null space, n × (n − rank), one direction per column.
    pub null_space: DMatrix<f64>,
}

impl ParameterStatistics {
    /// Statistics with [`DEFAULT_RANK_TOLERANCE`].
    pub fn new(jacobian: &DMatrix<f64>, residuals: &[f64]) -> Result<Self> {
        Self::with_tolerance(jacobian, residuals, DEFAULT_RANK_TOLERANCE)
    }

    /// Statistics with singular values below `rank_tolerance · σ_max` counted as zero.
    ///
    /// Errors: dimensions that do not match, non-finite entries, no degrees of freedom left
    /// (m ≤ rank), or an SVD that does not converge.
    pub fn with_tolerance(
        jacobian: &DMatrix<f64>,
        residuals: &[f64],
        rank_tolerance: f64,
    ) -> Result<Self> {
        let (m, n) = jacobian.shape();
        if residuals.len() != m {
            return Err(Error::Invalid(format!(
                "parameter statistics: {} residuals for a Jacobian of {m} rows",
                residuals.len()
            )));
        }
        if n == 0 || m == 0 {
            return Err(Error::Invalid(format!(
                "parameter statistics: empty Jacobian ({m} × {n})"
            )));
        }
        if !(0.0..1.0).contains(&rank_tolerance) {
            return Err(Error::Invalid(format!(
                "parameter statistics: rank tolerance {rank_tolerance} is outside [0, 1)"
            )));
        }
        if jacobian.iter().chain(residuals).any(|v| !v.is_finite()) {
            return Err(Error::Numerical(
                "parameter statistics: the Jacobian or the residuals hold NaN or infinity".into(),
            ));
        }
        let unit = unit_covariance(jacobian, rank_tolerance)?;
        let rank = unit.rank;
        if m <= rank {
            return Err(Error::Numerical(format!(
                "parameter statistics: no degrees of freedom ({m} residuals, rank {rank}); \
                 σ̂ needs more residuals than identifiable parameters"
            )));
        }
        let degrees_of_freedom = m - rank;
        let r = DVector::from_column_slice(residuals);
        let sigma = (r.norm_squared() / degrees_of_freedom as f64).sqrt();
        let covariance = unit.matrix * (sigma * sigma);
        let standard_errors = covariance
            .diagonal()
            .iter()
            .map(|c| c.max(0.0).sqrt())
            .collect();
        let identifiable = unit
            .null_space
            .row_iter()
            .map(|row| row.norm() <= IDENTIFIABILITY_TOLERANCE)
            .collect();

        Ok(ParameterStatistics {
            sigma,
            rank,
            degrees_of_freedom,
            singular_values: unit.singular_values.into_iter().take(m.min(n)).collect(),
            covariance,
            standard_errors,
            identifiable,
            null_space: unit.null_space,
        })
    }
}

/// (JᵀJ)⁺ of a least-squares problem, from a matrix with the singular values and right
/// singular vectors of J: J itself, or its triangular factor R
/// ([`super::TriangularFactor`]), or R's columns of a parameter subset.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitCovariance {
    /// (JᵀJ)⁺ = V Σ⁻² Vᵀ over the singular values kept (parameter units squared per residual
    /// unit squared); times σ² it is the covariance.
    pub matrix: DMatrix<f64>,
    /// Singular values above the tolerance.
    pub rank: usize,
    /// Every singular value, descending (n of them).
    pub singular_values: Vec<f64>,
    /// Orthonormal basis of the numerical null space, n × (n − rank).
    pub null_space: DMatrix<f64>,
}

/// [`UnitCovariance`] of `factor` (m × n, any m), singular values below
/// `rank_tolerance · σ_max` counting as zero. Errors: non-finite entries, or an SVD that does
/// not converge.
pub fn unit_covariance(factor: &DMatrix<f64>, rank_tolerance: f64) -> Result<UnitCovariance> {
    let (m, n) = factor.shape();
    if factor.iter().any(|v| !v.is_finite()) {
        return Err(Error::Numerical(
            "parameter statistics: the Jacobian holds NaN or infinity".into(),
        ));
    }
    // With fewer rows than columns the thin SVD misses part of the null space; zero rows
    // change neither the singular values nor V.
    let mut padded = DMatrix::zeros(m.max(n), n);
    padded.view_mut((0, 0), (m, n)).copy_from(factor);
    let svd = nalgebra::SVD::try_new(padded, false, true, f64::EPSILON, 1000).ok_or_else(|| {
        Error::Numerical("parameter statistics: the SVD of the Jacobian did not converge".into())
    })?;
    let v_t = svd
        .v_t
        .as_ref()
        .ok_or_else(|| Error::Numerical("parameter statistics: SVD gave no V".into()))?;
    // nalgebra sorts the singular values in descending order.
    let s = &svd.singular_values;
    let s_max = s.max();
    let threshold = rank_tolerance * s_max;
    let rank = if s_max > 0.0 {
        s.iter().filter(|&&v| v > threshold).count()
    } else {
        0
    };
    // (JᵀJ)⁺ = Σ_k v_k v_kᵀ / s_k² over the retained singular values.
    let mut matrix = DMatrix::zeros(n, n);
    for k in 0..rank {
        let v = v_t.row(k).transpose();
        matrix.ger(1.0 / (s[k] * s[k]), &v, &v, 1.0);
    }
    Ok(UnitCovariance {
        matrix,
        rank,
        singular_values: s.iter().copied().collect(),
        null_space: v_t.rows(rank, n - rank).transpose(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_rank_matches_the_textbook_formula() {
        // y = a + b t: Cov = σ̂² (JᵀJ)⁻¹ with the explicit inverse.
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let j = DMatrix::from_fn(5, 2, |i, k| if k == 0 { 1.0 } else { t[i] });
        let r = [0.1, -0.2, 0.05, 0.1, -0.05];
        let stats = ParameterStatistics::new(&j, &r).unwrap();
        let sigma2 = r.iter().map(|v| v * v).sum::<f64>() / 3.0;
        let inv = (j.transpose() * &j).try_inverse().unwrap();
        assert_eq!(stats.rank, 2);
        assert_eq!(stats.degrees_of_freedom, 3);
        for i in 0..2 {
            assert!((stats.standard_errors[i] - (sigma2 * inv[(i, i)]).sqrt()).abs() < 1e-12);
        }
        assert_eq!(stats.identifiable, vec![true, true]);
        assert_eq!(stats.null_space.ncols(), 0);
    }

    #[test]
    fn identical_columns_are_flagged() {
        let j = DMatrix::from_fn(6, 3, |i, k| match k {
            0 | 1 => 1.0 + i as f64,
            _ => (i as f64).sin(),
        });
        let r = [0.1, -0.1, 0.2, 0.0, 0.05, -0.3];
        let stats = ParameterStatistics::new(&j, &r).unwrap();
        assert_eq!(stats.rank, 2);
        assert_eq!(stats.identifiable, vec![false, false, true]);
        // The null direction is (1, −1, 0)/√2 up to sign.
        let v = stats.null_space.column(0);
        assert!((v[0] + v[1]).abs() < 1e-12 && v[2].abs() < 1e-12);
        assert!(stats.standard_errors.iter().all(|s| s.is_finite()));
    }

    #[test]
    fn wide_jacobian_has_its_whole_null_space() {
        let j = DMatrix::from_row_slice(2, 3, &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
        // m = 2 = rank leaves no degrees of freedom.
        assert!(ParameterStatistics::new(&j, &[0.0, 0.0]).is_err());
        let j = DMatrix::from_row_slice(
            3,
            4,
            &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        );
        let stats = ParameterStatistics::new(&j, &[0.0, 0.0, 1.0]).unwrap();
        assert_eq!(stats.rank, 1);
        assert_eq!(stats.identifiable, vec![true, false, false, false]);
    }

    #[test]
    fn bad_input_is_an_error() {
        let j = DMatrix::from_element(3, 1, 1.0);
        assert!(ParameterStatistics::new(&j, &[1.0, 2.0]).is_err());
        assert!(ParameterStatistics::new(&j, &[1.0, f64::NAN, 2.0]).is_err());
    }
}
