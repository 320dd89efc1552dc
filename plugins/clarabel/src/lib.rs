//! Bounded trust-region Gauss–Newton solver, each step a Clarabel QP/SOCP.
//!
//! [`BoundedGaussNewton`] implements [`robcal_sdk::Solver`] for identification problems with
//! box bounds on the error parameters (the project's "constrained identification"). Each
//! iteration solves the convex subproblem
//!
//! ```text
//! min ½‖JΔx + r‖² + ½μ‖Δx‖²   s.t.   lo ≤ x + Δx ≤ hi,   ‖DΔx‖ ≤ Δ
//! ```
//!
//! with the Clarabel interior-point solver (a nonnegative cone for the bounds, a zero cone for
//! parameters fixed by lo = hi, a second-order cone for the trust region), and adapts the
//! trust radius Δ from the ratio of actual to predicted cost reduction.
//!
//! ```
//! use robcal_clarabel::BoundedGaussNewton;
//! let solver = BoundedGaussNewton::from_settings("max_iterations = 50\n[bounds]\n\"2.Tx\" = [-5.0, 5.0]").unwrap();
//! assert_eq!(solver.settings().max_iterations, 50);
//! ```

pub mod bounds;
pub mod settings;
pub mod solver;
pub mod stopping;
pub mod subproblem;

pub use bounds::BoxBounds;
pub use settings::Settings;
pub use solver::BoundedGaussNewton;
pub use stopping::StoppingCriteria;

robcal_sdk::export_plugin! {
    name: "clarabel",
    solver "clarabel": "Bounded trust-region Gauss–Newton, each step a Clarabel QP/SOCP"
        => BoundedGaussNewton::from_settings,
}
