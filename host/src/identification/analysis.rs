//! Identifiability of a pose set before anything is measured: the stacked parameter Jacobian
//! at the nominal model, its rank at the identification's numerical guard, its condition and
//! observability indices, and — for a stated or assumed measurement noise — the standard error
//! each parameter would have, naming those the data would determine less well than the error
//! they are assumed to have.

use nalgebra::DMatrix;
use robcal_sdk::kinematics::identifiability::{
    Identifiability, analyze_with_tolerance, minimal_set_with_tolerance,
};
use robcal_sdk::kinematics::{Chain, ParameterClass};
use robcal_sdk::model::RobotModelFile;
use robcal_sdk::solver::{DEFAULT_RANK_TOLERANCE, unit_covariance};
use serde::Serialize;

use super::result::COMPLIANCE_UNIT;

/// Weight of orientation rows (mm per rad) when a pose set is analysed with orientation: the
/// default of `robcal identify --orientation-weight`.
pub const ORIENTATION_WEIGHT: f64 = 500.0;

/// The parameter Jacobians of `chain` at δ = 0 over `poses` (model joints), stacked: the
/// first `rows` rows of each (3 = position only, mm; 6 = also orientation, rad).
pub fn stacked_jacobian(chain: &Chain, poses: &[Vec<f64>], rows: usize) -> DMatrix<f64> {
    let n = chain.error_parameters().len();
    let mut j = DMatrix::zeros(rows * poses.len(), n);
    for (i, q) in poses.iter().enumerate() {
        let (_, jp) = chain.parameter_jacobian(q, &[]);
        j.view_mut((rows * i, 0), (rows, n))
            .copy_from(&jp.rows(0, rows));
    }
    j
}

/// What a pose-set analysis assumes about the measurements to come.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Assumed {
    /// Measurement noise, 3-D RMS (mm): σ/√3 per axis.
    pub noise_mm: f64,
    /// Error magnitude of a length parameter without a prior (mm).
    pub length_mm: f64,
    /// Error magnitude of an angle parameter without a prior (deg).
    pub angle_deg: f64,
}

impl Default for Assumed {
    /// The ROMER arm's 0.087 mm; the identification's assumed errors (`[plan]`'s `prior_mm`,
    /// `prior_deg` defaults).
    fn default() -> Self {
        Assumed {
            noise_mm: 0.087,
            length_mm: super::options::DEFAULT_ASSUMED_MM,
            angle_deg: super::options::DEFAULT_ASSUMED_DEG,
        }
    }
}

/// A parameter these poses would determine less well than its assumed error.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WeakParameter {
    /// `<link>.<step>`.
    pub name: String,
    /// `mm`, `deg` or rad/(N·m).
    pub unit: String,
    /// Its standard error at the assumed noise (mm or deg).
    pub std_error: f64,
    /// The error it is assumed to have: its prior σ, else the assumed magnitude (mm or deg).
    pub assumed: f64,
}

/// The identifiability of a model's error parameters over a pose set.
#[derive(Debug, Clone, Serialize)]
pub struct PoseSetAnalysis {
    /// Model name.
    pub model: String,
    /// Number of poses.
    pub poses: usize,
    /// Whether only position rows were used.
    pub position_only: bool,
    /// Error parameter names, in δ order (the columns of the Jacobian).
    pub parameters: Vec<String>,
    /// The analysis at the identification's numerical guard, as `robcal identify` reports it:
    /// columns scaled to unit norm, singular values below `min_singular_ratio` of the largest
    /// count as zero (condition number `null` in JSON when infinite); of each group that
    /// cannot be told apart, `unidentifiable` names the members the order of preference
    /// leaves out.
    pub identifiability: Identifiability,
    /// When the rank is deficient: the same analysis of the minimal identifiable set (the
    /// parameters in `identifiability.unidentifiable` dropped), whose indices are then
    /// meaningful (they are all 0 for the full set).
    pub minimal: Option<Identifiability>,
    /// The identification's numerical guard (see [`super::Selection`]).
    pub min_singular_ratio: f64,
    /// How many parameters the guard lets `robcal identify` fit (the rank at
    /// `min_singular_ratio`); which of them it fits is then the data's to say.
    pub fitted_rank: usize,
    /// The parameters the guard leaves at nominal.
    pub not_fitted: Vec<String>,
    /// The noise and error magnitudes the standard errors are for.
    pub assumed: Assumed,
    /// Per parameter (δ order), its standard error at the assumed noise when the guard keeps
    /// it (mm or deg).
    pub std_errors: Vec<Option<f64>>,
    /// The parameters whose standard error exceeds their assumed error.
    pub weak: Vec<WeakParameter>,
}

/// Analyses `poses` (controller joints, internal units) for `model`: 3 rows per pose when
/// `position_only`, else 6 (orientation rows weighted [`ORIENTATION_WEIGHT`]), at the nominal
/// model; `min_singular_ratio` is the identification's numerical guard; `assumed` the noise
/// and error magnitudes the standard errors are judged by.
pub fn analyze_poses(
    model: &RobotModelFile,
    poses: &[Vec<f64>],
    position_only: bool,
    min_singular_ratio: f64,
    assumed: Assumed,
) -> PoseSetAnalysis {
    let names = model.parameter_names();
    let rows = if position_only { 3 } else { 6 };
    let model_poses: Vec<Vec<f64>> = poses.iter().map(|q| model.mapping().to_model(q)).collect();
    let mut j = stacked_jacobian(model.chain(), &model_poses, rows);
    if !position_only {
        for (r, mut row) in j.row_iter_mut().enumerate() {
            if r % 6 >= 3 {
                row *= ORIENTATION_WEIGHT;
            }
        }
    }
    // Columns in the order of preference: of a group, the first is kept, as identify does.
    let order = super::preference::preference(
        model,
        super::preference::one_tool_orientation(model.chain(), &model_poses),
    );
    let ordered: Vec<String> = order.iter().map(|&i| names[i].clone()).collect();
    let jo = j.select_columns(&order);
    let mut identifiability = analyze_with_tolerance(&jo, &ordered, min_singular_ratio);
    for group in &mut identifiability.groups {
        group.sort_by_key(|n| names.iter().position(|m| m == n));
    }
    let (kept_ordered, not_fitted) = minimal_set_with_tolerance(&jo, &ordered, min_singular_ratio);
    let mut kept: Vec<usize> = kept_ordered.iter().map(|&k| order[k]).collect();
    kept.sort_unstable();
    let minimal = (identifiability.rank < names.len()).then(|| {
        let kept_names: Vec<String> = kept.iter().map(|&i| names[i].clone()).collect();
        analyze_with_tolerance(&j.select_columns(&kept), &kept_names, min_singular_ratio)
    });
    let (std_errors, weak) = standard_errors(model, &j, &kept, assumed);
    PoseSetAnalysis {
        min_singular_ratio,
        fitted_rank: kept.len(),
        not_fitted,
        model: model.name().to_owned(),
        poses: poses.len(),
        position_only,
        identifiability,
        minimal,
        parameters: names,
        assumed,
        std_errors,
        weak,
    }
}

/// Per parameter, the standard error σ·√((JᵀJ)⁻¹)ᵢᵢ over the `kept` columns at the assumed
/// noise (file units), and those above their assumed error.
fn standard_errors(
    model: &RobotModelFile,
    j: &DMatrix<f64>,
    kept: &[usize],
    assumed: Assumed,
) -> (Vec<Option<f64>>, Vec<WeakParameter>) {
    let parameters = model.chain().error_parameters();
    let priors = model.prior_sigmas();
    let sigma = assumed.noise_mm / 3f64.sqrt();
    let unit = unit_covariance(&j.select_columns(kept), DEFAULT_RANK_TOLERANCE)
        .map(|u| u.matrix)
        .unwrap_or_else(|_| DMatrix::from_element(kept.len(), kept.len(), f64::INFINITY));
    let mut std_errors = vec![None; parameters.len()];
    let mut weak = Vec::new();
    for (k, &i) in kept.iter().enumerate() {
        let p = &parameters[i];
        let (scale, unit_name, magnitude) = if p.class == ParameterClass::Compliance {
            (1.0, COMPLIANCE_UNIT, f64::INFINITY)
        } else if p.kind.is_rotation() {
            (180.0 / std::f64::consts::PI, "deg", assumed.angle_deg)
        } else {
            (1.0, "mm", assumed.length_mm)
        };
        let se = sigma * unit[(k, k)].max(0.0).sqrt() * scale;
        let limit = priors[i].map_or(magnitude, |s| s * scale);
        std_errors[i] = Some(se);
        if se > limit {
            weak.push(WeakParameter {
                name: p.name.clone(),
                unit: unit_name.into(),
                std_error: se,
                assumed: limit,
            });
        }
    }
    (std_errors, weak)
}
