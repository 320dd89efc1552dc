//! The numerical guard: parameters that add no direction the arithmetic can resolve are left
//! out, the member of each group kept chosen by the order of preference.

use robcal_sdk::kinematics::identifiability::{
    Identifiability, analyze_factor, minimal_set_with_tolerance,
};
use robcal_sdk::solver::TriangularFactor;

use crate::identification::result::DroppedParameter;

/// What the guard kept.
#[derive(Debug, Clone, PartialEq)]
pub struct Guarded {
    /// Indices into δ of the parameters kept, ascending.
    pub free: Vec<usize>,
    /// The others, with the reason.
    pub dropped: Vec<DroppedParameter>,
}

/// `factor`'s R with its columns in the order `order`, and the names in that order.
fn ordered(
    factor: &TriangularFactor,
    names: &[String],
    order: &[usize],
) -> (nalgebra::DMatrix<f64>, Vec<String>) {
    (
        factor.r.select_columns(order),
        order.iter().map(|&i| names[i].clone()).collect(),
    )
}

/// The parameters of `factor` (one column per error parameter, `names`) that the guard keeps:
/// walking them in the order of preference `order`, each that adds a direction with relative
/// singular value at least `ratio`.
pub fn guard(factor: &TriangularFactor, names: &[String], order: &[usize], ratio: f64) -> Guarded {
    let (r, ordered_names) = ordered(factor, names, order);
    let (kept, dropped) = minimal_set_with_tolerance(&r, &ordered_names, ratio);
    let mut free: Vec<usize> = kept.iter().map(|&k| order[k]).collect();
    free.sort_unstable();
    Guarded {
        free,
        dropped: dropped
            .into_iter()
            .map(|name| DroppedParameter {
                reason: format!(
                    "adds no direction with relative singular value ≥ {ratio:e} (numerical guard, min_singular_ratio): a parameter preferred to it moves the TCP the same way"
                ),
                name,
            })
            .collect(),
    }
}

/// The identifiability of the `rows` rows of `factor` at the guard's threshold: rank,
/// observability, the groups that cannot be told apart (members in δ order) and, of each, the
/// members the order of preference leaves out.
pub fn identifiability(
    factor: &TriangularFactor,
    rows: usize,
    names: &[String],
    order: &[usize],
    ratio: f64,
) -> Identifiability {
    let (r, ordered_names) = ordered(factor, names, order);
    let mut id = analyze_factor(&r, rows, &ordered_names, ratio);
    let position = |n: &String| names.iter().position(|m| m == n);
    for group in &mut id.groups {
        group.sort_by_key(position);
    }
    id
}
