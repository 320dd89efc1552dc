//! Parameter identification (the paper's Eqs. 4–6): observations, the least-squares problem
//! handed to a solver plugin, and a calibration as stages — the registration that starts every
//! fit, the rows' weights and scale, the selection of what is fitted, the solve loop, the
//! posterior statistics — then the held-out gate, the comparison of candidate sets, and the
//! controller-model identification of Table 2.

pub mod analysis;
pub mod calibration;
pub mod candidates;
pub mod controller_model;
pub mod covariance;
pub mod evaluation;
pub mod gate;
pub mod kfold;
pub mod observation;
pub mod options;
pub mod posterior;
pub mod preference;
pub mod problem;
pub mod range;
pub mod refit;
pub mod registration;
pub mod result;
pub mod scale;
pub mod selection;
pub mod setup;
pub mod solve;
pub mod statistics;
pub mod weighting;

pub use calibration::calibrate;
pub use candidates::calibrate_by_held_out;
pub use controller_model::{
    ControllerModel, ControllerParameter, identify_controller_model, identify_controller_model_with,
};
pub use gate::calibrate_gated;
pub use observation::{Observation, by_region, observations, outside_limits};
pub use options::{CalibrationOptions, Loss, SelectMode, Selection};
pub use problem::IdentificationProblem;
pub use range::{EXIT_OUTSIDE_RANGE, fitted_range, outside_range, range_summary, range_warning};
pub use refit::{refit_parameters, registration_parameters};
pub use registration::{
    base_of, registered_controller_frame, seed_base, seed_base_and_tool, start_delta,
    tool_point_parameters,
};
pub use result::{
    Calibration, Candidate, CandidateComparison, ClassTrial, Correlation, CorrelationMatrix,
    CrossValidation, DroppedParameter, Gate, Outlier, ParameterResult,
};
pub use statistics::{ErrorStats, position_errors};
