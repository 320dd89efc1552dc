//! The planner's paths as they were before they kept a prepared IK and built the design space
//! without dense products: an IK prepared for every target, the chain's own walk and a dense
//! diagonal scale per Jacobian block. The benchmark runs them in the same process as the
//! baselines of its ratios, after checking they give the same pool and space.

use nalgebra::{DMatrix, DVector, Isometry3, Point3, SymmetricEigen, Translation3};
use rand_chacha::ChaCha8Rng;
use robcal::identification::options::DEFAULT_MIN_SINGULAR_RATIO as RATIO;
use robcal::plan::design::position_jacobian;
use robcal::plan::feasibility::Feasibility;
use robcal::plan::planning_ik;
use robcal::plan::pool::OrientationRange;
use robcal_sdk::kinematics::Chain;
use robcal_sdk::kinematics::ik::inverse_kinematics_nearest;

/// The candidates' joints at `position` (see `robcal::plan::pool::candidates_at`), each IK
/// prepared for its target, from the previous solution then `start`.
#[allow(clippy::too_many_arguments)]
pub fn candidates_at(
    chain: &Chain,
    position: Point3<f64>,
    range: &OrientationRange,
    feasibility: &Feasibility,
    count: usize,
    attempts: usize,
    start: &[f64],
    rng: &mut ChaCha8Rng,
) -> Vec<Vec<f64>> {
    let options = planning_ik();
    let mut out: Vec<Vec<f64>> = Vec::with_capacity(count);
    let mut previous = start.to_vec();
    for k in 0..attempts.max(1) {
        if out.len() >= count {
            break;
        }
        let rotation = if k == 0 {
            range.nominal
        } else {
            range.draw(rng)
        };
        let target = Isometry3::from_parts(Translation3::from(position.coords), rotation);
        let solved = inverse_kinematics_nearest(chain, &target, &previous, &[], &options)
            .or_else(|_| inverse_kinematics_nearest(chain, &target, start, &[], &options));
        if let Ok(q) = solved
            && feasibility.check(chain, &q).is_ok()
        {
            previous = q.clone();
            out.push(q);
        }
    }
    out
}

/// The design space's blocks (see `robcal::plan::design::DesignSpace::new`) from the chain's
/// own Jacobians and dense products with the diagonal scale.
pub fn design_blocks(chain: &Chain, joints: &[Vec<Vec<f64>>]) -> Vec<Vec<DMatrix<f64>>> {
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
    let s = DMatrix::from_diagonal(&DVector::from_vec(scale));
    let mut info = DMatrix::zeros(n, n);
    for b in raw.iter().flatten() {
        let bs = b * &s;
        info += bs.transpose() * bs;
    }
    let eig = SymmetricEigen::new(info);
    let max = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
    let keep: Vec<usize> = (0..n)
        .filter(|&i| eig.eigenvalues[i] > RATIO * RATIO * max)
        .collect();
    let basis = eig.eigenvectors.select_columns(&keep);
    raw.iter()
        .map(|c| c.iter().map(|b| b * &s * &basis).collect())
        .collect()
}
