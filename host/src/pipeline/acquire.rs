//! Stage 2, acquire: move to every planned point, read the controller and the device, and
//! journal each point before the robot moves again.

use anyhow::{Context, bail};
use robcal_sdk::kinematics::{Chain, fixed_xyz_from_rotation};
use robcal_sdk::model::RobotModelFile;
use robcal_sdk::{MeasurementDevice, RobotController};

use super::expected::ExpectedPosition;
use super::observer::Observer;
use crate::identification::Observation;
use crate::io::journal::{Journal, JournalEntry, now};
use crate::io::limits::{MAX_ANGLE_DEG, MAX_LENGTH_MM};
use crate::io::units::{joint_unit, joints_from_file, joints_to_file, model_joints_from_file};
use crate::plan::Plan;
use crate::role::Role;

/// Largest joint difference accepted between a target and what the controller then reports
/// (rad / mm): beyond it the robot did not get there and the point must not be recorded.
const ARRIVAL_TOLERANCE: f64 = 0.02;

/// The robot cell during a run: controller, device, model and journal.
pub struct Cell {
    /// The controller link.
    pub controller: Box<dyn RobotController>,
    /// The measuring device.
    pub device: Box<dyn MeasurementDevice>,
    /// The nominal model (joint limits, mapping).
    pub model: RobotModelFile,
    /// The journal every point goes to.
    pub journal: Journal,
    /// The acquired points so far, to tell the device where the next one should be.
    pub expected: ExpectedPosition,
}

/// The journaled points of the plan, in plan order.
#[derive(Debug, Clone)]
pub struct Acquisition {
    /// One entry per planned point (same order as `Plan::points`).
    pub entries: Vec<JournalEntry>,
}

impl Cell {
    /// Moves to model joints `target`, reads the controller and the device, and journals the
    /// point before returning (so it is on disk before the robot moves again). A point already
    /// in the journal (a resumed run) is returned without moving.
    ///
    /// The device is told where to expect the TCP ([`ExpectedPosition`]) once the points
    /// acquired so far determine its frame; journaled points of a resumed run count as
    /// acquired, so a resumed run gives the device the same hints as an uninterrupted one.
    pub fn acquire(
        &mut self,
        index: usize,
        region: &str,
        role: Role,
        target: &[f64],
        observer: &mut dyn Observer,
    ) -> anyhow::Result<JournalEntry> {
        if let Some(k) = self.journal.position(role, index) {
            let entry = &self.journal.entries()[k];
            let at = format!(
                "{}:{}",
                self.journal.path().display(),
                self.journal.lines()[k]
            );
            check_entry(&self.model, entry, region, target).with_context(|| {
                format!("{at}: journal entry for {} point {index}", role.as_str())
            })?;
            let entry = entry.clone();
            self.record(&entry);
            observer.point_acquired(&entry, true);
            return Ok(entry);
        }
        let role_name = role.as_str();
        let chain = self.model.chain();
        check_limits(chain, target)?;
        let command = self.model.mapping().to_controller(target);
        self.controller.move_joints(&command).with_context(|| {
            format!("controller: move to {role_name} point {index} ({region}) failed")
        })?;
        let reported = self
            .controller
            .joints()
            .context("controller: reading joints failed")?;
        if reported.len() != command.len() || reported.iter().any(|v| !v.is_finite()) {
            bail!(
                "controller reported {} joint values {reported:?}; expected {} finite values",
                reported.len(),
                command.len()
            );
        }
        let worst = reported
            .iter()
            .zip(&command)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if worst > ARRIVAL_TOLERANCE {
            bail!(
                "controller reports joints {reported:?} after the move to {command:?}: the robot did not reach {role_name} point {index} ({region})"
            );
        }
        let tcp = self
            .controller
            .tcp()
            .ok()
            .map(|t| t.translation.vector.into());
        let expected = self.expected.at(chain, target);
        let m = self.device.measure_near(expected).with_context(|| {
            format!("device: measuring {role_name} point {index} ({region}) failed")
        })?;
        if !m.position.coords.iter().all(|v| v.is_finite()) {
            bail!(
                "device returned a non-finite position {:?} at {role_name} point {index}",
                m.position
            );
        }
        let entry = JournalEntry {
            index,
            region: region.to_string(),
            role,
            joints: joints_to_file(&reported, &chain.joint_kinds()),
            controller_tcp: tcp,
            measured: m.position.coords.into(),
            orientation: m
                .orientation
                .map(|q| fixed_xyz_from_rotation(&q).map(f64::to_degrees)),
            uncertainty_mm: Some(m.uncertainty).filter(|u| u.is_finite() && *u > 0.0),
            orientation_sigma_rad: m
                .orientation
                .and(m.orientation_sigma)
                .filter(|s| s.is_finite() && *s > 0.0),
            time: now(),
        };
        self.journal.append(entry.clone())?;
        self.record(&entry);
        observer.point_acquired(&entry, false);
        Ok(entry)
    }

    /// Adds a journaled point to the device-frame estimate (from the journal's values, so a
    /// fresh and a resumed run record the same numbers).
    fn record(&mut self, entry: &JournalEntry) {
        let q = model_joints_from_file(&self.model, &entry.joints);
        self.expected
            .record(self.model.chain(), &q, entry.measured.into());
    }
}

/// Acquires every planned point.
pub fn acquire(
    cell: &mut Cell,
    plan: &Plan,
    observer: &mut dyn Observer,
) -> anyhow::Result<Acquisition> {
    let entries = plan
        .points
        .iter()
        .map(|p| cell.acquire(p.index, &p.region, p.role, &p.joints, observer))
        .collect::<anyhow::Result<Vec<_>>>()?;
    Ok(Acquisition { entries })
}

impl Acquisition {
    /// The weight of orientation residuals (mm per rad) the device's stated σ imply: the
    /// median stated position σ over the median stated orientation σ of the calibration
    /// points, so that a weighted orientation residual counts as much as a position residual
    /// of the same number of σ. `None` when the points state no orientation σ.
    pub fn orientation_weight(&self, plan: &Plan) -> Option<f64> {
        let (mut position, mut orientation): (Vec<f64>, Vec<f64>) = self
            .select(plan, Role::Calibration, None)
            .filter_map(|e| Some((e.uncertainty_mm?, e.orientation_sigma_rad?)))
            .unzip();
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied()
        };
        Some(median(&mut position)? / median(&mut orientation)?)
    }

    /// The entries of one role (and region, when given), in plan order.
    pub fn select<'a>(
        &'a self,
        plan: &'a Plan,
        role: Role,
        region: Option<&'a str>,
    ) -> impl Iterator<Item = &'a JournalEntry> + 'a {
        plan.points
            .iter()
            .zip(&self.entries)
            .filter(move |(p, _)| p.role == role && region.is_none_or(|r| p.region == r))
            .map(|(_, e)| e)
    }

    /// [`Acquisition::select`] as observations for `model`.
    pub fn observations(
        &self,
        model: &RobotModelFile,
        plan: &Plan,
        role: Role,
        region: Option<&str>,
    ) -> Vec<Observation> {
        self.select(plan, role, region)
            .map(|e| Observation::from_journal(model, e))
            .collect()
    }
}

/// Checks a journal entry against the point it stands for: its region, joint count, joints
/// within [`ARRIVAL_TOLERANCE`] of the commanded ones (model joints `target` after the
/// mapping), finite measurements within ±[`MAX_LENGTH_MM`].
pub fn check_entry(
    model: &RobotModelFile,
    entry: &JournalEntry,
    region: &str,
    target: &[f64],
) -> anyhow::Result<()> {
    if entry.region != region {
        bail!("region is `{}`, the plan's is `{region}`", entry.region);
    }
    let kinds = model.chain().joint_kinds();
    if entry.joints.len() != kinds.len() {
        bail!(
            "{} joint values; the robot has {} joints",
            entry.joints.len(),
            kinds.len()
        );
    }
    if let Some(v) = entry.joints.iter().find(|v| !v.is_finite()) {
        bail!("joint value {v:?} is not a finite number");
    }
    let command = model.mapping().to_controller(target);
    let reported = joints_from_file(&entry.joints, &kinds);
    for (i, (a, b)) in reported.iter().zip(&command).enumerate() {
        if (a - b).abs() > ARRIVAL_TOLERANCE {
            let unit = joint_unit(kinds[i]);
            let planned = joints_to_file(&command, &kinds)[i];
            bail!(
                "q{} = {} {unit}, but the plan commands {planned:.4} {unit} (tolerance {ARRIVAL_TOLERANCE} rad / mm): the journal is not of this plan's points",
                i + 1,
                entry.joints[i]
            );
        }
    }
    let triples = [
        ("measured", Some(entry.measured), MAX_LENGTH_MM, "mm"),
        ("controller_tcp", entry.controller_tcp, MAX_LENGTH_MM, "mm"),
        ("orientation", entry.orientation, MAX_ANGLE_DEG, "deg"),
    ];
    for (name, value, max, unit) in triples {
        if let Some(v) = value
            .into_iter()
            .flatten()
            .find(|v| v.is_nan() || v.abs() > max)
        {
            bail!("`{name}` holds {v:?}, expected finite numbers in [-{max}, {max}] {unit}");
        }
    }
    Ok(())
}

/// Checks every journal entry of a planned point (calibration and held-out) before anything
/// moves or is fitted; validation entries are checked when their targets are known.
pub fn check_journal(journal: &Journal, plan: &Plan, model: &RobotModelFile) -> anyhow::Result<()> {
    let mut seen = std::collections::HashSet::new();
    for (entry, line) in journal.entries().iter().zip(journal.lines()) {
        let at = format!("{}:{line}", journal.path().display());
        if !seen.insert((entry.role, entry.index)) {
            bail!(
                "{at}: a second entry for {} point {}",
                entry.role.as_str(),
                entry.index
            );
        }
        if matches!(entry.role, Role::Calibration | Role::HeldOut) {
            let Some(point) = plan
                .points
                .iter()
                .find(|p| p.index == entry.index && p.role == entry.role)
            else {
                bail!(
                    "{at}: {} point {} is not in this job's plan ({} points)",
                    entry.role.as_str(),
                    entry.index,
                    plan.points.len()
                );
            };
            check_entry(model, entry, &point.region, &point.joints).with_context(|| {
                format!(
                    "{at}: journal entry for {} point {}",
                    entry.role.as_str(),
                    entry.index
                )
            })?;
        }
    }
    Ok(())
}

/// Refuses a joint target outside the model's limits: nothing is commanded beyond them.
pub fn check_limits(chain: &Chain, target: &[f64]) -> anyhow::Result<()> {
    let limits = chain.joint_limits();
    if target.len() != limits.len() {
        bail!(
            "joint target has {} values; the robot has {} joints",
            target.len(),
            limits.len()
        );
    }
    for (i, (v, (lo, hi))) in target.iter().zip(&limits).enumerate() {
        if !(v.is_finite() && *v >= *lo && *v <= *hi) {
            bail!(
                "joint target q{} = {v} is outside its limits [{lo}, {hi}] (rad / mm): refusing to move",
                i + 1
            );
        }
    }
    Ok(())
}
