//! The settings of a calibration and their defaults: the robust loss, which directions are
//! fitted ([`Selection`], the rule of [`super::selection`]) and how `identify` chooses the
//! parameters ([`SelectMode`]).

use serde::Serialize;

/// Default Huber threshold on the standardised point residual t (see [`Loss`]).
pub const DEFAULT_HUBER_K: f64 = 2.0;
/// Default standardised point residual t above which a point is reported as an outlier.
pub const DEFAULT_OUTLIER_THRESHOLD: f64 = 3.0;

/// The loss on each point's standardised residual t = ‖(M − P)/σ‖/√3 (per-axis σ).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "kebab-case", tag = "kind", content = "k")]
pub enum Loss {
    /// Plain least squares.
    Squared,
    /// Huber: quadratic up to t = k, linear beyond (weight k/t).
    Huber(f64),
}

/// Settings of a calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationOptions {
    /// Weight of orientation residuals (mm per rad), when orientation is measured and no
    /// `orientation_sigma` is given.
    pub orientation_weight: f64,
    /// Measurement σ of orientation (rad per axis); when set, orientation rows are weighted
    /// σ_ref/σ_orientation instead of `orientation_weight`. A point's own
    /// [`super::Observation::rotation_sigma`] overrides both for its rows.
    pub orientation_sigma: Option<f64>,
    /// Seed the base link from a rigid registration before iterating.
    pub seed_base: bool,
    /// Also register the tool point (with the base, alternated): a tool far from nominal
    /// starts where it is; the registration is then the "before" reference.
    pub seed_tool: bool,
    /// Return an unconverged fit (iteration limit) instead of failing.
    pub accept_unconverged: bool,
    /// Which directions are fitted.
    pub selection: Selection,
    /// Robust loss.
    pub loss: Loss,
    /// Standardised point residual t above which a point is reported.
    pub outlier_threshold: f64,
    /// The device's stated position σ per axis (mm); `None` = estimated from the data (MAD).
    pub measurement_sigma: Option<f64>,
}

impl Default for CalibrationOptions {
    fn default() -> Self {
        CalibrationOptions {
            orientation_weight: 500.0,
            orientation_sigma: None,
            seed_base: true,
            seed_tool: true,
            accept_unconverged: false,
            selection: Selection::default(),
            loss: Loss::Huber(DEFAULT_HUBER_K),
            outlier_threshold: DEFAULT_OUTLIER_THRESHOLD,
            measurement_sigma: None,
        }
    }
}

/// Default of [`Selection::max_prior_ratio`]: only a parameter the data do not inform at all
/// stays at nominal. A parameter the prior holds costs the fit nothing, while fixing one the
/// data inform a little moves its share of an observed combination onto parameters whose
/// priors then pull the wrong way (on a fixed-orientation IRB2000 set, 0.9 made the MAP fit's
/// held-out error worse than least squares').
pub const DEFAULT_MAX_PRIOR_RATIO: f64 = 1.0;
/// Default of [`Selection::folds`]: up to 100 points, every point is a fold of its own
/// (leave-one-out), so the test on the per-fold differences has a sample per point.
pub const DEFAULT_FOLDS: usize = 100;

/// Default of [`Selection::assumed_mm`] and of `[plan] prior_mm`: 1 mm, as the virtual cell
/// draws an IRB2000-class arm's length errors.
pub const DEFAULT_ASSUMED_MM: f64 = 1.0;
/// Default of [`Selection::assumed_deg`] and of `[plan] prior_deg`: 0.3°, as the virtual cell
/// draws its angle errors. On synthetic IRB2000 sets with such errors (8 seeds, model error at
/// poses tilted up to 30°) the rule fitted 12 noisy poses to 0.222 mm where 0.1° gave 0.250
/// (every parameter fitted: 0.240), and 27 poses to 0.0489 mm either way (all: 0.0494).
pub const DEFAULT_ASSUMED_DEG: f64 = 0.3;

/// Which directions a calibration fits (the rule: [`super::selection`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Selection {
    /// The numerical guard: a parameter is left out when it adds a direction whose relative
    /// singular value (columns scaled to unit norm, prior rows included) is below this.
    pub min_singular_ratio: f64,
    /// A parameter with a prior is fitted only when its posterior standard error is below
    /// this fraction of its prior σ.
    pub max_prior_ratio: f64,
    /// Folds of the cross-validation that decides the parameters without a prior (fewer
    /// points: one fold each); 0 fits every parameter the guard keeps (a set named by the user:
    /// `--refit`, a candidate set).
    pub folds: usize,
    /// Error magnitude assumed for a length parameter without a prior (mm), as the planner and
    /// `analyze` assume it: one the data determine less well than this is fitted only when the
    /// cross-validation shows that it lowers the held-out error.
    pub assumed_mm: f64,
    /// The same for an angle parameter (deg).
    pub assumed_deg: f64,
}

impl Default for Selection {
    fn default() -> Self {
        Selection {
            min_singular_ratio: DEFAULT_MIN_SINGULAR_RATIO,
            max_prior_ratio: DEFAULT_MAX_PRIOR_RATIO,
            folds: DEFAULT_FOLDS,
            assumed_mm: DEFAULT_ASSUMED_MM,
            assumed_deg: DEFAULT_ASSUMED_DEG,
        }
    }
}

impl Selection {
    /// The rule in words, with its figures, for the output of every command.
    pub fn statement(&self) -> String {
        let data = if self.folds > 0 {
            format!(
                "without a prior: when the data determine it to better than {} mm / {}° (standard error), unless {}-fold cross-validation (one point a fold up to {2} points) shows that leaving it out lowers the held-out error by more than one standard error; determined less well, only when it shows that fitting it lowers the held-out error by that much",
                self.assumed_mm, self.assumed_deg, self.folds
            )
        } else {
            "without a prior: whenever the guard keeps it (a named set)".to_string()
        };
        format!(
            "selection: a parameter is fitted {data}; with a prior: when its posterior σ < {} × prior σ; numerical guard: relative singular value ≥ {:e} (min_singular_ratio)",
            self.max_prior_ratio, self.min_singular_ratio
        )
    }

    /// The error magnitude assumed for a parameter of `kind` without a prior (internal units:
    /// mm or rad).
    pub fn assumed(&self, kind: robcal_sdk::kinematics::StepKind) -> f64 {
        if kind.is_rotation() {
            self.assumed_deg.to_radians()
        } else {
            self.assumed_mm
        }
    }
}

/// Default of [`Selection::min_singular_ratio`]. Directions real pose sets determine
/// have relative singular values (unit-scaled columns) of 1e-5 and more: 2.1e-6 is the weakest
/// seen, on a 600 mm IRB2000 cube whose tool tilts by only 0.1°; with one fixed orientation the
/// weakest is 7e-5 (200 mm cube). Directions no data determine come out of the triangular
/// factor at 1e-13 and below (of the normal matrix, at 1e-8: the planner's eigenvalues, which
/// this threshold squared must clear). 1e-7 sits between, far from both.
pub const DEFAULT_MIN_SINGULAR_RATIO: f64 = 1e-7;

/// How `identify` (and a job) chooses the parameters it fits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SelectMode {
    /// The selection rule of [`super::selection`]: guard, priors, linearised k-fold on the
    /// parameters without a prior.
    Rule,
    /// The candidate sets compared by exact k-fold held-out error ([`super::candidates`]).
    Cv,
}

impl SelectMode {
    /// `rule` or `cv`; `what` names the setting in the error.
    pub fn parse(text: &str, what: &str) -> anyhow::Result<SelectMode> {
        match text {
            "rule" => Ok(SelectMode::Rule),
            "cv" => Ok(SelectMode::Cv),
            other => anyhow::bail!("{what} `{other}`: expected `rule` or `cv`"),
        }
    }
}
