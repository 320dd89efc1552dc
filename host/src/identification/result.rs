//! What a calibration produces: each parameter's result, the outliers, the correlations, and
//! the reports of the stages that decided what was fitted (the selection's cross-validation,
//! the held-out gate, the comparison of candidate sets).

use robcal_sdk::kinematics::ParameterRole;
use serde::Serialize;

use super::ErrorStats;
use super::options::{Loss, Selection};

/// The unit of a compliance parameter (`ParameterResult::unit`).
pub const COMPLIANCE_UNIT: &str = "rad/(N·m)";

/// One identified parameter, in file units (mm, deg, or rad/(N·m) for a compliance).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ParameterResult {
    /// `<link>.<step>`.
    pub name: String,
    /// What it corrects: `tool-point`, `tool-orientation`, `joint-offset`, `link`, `base`,
    /// `compliance`.
    pub role: ParameterRole,
    /// `mm`, `deg` or [`COMPLIANCE_UNIT`].
    pub unit: String,
    /// Nominal value.
    pub nominal: f64,
    /// Identified error δ.
    pub delta: f64,
    /// Posterior standard error of δ: σ_ref·√diag((JᵀJ)⁻¹) over the fitted parameters, prior
    /// rows included; `None` for a parameter that was not fitted.
    pub std_error: Option<f64>,
    /// Whether δ was fitted (not dropped by the selection, see `dropped`).
    pub identifiable: bool,
    /// Whether δ ended on one of its bounds.
    pub at_bound: bool,
    /// Prior σ (mm or deg), when the model gives one.
    #[serde(default)]
    pub prior: Option<f64>,
    /// How much the data informed δ: 1 − σ_post²/σ_prior² (0 = not at all, 1 = the prior
    /// played no part); `None` without a prior or when not fitted.
    #[serde(default)]
    pub data_informed: Option<f64>,
    /// Fitted but weakly determined: informed less than half by the data, or correlated
    /// |ρ| ≥ 0.99 with another fitted parameter.
    #[serde(default)]
    pub weak: bool,
}

/// A point whose standardised residual exceeds the outlier threshold.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Outlier {
    /// Left out of the fit (Huber loss: its weight is 0) rather than only reported (squared
    /// loss keeps every point).
    pub left_out: bool,
    /// Index of the point among the fitted observations (0-based).
    pub index: usize,
    /// Its line in the measurement file (0 when not read from a file).
    pub line: u64,
    /// |M − P| at the solution (mm).
    pub residual_mm: f64,
    /// Standardised residual t = ‖(M − P)/σ‖/√3.
    pub standardised: f64,
}

/// A strongly correlated pair of fitted parameters.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Correlation {
    /// The two parameters.
    pub parameters: [String; 2],
    /// Their posterior correlation coefficient ρ.
    pub rho: f64,
}

/// The posterior correlation matrix of the fitted parameters.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CorrelationMatrix {
    /// The fitted parameters, in the model's order: the rows and columns of `rho`.
    pub parameters: Vec<String>,
    /// ρ_ab = C_ab/√(C_aa·C_bb) of the posterior covariance C (1 on the diagonal).
    pub rho: Vec<Vec<f64>>,
}

/// What a calibration produced.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// δ at the solution (internal units, the chain's error-parameter order).
    pub delta: Vec<f64>,
    /// δ of the reference model: nominal with the base (and tool point, when seeded)
    /// registered (zeros if not seeded).
    pub reference_delta: Vec<f64>,
    /// The solver's answer (the last solve; `iterations` summed over every solve).
    pub solution: robcal_sdk::Solution,
    /// Whether the solver's stop was a convergence (false only with `accept_unconverged`).
    pub converged: bool,
    /// Per-parameter results.
    pub parameters: Vec<ParameterResult>,
    /// Parameters not fitted, with the criterion each failed.
    pub dropped: Vec<DroppedParameter>,
    /// The selection thresholds used.
    pub selection: Selection,
    /// Identifiability of the data alone at the start point (rank by the numerical guard
    /// `selection.min_singular_ratio`; of each group, the members left out by the order of
    /// preference).
    pub identifiability: robcal_sdk::kinematics::identifiability::Identifiability,
    /// The cross-validation that decided the parameters without a prior, when it ran.
    pub cross_validation: Option<CrossValidation>,
    /// The comparison of candidate sets, when the calibration came from `--select cv`.
    pub candidates: Option<CandidateComparison>,
    /// Eq. 8 on the fitted data for the reference model.
    pub before: ErrorStats,
    /// Eq. 8 on the fitted data for the calibrated model.
    pub after: ErrorStats,
    /// σ̂ = √(‖r_data‖²/(m − n_fitted)): the weighted residual standard deviation (mm).
    pub sigma: f64,
    /// σ_ref: the measurement σ per axis the rows are scaled to (mm), stated or estimated.
    pub scale: f64,
    /// Whether `scale` was estimated from the data (median absolute residual).
    pub scale_estimated: bool,
    /// The median σ per axis the points state (mm), when any does: their rows are weighted
    /// against each other by it.
    pub stated_sigma: Option<f64>,
    /// The loss used.
    pub loss: Loss,
    /// Reweighting rounds run.
    pub rounds: usize,
    /// Points whose standardised residual exceeds the threshold (left out under Huber).
    pub outliers: Vec<Outlier>,
    /// Pairs of fitted parameters with |ρ| ≥ 0.9, largest first.
    pub correlations: Vec<Correlation>,
    /// Every fitted parameter's correlation with every other.
    pub correlation_matrix: CorrelationMatrix,
    /// The held-out gate on the compliance class, when the model identifies compliances and
    /// the fit went through [`super::gate::calibrate_gated`].
    pub gate: Option<Gate>,
}

/// A parameter the selection left at its start value, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DroppedParameter {
    /// `<link>.<step>`.
    pub name: String,
    /// The criterion it failed, with the figures.
    pub reason: String,
}

/// One candidate set as the comparison tried it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// `registration`, `joint-offsets`, `full` or `selected`.
    pub name: String,
    /// The parameters it may fit (`selected`: those the rule may choose from).
    pub parameters: Vec<String>,
    /// Eq. 8 of its held-out errors (every point once, mm); `None` when a fold's fit failed.
    pub held_out: Option<ErrorStats>,
    /// Why a fold's fit failed.
    pub failure: Option<String>,
    /// Whether it was chosen.
    pub chosen: bool,
}

/// What the comparison tried and chose.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CandidateComparison {
    /// `k-fold over points`, or `leave one session out` / `leave one region out`.
    pub method: String,
    /// Folds.
    pub folds: usize,
    /// Points, each held out once.
    pub points: usize,
    /// The candidates, simplest first.
    pub candidates: Vec<Candidate>,
    /// The decision in words, with the figures.
    pub decision: String,
}

impl CandidateComparison {
    /// The comparison as text lines for the terminal.
    pub fn lines(&self) -> String {
        let mut out = format!(
            "model selection by held-out error ({}, {} folds, {} points):\n",
            self.method, self.folds, self.points
        );
        out.push_str(&format!(
            "  {:<14} {:>10} {:>24}\n",
            "candidate", "parameters", "held-out Ē ± σ (mm)"
        ));
        for c in &self.candidates {
            let held = c.held_out.map_or_else(
                || format!("fit failed: {}", c.failure.as_deref().unwrap_or("?")),
                |s| format!("{:.4} ± {:.4}", s.mean, s.std_dev),
            );
            out.push_str(&format!(
                "  {:<14} {:>10} {:>24}{}\n",
                c.name,
                c.parameters.len(),
                held,
                if c.chosen { "  chosen" } else { "" }
            ));
        }
        out.push_str(&format!("  {}\n", self.decision));
        out
    }
}

/// What the cross-validation of the parameters without a prior decided.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CrossValidation {
    /// Folds (point i in fold i mod k).
    pub folds: usize,
    /// Points, each held out once.
    pub points: usize,
    /// Held-out RMS of the weighted point residuals (mm) with every parameter the guard keeps,
    /// the rows linearised at the start.
    pub held_out_all_mm: f64,
    /// The same with the parameters kept, linearised at the fit.
    pub held_out_kept_mm: f64,
    /// The parameters without a prior left out, in the order the search left them out (at the
    /// start, then at the fit).
    pub left_out: Vec<String>,
}

/// The improvement must exceed this many standard errors of the mean per-point difference.
pub const NOISE_FACTOR: f64 = 2.0;

/// One class of error parameters as the gate tried it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ClassTrial {
    /// `geometric` or `compliance`.
    pub class: String,
    /// The class's parameters (`<link>.<step>`, `<link>.c`).
    pub parameters: Vec<String>,
    /// Whether the final model identifies them.
    pub kept: bool,
    /// Eq. 8 of the held-out errors of the model with this class (and the ones before it), mm;
    /// `None` when a fold's fit failed.
    pub held_out: Option<ErrorStats>,
}

/// What the gate tried and decided.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Gate {
    /// How held-out errors were made: `k-fold` on the calibration points.
    pub method: String,
    /// Number of folds.
    pub folds: usize,
    /// Number of held-out predictions per model (every calibration point once).
    pub points: usize,
    /// The classes tried, in order: geometric first.
    pub classes: Vec<ClassTrial>,
    /// Mean per-point held-out improvement d̄ = mean(e_geo − e_comp) (mm).
    pub improvement_mm: f64,
    /// The noise it must exceed: 2 × standard error of d̄ (mm).
    pub noise_mm: f64,
    /// The decision in words, with the figures.
    pub decision: String,
}

impl Gate {
    /// The gate as text lines for the terminal.
    pub fn lines(&self) -> String {
        let mut out = format!(
            "held-out gate ({}-fold on {} calibration points; kept when the mean improvement exceeds {NOISE_FACTOR} standard errors):\n",
            self.folds, self.points
        );
        for c in &self.classes {
            let held = c.held_out.map_or("fit failed".to_string(), |s| {
                format!("{:.4} ± {:.4} mm", s.mean, s.std_dev)
            });
            out.push_str(&format!(
                "  {:<11} {:>2} parameters  held-out {held}  {}\n",
                c.class,
                c.parameters.len(),
                if c.kept { "kept" } else { "dropped" }
            ));
        }
        out.push_str(&format!("  {}\n", self.decision));
        out
    }

    /// Whether the compliance class was kept.
    pub fn compliance_kept(&self) -> bool {
        self.classes
            .iter()
            .any(|c| c.class == "compliance" && c.kept)
    }
}
