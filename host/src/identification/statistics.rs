//! Eq. 8: position errors and their statistics.

use robcal_sdk::kinematics::Chain;

use super::Observation;

/// Position errors |M − P| per observation for a chain at δ (mm).
pub fn position_errors(chain: &Chain, delta: &[f64], observations: &[Observation]) -> Vec<f64> {
    observations
        .iter()
        .map(|o| (o.position.coords - chain.forward(&o.joints, delta).translation.vector).norm())
        .collect()
}

/// Eq. 8 of the paper: mean Ē and σ of the position errors, plus max and RMS (mm).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ErrorStats {
    /// Number of points.
    pub n: usize,
    /// Mean error Ē (mm).
    pub mean: f64,
    /// Standard deviation σ of the error magnitudes (mm, population form as in Eq. 8).
    pub std_dev: f64,
    /// Largest error (mm).
    pub max: f64,
    /// Root mean square error (mm).
    pub rms: f64,
}

impl ErrorStats {
    /// The statistics of `errors` (mm); all zero for an empty slice.
    pub fn of(errors: &[f64]) -> Self {
        let n = errors.len();
        if n == 0 {
            return ErrorStats {
                n,
                mean: 0.0,
                std_dev: 0.0,
                max: 0.0,
                rms: 0.0,
            };
        }
        let nf = n as f64;
        let mean = errors.iter().sum::<f64>() / nf;
        let std_dev = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / nf).sqrt();
        let max = errors.iter().copied().fold(0.0, f64::max);
        let rms = (errors.iter().map(|e| e * e).sum::<f64>() / nf).sqrt();
        ErrorStats {
            n,
            mean,
            std_dev,
            max,
            rms,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_stats_follow_eq8() {
        let s = ErrorStats::of(&[1.0, 2.0, 3.0]);
        assert_eq!(s.n, 3);
        assert!((s.mean - 2.0).abs() < 1e-15);
        assert!((s.std_dev - (2.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(s.max, 3.0);
    }
}
