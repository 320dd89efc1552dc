//! Parameters with a prior: kept in the MAP fit unless the data inform them no more than the
//! prior did.

use nalgebra::DMatrix;

use crate::identification::options::Selection;
use crate::identification::result::DroppedParameter;

/// A posterior σ within this fraction of the prior σ is the prior's own: the data say nothing
/// about the parameter (its direction is one the data cannot see), whatever the rounding.
const ROUNDING: f64 = 1e-9;

/// Of `free` (indices into δ, with their unit covariance `unit` in that order), those whose
/// posterior σ (σ_ref·√unit) is below `max_prior_ratio` × their prior σ, or that have no prior;
/// the others dropped with their ratio.
pub fn prior_rule(
    unit: &DMatrix<f64>,
    free: &[usize],
    priors: &[Option<f64>],
    names: &[String],
    sigma_ref: f64,
    selection: &Selection,
) -> (Vec<usize>, Vec<DroppedParameter>) {
    let mut keep = Vec::new();
    let mut dropped = Vec::new();
    for (k, &i) in free.iter().enumerate() {
        let post = sigma_ref * unit[(k, k)].max(0.0).sqrt();
        match priors[i] {
            Some(p) if post >= selection.max_prior_ratio * p * (1.0 - ROUNDING) => {
                dropped.push(DroppedParameter {
                    name: names[i].clone(),
                    reason: format!(
                        "posterior σ is {:.3} of its prior σ, not below {} (max_prior_ratio)",
                        post / p,
                        selection.max_prior_ratio
                    ),
                })
            }
            _ => keep.push(i),
        }
    }
    (keep, dropped)
}
