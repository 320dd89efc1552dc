//! A job's settings resolved once, before anything moves: defaults filled in, every value
//! checked, each typed for the stage that takes it. The job file ([`crate::job`]) only parses
//! what it reads and checks its ranges; the stages after [`super::resolve`] take these and
//! never the raw [`Job`].

use anyhow::bail;
use robcal_sdk::model::RobotModelFile;

use crate::identification::gate::DEFAULT_FOLDS;
use crate::identification::options::DEFAULT_FOLDS as DEFAULT_SELECTION_FOLDS;
use crate::identification::options::{
    DEFAULT_HUBER_K, DEFAULT_MAX_PRIOR_RATIO, DEFAULT_MIN_SINGULAR_RATIO, DEFAULT_OUTLIER_THRESHOLD,
};
use crate::identification::{CalibrationOptions, Loss, SelectMode, Selection};
use crate::job::{IdentificationSection, Job, payload};

/// Weight of orientation residuals (mm per rad) when neither the job nor the device gives
/// one: 0.5 mm of position per mrad of orientation.
pub const DEFAULT_ORIENTATION_WEIGHT: f64 = 500.0;

/// How every fit of a job runs (`[identification]`, `[payload]`, `[controller_model]` and
/// `[plan] orientation_weight`).
#[derive(Debug, Clone)]
pub struct IdentificationSettings {
    /// The calibration options, orientation rows weighted by `[plan] orientation_weight` or
    /// [`DEFAULT_ORIENTATION_WEIGHT`]; [`Self::options`] puts the device's weight in when the
    /// job gives none.
    options: CalibrationOptions,
    /// `[plan] orientation_weight` (mm per rad), when the job gives one.
    orientation_weight: Option<f64>,
    /// Folds of the held-out gate on the compliance class.
    pub gate_folds: usize,
    /// How the parameters are chosen (`[identification] select`).
    pub select: SelectMode,
    /// The model identified: the nominal one with the job's payload and the compliances it
    /// tries (the gate keeps or drops them).
    pub model: RobotModelFile,
    /// `[controller_model]`: the parameters to identify (`None`: Table 2's), when the job
    /// has the section.
    pub controller_model: Option<Option<Vec<String>>>,
}

impl IdentificationSettings {
    /// The settings of `job` for the nominal `model`; an out-of-range value is an error naming
    /// its key.
    pub fn resolve(job: &Job, model: &RobotModelFile) -> anyhow::Result<IdentificationSettings> {
        let weight = job.plan.orientation_weight;
        Ok(IdentificationSettings {
            options: identification_options(job, weight.unwrap_or(DEFAULT_ORIENTATION_WEIGHT))?,
            orientation_weight: weight,
            gate_folds: job.identification.gate_folds.unwrap_or(DEFAULT_FOLDS),
            select: SelectMode::parse(
                job.identification.select.as_deref().unwrap_or("rule"),
                "[identification] select",
            )?,
            model: identification_model(job, model)?,
            controller_model: job.controller_model.as_ref().map(|c| c.params.clone()),
        })
    }

    /// The calibration options, orientation rows weighted by the job's weight, else by
    /// `device_weight` (the devices' stated position σ over orientation σ, mm per rad), else
    /// by [`DEFAULT_ORIENTATION_WEIGHT`].
    pub fn options(&self, device_weight: Option<f64>) -> CalibrationOptions {
        CalibrationOptions {
            orientation_weight: self
                .orientation_weight
                .or(device_weight)
                .unwrap_or(DEFAULT_ORIENTATION_WEIGHT),
            ..self.options
        }
    }

    /// The rank threshold of every fit and analysis of the job (relative singular value).
    pub fn min_singular_ratio(&self) -> f64 {
        self.options.selection.min_singular_ratio
    }
}

/// The calibration settings of `[identification]`, orientation rows weighted
/// `orientation_weight` (mm per rad), the error magnitudes a parameter without a prior is
/// judged by taken from `[plan]` (`prior_mm`, `prior_deg`), as `check` predicts with them; an
/// out-of-range value is an error naming its key.
pub fn identification_options(
    job: &Job,
    orientation_weight: f64,
) -> anyhow::Result<CalibrationOptions> {
    let section: &IdentificationSection = &job.identification;
    let positive = |v: f64, key: &str| -> anyhow::Result<f64> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            bail!("[identification] {key} is {v}, expected a positive number")
        }
    };
    let loss = match section.loss.as_deref().unwrap_or("huber") {
        "huber" => Loss::Huber(positive(
            section.huber_k.unwrap_or(DEFAULT_HUBER_K),
            "huber_k",
        )?),
        "squared" => Loss::Squared,
        other => bail!("[identification] loss `{other}`: expected \"huber\" or \"squared\""),
    };
    let max_prior_ratio = section.max_prior_ratio.unwrap_or(DEFAULT_MAX_PRIOR_RATIO);
    if !(max_prior_ratio > 0.0 && max_prior_ratio <= 1.0) {
        bail!("[identification] max_prior_ratio is {max_prior_ratio}, expected a number in (0, 1]");
    }
    let min_singular_ratio = section
        .min_singular_ratio
        .unwrap_or(DEFAULT_MIN_SINGULAR_RATIO);
    if !(0.0..1.0).contains(&min_singular_ratio) {
        bail!(
            "[identification] min_singular_ratio is {min_singular_ratio}, expected a number in [0, 1)"
        );
    }
    let outlier_threshold = section
        .outlier_threshold
        .unwrap_or(DEFAULT_OUTLIER_THRESHOLD);
    let folds = section.folds.unwrap_or(DEFAULT_SELECTION_FOLDS);
    if folds == 1 {
        bail!("[identification] folds is 1, expected 0 (no cross-validation) or at least 2");
    }
    Ok(CalibrationOptions {
        orientation_weight,
        accept_unconverged: section.accept_unconverged,
        selection: Selection {
            min_singular_ratio,
            max_prior_ratio,
            folds,
            assumed_mm: job.plan.prior_mm,
            assumed_deg: job.plan.prior_deg,
        },
        loss,
        outlier_threshold: positive(outlier_threshold, "outlier_threshold")?,
        measurement_sigma: section
            .measurement_sigma
            .map(|s| positive(s, "measurement_sigma"))
            .transpose()?,
        ..CalibrationOptions::default()
    })
}

/// The model the job identifies: `model` with the job's payload and the compliances of
/// `[identification] compliance` identified. A bad payload or link is an error naming the
/// key.
fn identification_model(job: &Job, model: &RobotModelFile) -> anyhow::Result<RobotModelFile> {
    let section = &job.identification;
    let mut out = model.clone();
    if let Some(p) = &job.payload {
        out = out.with_payload(Some(payload(p.kg, p.com, "[payload]")?));
    }
    if let Some(p) = section.compliance_prior
        && !(p.is_finite() && p > 0.0)
    {
        bail!("[identification] compliance_prior is {p}, expected a positive number (rad/(N·m))");
    }
    let folds = section.gate_folds.unwrap_or(DEFAULT_FOLDS);
    if folds < 2 {
        bail!("[identification] gate_folds is {folds}, expected at least 2");
    }
    if !section.compliance.is_empty() {
        out = out
            .with_compliance(&section.compliance, section.compliance_prior)
            .map_err(|e| anyhow::anyhow!("[identification] compliance: {}", e.message))?;
    }
    Ok(out)
}

/// A calibration region of the job (`[[volume]]`), in job order.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// The volume's name.
    pub name: String,
    /// Cube side (mm).
    pub side_mm: f64,
}

/// Everything the stages after resolve take from the job.
#[derive(Debug, Clone)]
pub struct Settings {
    /// How every fit runs.
    pub identification: IdentificationSettings,
    /// The calibration regions, in job order.
    pub regions: Vec<Region>,
    /// `[validation]`: whether validation targets are sent.
    pub validate: bool,
}

impl Settings {
    /// The settings of `job` for the nominal `model`.
    pub fn resolve(job: &Job, model: &RobotModelFile) -> anyhow::Result<Settings> {
        Ok(Settings {
            identification: IdentificationSettings::resolve(job, model)?,
            regions: job
                .volumes
                .iter()
                .map(|v| Region {
                    name: v.name.clone(),
                    side_mm: v.side,
                })
                .collect(),
            validate: job.validation.is_some(),
        })
    }
}
