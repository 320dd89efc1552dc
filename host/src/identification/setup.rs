//! The fixed inputs of one calibration — the model's chain and error parameters, the points,
//! the settings — and the least-squares problems every stage builds from them.

use robcal_sdk::kinematics::Chain;
use robcal_sdk::model::RobotModelFile;

use super::options::CalibrationOptions;
use super::preference::{one_tool_orientation, preference};
use super::scale::Scale;
use super::{IdentificationProblem, Observation};

/// What every stage of one calibration shares.
#[derive(Debug)]
pub struct Setup<'a> {
    /// The model identified.
    pub model: &'a RobotModelFile,
    /// Its chain.
    pub chain: &'a Chain,
    /// Every point of the calibration.
    pub observations: &'a [Observation],
    /// The settings.
    pub options: &'a CalibrationOptions,
    /// Error parameter names, δ order.
    pub names: Vec<String>,
    /// Prior σ per error parameter (internal units), `None` = none.
    pub priors: Vec<Option<f64>>,
    /// Bounds per error parameter (internal units).
    pub bounds: Vec<(f64, f64)>,
    /// The order of preference over the error parameters (indices into δ): of a group the data
    /// cannot tell apart, the first is fitted (`super::preference`).
    pub order: Vec<usize>,
    /// The points hold the tool at one orientation (`super::preference`): the tool point
    /// and the base's translation are then one direction.
    pub one_orientation: bool,
}

impl<'a> Setup<'a> {
    /// The setup of calibrating `model` on `observations`; an error when there is nothing to
    /// fit or nothing to fit to.
    pub fn new(
        model: &'a RobotModelFile,
        observations: &'a [Observation],
        options: &'a CalibrationOptions,
    ) -> anyhow::Result<Setup<'a>> {
        let chain = model.chain();
        let names = model.parameter_names();
        if names.is_empty() {
            anyhow::bail!(
                "model `{}` marks no error parameter to identify",
                model.name()
            );
        }
        if observations.is_empty() {
            anyhow::bail!("no observations to identify from");
        }
        let joints: Vec<Vec<f64>> = observations.iter().map(|o| o.joints.clone()).collect();
        let one_orientation = one_tool_orientation(chain, &joints);
        Ok(Setup {
            chain,
            observations,
            options,
            names,
            priors: model.prior_sigmas(),
            bounds: model.bounds(),
            order: preference(model, one_orientation),
            one_orientation,
            model,
        })
    }

    /// Number of error parameters n.
    pub fn parameter_count(&self) -> usize {
        self.names.len()
    }

    /// The problem over `observations` (every point, or one fold's) with their robust weights
    /// `robust`, rows scaled by `scale`, starting at δ = `start`, the solver moving `free`; with
    /// the prior rows when `priors`.
    pub fn problem<'b>(
        &'b self,
        observations: &'b [Observation],
        robust: &[f64],
        scale: &Scale,
        start: &[f64],
        free: &[usize],
        priors: bool,
    ) -> IdentificationProblem<'b> {
        let p = IdentificationProblem::new(
            self.chain,
            observations,
            start.to_vec(),
            self.bounds.clone(),
            scale.orientation_weight(self.options),
        )
        .with_weights(scale.row_weights(observations, self.options, robust))
        .restrict(free.to_vec());
        if priors {
            p.with_priors(&self.priors, scale.sigma_ref)
        } else {
            p
        }
    }

    /// The problem over every point (see [`Setup::problem`]).
    pub fn full_problem(
        &self,
        robust: &[f64],
        scale: &Scale,
        start: &[f64],
        free: &[usize],
        priors: bool,
    ) -> IdentificationProblem<'_> {
        self.problem(self.observations, robust, scale, start, free, priors)
    }
}
