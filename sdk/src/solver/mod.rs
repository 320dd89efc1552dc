//! Pieces every least-squares [`Solver`](crate::Solver) shares: settings parsing, stopping
//! criteria, and the parameter statistics (standard errors, identifiability) that reports show.
//!
//! Pure math on `nalgebra` types: no files, no plugins.

pub mod covariance;
pub mod normal;
pub mod settings;
pub mod stopping;
pub mod triangular;

pub use covariance::{
    DEFAULT_RANK_TOLERANCE, IDENTIFIABILITY_TOLERANCE, ParameterStatistics, UnitCovariance,
    unit_covariance,
};
pub use normal::{NormalEquations, RowBlock, RowSink, accumulate_rows};
pub use settings::{parse_settings, require_open_interval, require_positive};
pub use stopping::{
    Convergence, StepMeasures, StoppingCriteria, cost_reduction, predicted_reduction,
    scaled_gradient, scaled_gradient_normal, scaled_norm, stalled,
};
pub use triangular::TriangularFactor;
