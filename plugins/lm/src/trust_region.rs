//! The trust-region form of Levenberg–Marquardt (J. J. Moré, "The Levenberg–Marquardt
//! algorithm: implementation and theory", Numerical Analysis, LNM 630, 1978; MINPACK's `lmder`):
//! the step is the damped step p(μ) = −(JᵀJ + μD²)⁻¹Jᵀr whose scaled length ‖Dp‖ fits a radius
//! Δ, and Δ, not μ, follows the ratio of actual to predicted cost reduction.
//!
//! For each point the scaled normal matrix D⁻¹JᵀJD⁻¹ = VΛVᵀ is decomposed once; then
//! ‖Dp(μ)‖ = ‖(Λ + μ)⁻¹VᵀD⁻¹g‖ for any μ costs O(n), so μ is found to the radius directly
//! rather than by one factorisation per trial μ as in `lmpar`.

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use robcal_sdk::{Error, Result};

/// Eigenvalues of the scaled normal matrix below this fraction of the largest are taken as
/// zero: the step does not move along their directions (dependent parameters such as `B.Tz`
/// and `1.Tz` keep their split). Rounding in JᵀJ puts noise of about ε·λ_max on every
/// eigenvalue, so directions below this carry no information.
const EIGEN_RCOND: f64 = 1e-12;

/// ‖Dp(μ)‖ within this fraction of Δ counts as fitting the radius (MINPACK's 0.1).
const RADIUS_FIT: f64 = 0.1;

/// Most secular-equation iterations for μ; Newton on 1/‖Dp‖ converges in a few.
const MAX_PARAMETER_ITERATIONS: usize = 60;

/// Below this ratio ρ = actual / predicted reduction the radius shrinks (MINPACK: 0.25).
const SHRINK_RATIO: f64 = 0.25;
/// Above this ratio the radius grows to twice the step (MINPACK: 0.75).
const GROW_RATIO: f64 = 0.75;
/// Smallest ratio ρ for which a step is kept (MINPACK: 1e-4).
pub(crate) const ACCEPT_RATIO: f64 = 1e-4;

/// The scaled normal matrix at one point, decomposed for the steps of any radius.
#[derive(Debug, Clone)]
pub(crate) struct ScaledNormal {
    /// Indices of the parameters that may move (the others get a zero step).
    index: Vec<usize>,
    /// D on the free parameters.
    d: Vec<f64>,
    /// Eigenvalues Λ of D⁻¹JᵀJD⁻¹ on the free parameters; those taken as zero are 0.
    values: Vec<f64>,
    /// Eigenvectors V (columns).
    vectors: DMatrix<f64>,
    /// VᵀD⁻¹g, zero on the directions taken as null.
    c: Vec<f64>,
}

impl ScaledNormal {
    /// Decomposes the normal matrix `jtj` = JᵀJ with gradient `g` = Jᵀr and scaling `d` (the
    /// diagonal of D, positive) on the parameters marked in `free`.
    pub(crate) fn new(
        jtj: &DMatrix<f64>,
        g: &DVector<f64>,
        d: &[f64],
        free: &[bool],
    ) -> Result<Self> {
        let index: Vec<usize> = (0..g.len()).filter(|&i| free[i]).collect();
        let k = index.len();
        let d: Vec<f64> = index.iter().map(|&i| d[i]).collect();
        let scaled = DMatrix::from_fn(k, k, |i, j| jtj[(index[i], index[j])] / (d[i] * d[j]));
        let scaled_g = DVector::from_fn(k, |i, _| g[index[i]] / d[i]);
        if scaled.iter().chain(scaled_g.iter()).any(|v| !v.is_finite()) {
            return Err(Error::Numerical(
                "solver lm: the normal equations hold NaN or infinity".into(),
            ));
        }
        let eigen = SymmetricEigen::try_new(scaled, f64::EPSILON, 0).ok_or_else(|| {
            Error::Numerical(
                "solver lm: eigendecomposition of the normal matrix did not converge".into(),
            )
        })?;
        let largest = eigen.eigenvalues.iter().copied().fold(0.0, f64::max);
        let c_full = eigen.eigenvectors.tr_mul(&scaled_g);
        let mut values = Vec::with_capacity(k);
        let mut c = Vec::with_capacity(k);
        for (&lambda, &ci) in eigen.eigenvalues.iter().zip(c_full.iter()) {
            if largest > 0.0 && lambda > EIGEN_RCOND * largest {
                values.push(lambda);
                c.push(ci);
            } else {
                values.push(0.0);
                c.push(0.0);
            }
        }
        Ok(ScaledNormal {
            index,
            d,
            values,
            vectors: eigen.eigenvectors,
            c,
        })
    }

    /// ‖Dp(μ)‖, and its derivative with respect to μ.
    fn step_norm(&self, mu: f64) -> (f64, f64) {
        let (mut sum, mut slope) = (0.0, 0.0);
        for (&lambda, &c) in self.values.iter().zip(&self.c) {
            if c == 0.0 {
                continue;
            }
            let w = 1.0 / (lambda + mu);
            sum += (c * w).powi(2);
            slope += c * c * w * w * w;
        }
        let norm = sum.sqrt();
        let derivative = if norm > 0.0 { -slope / norm } else { 0.0 };
        (norm, derivative)
    }

    /// The LM parameter μ ≥ 0 whose step fits `radius` (scaled units): 0 when the Gauss–Newton
    /// step (minimum-norm on the null directions) is within 1.1·Δ, else μ with ‖Dp(μ)‖ within
    /// 10 % of Δ.
    pub(crate) fn parameter(&self, radius: f64) -> f64 {
        let (norm0, _) = self.step_norm(0.0);
        if norm0 <= (1.0 + RADIUS_FIT) * radius {
            return 0.0;
        }
        // ‖Dp(μ)‖ ≤ ‖c‖/μ, so μ = ‖c‖/Δ is too large; μ = 0 too small.
        let c_norm = self.c.iter().map(|c| c * c).sum::<f64>().sqrt();
        let (mut lo, mut hi) = (0.0, c_norm / radius);
        let mut mu = 0.0;
        for _ in 0..MAX_PARAMETER_ITERATIONS {
            let (norm, derivative) = self.step_norm(mu);
            if (norm - radius).abs() <= RADIUS_FIT * radius {
                return mu;
            }
            if norm > radius {
                lo = mu;
            } else {
                hi = mu;
            }
            // Newton on 1/Δ − 1/‖Dp(μ)‖, which is nearly linear in μ (Hebden, Moré).
            let newton = mu - (norm / radius - 1.0) * norm / derivative;
            mu = if newton > lo && newton < hi && newton.is_finite() {
                newton
            } else {
                0.5 * (lo + hi)
            };
        }
        mu
    }

    /// The step p(μ) (length `n`, zero on the parameters that are not free).
    pub(crate) fn step(&self, mu: f64, n: usize) -> DVector<f64> {
        let weights = DVector::from_iterator(
            self.c.len(),
            self.values
                .iter()
                .zip(&self.c)
                .map(|(&lambda, &c)| if c == 0.0 { 0.0 } else { -c / (lambda + mu) }),
        );
        let scaled = &self.vectors * weights;
        let mut step = DVector::zeros(n);
        for ((&p, s), d) in self.index.iter().zip(scaled.iter()).zip(&self.d) {
            step[p] = s / d;
        }
        step
    }
}

/// The trust radius Δ (scaled units) and its update from the ratio of actual to predicted
/// reduction, as in MINPACK's `lmder`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TrustRadius {
    radius: f64,
    first: bool,
}

impl TrustRadius {
    /// Δ₀ = `factor`·‖Dx₀‖, or `factor` when x₀ = 0.
    pub(crate) fn new(factor: f64, scaled_x_norm: f64) -> Self {
        let radius = if scaled_x_norm > 0.0 {
            factor * scaled_x_norm
        } else {
            factor
        };
        TrustRadius {
            radius,
            first: true,
        }
    }

    /// The current Δ.
    pub(crate) fn radius(&self) -> f64 {
        self.radius
    }

    /// Updates Δ after a step of scaled length `step_norm` computed with LM parameter `mu`:
    /// `ratio` is actual / predicted reduction, `reduction` the actual one (−∞ for a
    /// non-finite trial point), `directional` = gᵀΔx (the cost's slope along the step, < 0),
    /// `cost_ratio` the trial cost over the current one.
    pub(crate) fn update(
        &mut self,
        step_norm: f64,
        mu: f64,
        ratio: f64,
        reduction: f64,
        directional: f64,
        cost_ratio: f64,
    ) {
        if self.first {
            // MINPACK: a first step shorter than Δ₀ sets the scale of Δ.
            self.radius = self.radius.min(step_norm);
            self.first = false;
        }
        if ratio <= SHRINK_RATIO {
            // The minimiser along the step of the quadratic through the cost and its slope at
            // the point and the cost at the trial point, kept within [0.1, 0.5].
            let mut factor = if reduction >= 0.0 {
                0.5
            } else {
                0.5 * directional / (directional + reduction)
            };
            let blown_up = cost_ratio.is_nan() || cost_ratio >= 100.0;
            if blown_up || factor.is_nan() || factor < 0.1 {
                factor = 0.1;
            }
            self.radius = factor * self.radius.min(step_norm / 0.1);
        } else if mu == 0.0 || ratio >= GROW_RATIO {
            self.radius = 2.0 * step_norm;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problem() -> (DMatrix<f64>, DVector<f64>) {
        let j = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 10.0, 1.0, 1.0]);
        let r = DVector::from_vec(vec![1.0, -2.0, 0.5]);
        (j.tr_mul(&j), j.tr_mul(&r))
    }

    #[test]
    fn a_large_radius_gives_the_gauss_newton_step() {
        let (a, g) = problem();
        let normal = ScaledNormal::new(&a, &g, &[1.0, 10.0], &[true, true]).unwrap();
        assert_eq!(normal.parameter(1e6), 0.0);
        let gn = -a.clone().cholesky().unwrap().solve(&g);
        assert!((normal.step(0.0, 2) - gn).amax() < 1e-13);
    }

    #[test]
    fn a_small_radius_is_fitted_by_the_damped_step() {
        let (a, g) = problem();
        let d = [2.0, 5.0];
        let normal = ScaledNormal::new(&a, &g, &d, &[true, true]).unwrap();
        let radius = 0.01;
        let mu = normal.parameter(radius);
        assert!(mu > 0.0);
        let p = normal.step(mu, 2);
        let scaled = ((d[0] * p[0]).powi(2) + (d[1] * p[1]).powi(2)).sqrt();
        assert!((scaled - radius).abs() <= 0.1 * radius, "{scaled}");
        // It is the damped step (JᵀJ + μD²)p = −g.
        let damped = &a + DMatrix::from_diagonal(&DVector::from_vec(vec![4.0 * mu, 25.0 * mu]));
        let expected = -damped.cholesky().unwrap().solve(&g);
        assert!((p - expected).amax() < 1e-12);
    }

    #[test]
    fn dependent_columns_do_not_move_apart() {
        let a = DVector::from_vec(vec![1.0, 2.0, 3.0]);
        let j = DMatrix::from_columns(&[a.clone(), a]);
        let r = DVector::from_vec(vec![1.0, 1.0, 1.0]);
        let normal =
            ScaledNormal::new(&j.tr_mul(&j), &j.tr_mul(&r), &[1.0, 1.0], &[true, true]).unwrap();
        let dx = normal.step(0.0, 2);
        assert!((dx[0] - dx[1]).abs() < 1e-12 * dx[0].abs(), "{dx}");
        assert!((dx[0] + dx[1] + 6.0 / 14.0).abs() < 1e-12, "{dx}");
    }

    #[test]
    fn the_radius_follows_the_ratio() {
        let mut t = TrustRadius::new(100.0, 2.0);
        assert_eq!(t.radius(), 200.0);
        // First step shorter than Δ₀, predicted well and undamped: Δ = 2‖Dp‖.
        t.update(3.0, 0.0, 0.9, 1.0, -1.0, 0.5);
        assert_eq!(t.radius(), 6.0);
        // A poor ratio with a cost decrease halves it; a cost rise 100-fold cuts it to 0.1.
        t.update(6.0, 1.0, 0.1, 0.01, -1.0, 0.9);
        assert_eq!(t.radius(), 3.0);
        t.update(3.0, 1.0, -5.0, -1e3, -1.0, 1e3);
        assert!((t.radius() - 0.3).abs() < 1e-15);
        // A damped step with a middling ratio keeps Δ.
        t.update(0.3, 1.0, 0.5, 1.0, -1.0, 0.5);
        assert!((t.radius() - 0.3).abs() < 1e-15);
    }
}
