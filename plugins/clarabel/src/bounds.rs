//! Box bounds lo ≤ x ≤ hi on the parameters.

use std::collections::BTreeMap;

use robcal_sdk::{Error, Result};

/// Lower and upper bound per parameter; `±inf` leaves a side free.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxBounds {
    /// Lower bounds (parameter units).
    pub lower: Vec<f64>,
    /// Upper bounds (parameter units).
    pub upper: Vec<f64>,
}

impl BoxBounds {
    /// Combines a problem's bounds with overrides by parameter name: on each side the tighter
    /// one wins. Errors on a length mismatch, an unknown override name, a NaN bound, or a
    /// parameter whose combined lower bound exceeds its upper bound.
    pub fn combine(
        names: &[String],
        problem: &[(f64, f64)],
        overrides: &BTreeMap<String, [f64; 2]>,
    ) -> Result<Self> {
        if problem.len() != names.len() {
            return Err(Error::Invalid(format!(
                "problem gives {} bound pairs for {} parameters",
                problem.len(),
                names.len()
            )));
        }
        let mut lower: Vec<f64> = problem.iter().map(|b| b.0).collect();
        let mut upper: Vec<f64> = problem.iter().map(|b| b.1).collect();
        for (name, [lo, hi]) in overrides {
            let Some(i) = names.iter().position(|n| n == name) else {
                return Err(Error::Config(format!(
                    "settings of solver clarabel: `bounds.\"{name}\"` names no parameter of the \
                     problem (its parameters: {})",
                    names.join(", ")
                )));
            };
            lower[i] = lower[i].max(*lo);
            upper[i] = upper[i].min(*hi);
        }
        for (i, name) in names.iter().enumerate() {
            let (lo, hi) = (lower[i], upper[i]);
            if lo.is_nan() || hi.is_nan() {
                return Err(Error::Invalid(format!(
                    "parameter {i} `{name}`: bound is NaN ([{lo}, {hi}])"
                )));
            }
            if lo > hi || lo == f64::INFINITY || hi == f64::NEG_INFINITY {
                return Err(Error::Invalid(format!(
                    "parameter {i} `{name}`: infeasible bounds, lower {lo} > upper {hi} \
                     (after combining the problem's bounds with the settings' overrides)"
                )));
            }
        }
        Ok(BoxBounds { lower, upper })
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.lower.len()
    }

    /// Whether there are no parameters.
    pub fn is_empty(&self) -> bool {
        self.lower.is_empty()
    }

    /// `x` clamped into the box.
    pub fn project(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(self.lower.iter().zip(&self.upper))
            .map(|(&v, (&lo, &hi))| v.clamp(lo, hi))
            .collect()
    }

    /// `x` clamped into the box, with every entry within `tolerance · max(1, |bound|)` of a
    /// finite bound moved onto it.
    pub fn project_snapped(&self, x: &[f64], tolerance: f64) -> Vec<f64> {
        let near = |v: f64, b: f64| b.is_finite() && (v - b).abs() <= tolerance * b.abs().max(1.0);
        self.project(x)
            .into_iter()
            .zip(self.lower.iter().zip(&self.upper))
            .map(|(v, (&lo, &hi))| {
                if near(v, lo) {
                    lo
                } else if near(v, hi) {
                    hi
                } else {
                    v
                }
            })
            .collect()
    }

    /// The projected gradient x − P(x − g): zero exactly at a first-order (KKT) point of the
    /// bounded problem; g itself where no bound is near.
    pub fn projected_gradient(&self, x: &[f64], gradient: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(gradient)
            .zip(self.lower.iter().zip(&self.upper))
            .map(|((&v, &g), (&lo, &hi))| v - (v - g).clamp(lo, hi))
            .collect()
    }

    /// Indices of the parameters within `tolerance · max(1, |bound|)` of a finite bound.
    pub fn active(&self, x: &[f64], tolerance: f64) -> Vec<usize> {
        let near = |v: f64, b: f64| b.is_finite() && (v - b).abs() <= tolerance * b.abs().max(1.0);
        (0..self.len())
            .filter(|&i| near(x[i], self.lower[i]) || near(x[i], self.upper[i]))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("p{i}")).collect()
    }

    #[test]
    fn tighter_side_wins() {
        let overrides = BTreeMap::from([("p1".to_string(), [-5.0, 5.0])]);
        let b = BoxBounds::combine(
            &names(2),
            &[(f64::NEG_INFINITY, 1.0), (-1.0, f64::INFINITY)],
            &overrides,
        )
        .unwrap();
        assert_eq!(b.lower, vec![f64::NEG_INFINITY, -1.0]);
        assert_eq!(b.upper, vec![1.0, 5.0]);
    }

    #[test]
    fn unknown_override_is_named() {
        let overrides = BTreeMap::from([("nope".to_string(), [0.0, 1.0])]);
        let err = BoxBounds::combine(&names(1), &[(0.0, 1.0)], &overrides).unwrap_err();
        assert!(err.to_string().contains("nope"), "{err}");
    }

    #[test]
    fn disjoint_override_is_infeasible() {
        let overrides = BTreeMap::from([("p0".to_string(), [2.0, 3.0])]);
        let err = BoxBounds::combine(&names(1), &[(0.0, 1.0)], &overrides).unwrap_err();
        assert!(err.to_string().contains("infeasible"), "{err}");
    }

    #[test]
    fn projected_gradient_ignores_blocked_directions() {
        let b = BoxBounds::combine(&names(2), &[(0.0, 1.0), (0.0, 1.0)], &BTreeMap::new()).unwrap();
        // At the lower bound with a gradient pushing further down: blocked, so zero.
        assert_eq!(
            b.projected_gradient(&[0.0, 0.5], &[3.0, 0.0]),
            vec![0.0, 0.0]
        );
        // Pushing into the box counts, limited by the distance to the far bound.
        assert_eq!(
            b.projected_gradient(&[0.0, 0.5], &[-3.0, 0.5]),
            vec![-1.0, 0.5]
        );
        assert_eq!(b.active(&[0.0, 0.5], 1e-9), vec![0]);
    }
}
