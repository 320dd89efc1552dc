//! Where a calibration holds: the joint ranges and TCP box of the points it was fitted on
//! (`[calibrated_range]` of the calibrated TOML), and the points of a file that lie outside a
//! model's range.

use nalgebra::Isometry3;
use robcal_sdk::model::{CalibratedRange, RangeExcess, RobotModelFile, describe_excesses};

use super::Observation;

/// Exit code of a command given `--strict` when a point lies outside the calibrated range
/// (without `--strict` such points are warnings).
pub const EXIT_OUTSIDE_RANGE: u8 = 3;

/// The range of the points a calibration of `model` is given: their model joints, and their
/// measured positions placed in the controller's base frame by `controller_frame`
/// (measuring ← controller). `None` without points.
pub fn fitted_range(
    model: &RobotModelFile,
    observations: &[Observation],
    controller_frame: &Isometry3<f64>,
) -> Option<CalibratedRange> {
    let to_controller = controller_frame.inverse();
    CalibratedRange::of(
        &model.chain().joint_kinds(),
        observations.iter().map(|o| o.joints.as_slice()),
        observations.iter().map(|o| to_controller * o.position),
    )
}

/// Per observation, how it lies outside `model`'s calibrated range (its joints and its
/// measured position); all empty when the model records no range.
pub fn outside_range(
    model: &RobotModelFile,
    observations: &[Observation],
) -> Vec<Vec<RangeExcess>> {
    observations
        .iter()
        .map(|o| model.outside_calibrated_range(Some(&o.joints), Some(&o.position)))
        .collect()
}

/// The warning for one point outside the range, at `at` (`file:line`, or `file:line: name`):
/// `at: outside the calibrated range: model joint 2 = … outside […]; …`.
pub fn range_warning(at: &str, excesses: &[RangeExcess]) -> String {
    format!(
        "{at}: outside the calibrated range: {}",
        describe_excesses(excesses)
    )
}

/// The summary after the per-point warnings: how many of how many points lie outside, and
/// what that means.
pub fn range_summary(outside: usize, points: usize, what: &str) -> String {
    format!(
        "{outside} of {points} {what} lie outside the range the model was calibrated on \
         ([calibrated_range]): the model extrapolates there"
    )
}
