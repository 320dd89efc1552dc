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
//! Each subproblem is first solved at tight Clarabel tolerances (1e-10) and, if Clarabel stalls
//! there (it can when parameters are nearly unidentifiable), once more at its defaults (1e-8);
//! any status but `Solved`/`AlmostSolved` after that is an error naming the status.
//! Unidentifiable parameter combinations make the iteration crawl along the flat valley they
//! span: remove them first (identifiability analysis), or raise `mu`.
//!
//! ```
//! use robcal_clarabel::BoundedGaussNewton;
//! let solver = BoundedGaussNewton::from_settings("max_iterations = 50\n[bounds]\n\"2.Tx\" = [-5.0, 5.0]").unwrap();
//! assert_eq!(solver.settings().max_iterations, 50);
//! ```

pub mod bounds;
pub mod settings;
pub mod solver;
pub mod subproblem;

pub use bounds::BoxBounds;
pub use settings::Settings;
pub use solver::BoundedGaussNewton;

robcal_sdk::export_plugin! {
    name: "clarabel",
    solver "clarabel": "Bounded trust-region Gauss–Newton, each step a Clarabel QP/SOCP"
        => BoundedGaussNewton::from_settings,
}
