//! Levenberg–Marquardt solver (Eq. 6 of Ginani & Motta).
//!
//! Minimises ½‖r(x)‖² for a [`robcal_sdk::Problem`]: each iteration solves the damped normal
//! equations Δx = −(JᵀJ + μD)⁻¹ Jᵀr, with D = I (the paper's form) or D = diag(JᵀJ)
//! (Marquardt's scaling), and adapts μ by the formation law of Eq. 6: μ₀ = 0.001, μ ← μ·λ when
//! the step does not lower ‖r‖ (step rejected, x kept), μ ← μ/λ when it does (step accepted),
//! 2.5 < λ < 10. Settings come as TOML text, see [`LmSettings`].
//!
//! Parameter statistics for reports (standard errors, identifiability) are shared with the other
//! solvers and live in [`robcal_sdk::solver`].

mod damping;
mod settings;
mod solver;
mod step;

pub use damping::{Damping, MU_MAX, MU_MIN};
pub use settings::{LAMBDA_RANGE, LmSettings, Scaling};
pub use solver::{IterationObserver, LevenbergMarquardt};
pub use step::LinearSolve;
