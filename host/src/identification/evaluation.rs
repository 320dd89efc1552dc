//! Eq. 8 of a model on measured points, as given and with its base re-registered.

use robcal_sdk::model::{RangeExcess, RobotModelFile};

use super::{ErrorStats, Observation, outside_range, position_errors, seed_base};

/// Eq. 8 of one group of points, for the model as given and with its base re-registered.
#[derive(Debug, serde::Serialize)]
pub struct Evaluation {
    /// `all` or the region name.
    pub region: String,
    /// The model as given (a calibrated model is already in the measuring frame).
    pub as_given: ErrorStats,
    /// The model with only its base fitted to these points (rigid registration).
    pub base_registered: ErrorStats,
    /// `as_given` of the points inside the model's `[calibrated_range]`; `None` when the
    /// model records no range.
    pub inside: Option<ErrorStats>,
    /// `as_given` of the points outside it (where the model extrapolates); `None` likewise.
    pub outside: Option<ErrorStats>,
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
    /// How the point lies outside the model's `[calibrated_range]` (empty when inside, or
    /// when the model records none).
    pub outside_range: Vec<RangeExcess>,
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
    let excesses = outside_range(model, obs);
    let split = |outside: bool| {
        model.calibrated_range().map(|_| {
            let errors: Vec<f64> = given
                .iter()
                .zip(&excesses)
                .filter(|(_, e)| e.is_empty() != outside)
                .map(|(g, _)| *g)
                .collect();
            ErrorStats::of(&errors)
        })
    };
    Evaluation {
        region: region.to_string(),
        as_given: ErrorStats::of(&given),
        base_registered: ErrorStats::of(&registered),
        inside: split(false),
        outside: split(true),
        points: obs
            .iter()
            .zip(given.iter().zip(&registered))
            .zip(excesses)
            .map(|((o, (g, r)), outside_range)| PointEvaluation {
                line: o.line,
                as_given_mm: *g,
                base_registered_mm: *r,
                outside_range,
            })
            .collect(),
    }
}
