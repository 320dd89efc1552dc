//! Bounded trust-region Gauss-Newton solver, each step a Clarabel QP/SOCP
