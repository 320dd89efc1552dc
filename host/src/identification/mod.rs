//! Parameter identification (the paper's Eqs. 4–6): observations, the least-squares problem
//! handed to a solver plugin, the base registration that starts every fit, statistics, and the
//! controller-model identification of Table 2.

pub mod analysis;
pub mod calibration;
pub mod controller_model;
pub mod evaluation;
pub mod gate;
pub mod kfold;
pub mod observation;
pub mod problem;
pub mod range;
pub mod refit;
pub mod registration;
pub mod statistics;

pub use calibration::{
    Calibration, CalibrationOptions, Correlation, CorrelationMatrix, DroppedParameter, Loss,
    Outlier, ParameterResult, Selection, calibrate,
};
pub use controller_model::{
    ControllerModel, ControllerParameter, identify_controller_model, identify_controller_model_with,
};
pub use gate::{Gate, calibrate_gated};
pub use observation::{Observation, by_region, observations, outside_limits};
pub use problem::IdentificationProblem;
pub use range::{EXIT_OUTSIDE_RANGE, fitted_range, outside_range, range_summary, range_warning};
pub use refit::refit_parameters;
pub use registration::{
    base_of, registered_controller_frame, seed_base, seed_base_and_tool, tool_point_parameters,
};
pub use statistics::{ErrorStats, position_errors};
