//! Eq. 8 of a model on measured points, as given and with its base re-registered.

use robcal_sdk::model::RobotModelFile;

use super::{ErrorStats, Observation, position_errors, seed_base};

/// Eq. 8 of one group of points, for the model as given and with its base re-registered.
#[derive(Debug, serde::Serialize)]
pub struct Evaluation {
    /// `all` or the region name.
    pub region: String,
    /// The model as given (a calibrated model is already in the measuring frame).
    pub as_given: ErrorStats,
    /// The model with only its base fitted to these points (rigid registration).
    pub base_registered: ErrorStats,
    /// Per point, in file order.
    pub points: Vec<PointEvaluation>,
}

/// One point's errors |M − P| (mm).
#[derive(Debug, serde::Serialize)]
pub struct PointEvaluation {
    /// Line of the point in the measurement file (1 is the header; 0 when unknown).
    pub line: u64,
    /// |M − P| of the model as given (mm).
    pub as_given_mm: f64,
    /// |M − P| with the base re-registered (mm).
    pub base_registered_mm: f64,
}

/// δ of the model with only its base fitted to `obs` (zeros when the base is not free).
pub fn base_registered(model: &RobotModelFile, obs: &[Observation]) -> Vec<f64> {
    let chain = model.chain();
    let zeros = vec![0.0; chain.error_parameters().len()];
    seed_base(chain, obs, &zeros).unwrap_or(zeros)
}

/// Evaluates `model` on the points of `region`.
pub fn evaluate(model: &RobotModelFile, region: &str, obs: &[Observation]) -> Evaluation {
    let chain = model.chain();
    let given = position_errors(chain, &[], obs);
    let registered = position_errors(chain, &base_registered(model, obs), obs);
    Evaluation {
        region: region.to_string(),
        as_given: ErrorStats::of(&given),
        base_registered: ErrorStats::of(&registered),
        points: obs
            .iter()
            .zip(given.iter().zip(&registered))
            .map(|(o, (g, r))| PointEvaluation {
                line: o.line,
                as_given_mm: *g,
                base_registered_mm: *r,
            })
            .collect(),
    }
}
