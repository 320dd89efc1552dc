//! After validation, ISO 9283: the five test poses of the standard's cube, visited P1 → P5 for n
//! cycles, first sent as they are (nominal IK), then compensated by pose redefinition (Eq. 7)
//! with the calibrated model through the validation step's path; every measurement journaled
//! before the robot moves again; pose accuracy AP and repeatability RP of both series.

use anyhow::{Context, bail};
use nalgebra::{Isometry3, Point3, UnitQuaternion};
use robcal_sdk::Compensator;
use robcal_sdk::kinematics::ik::inverse_kinematics_nearest;
use robcal_sdk::kinematics::{fixed_xyz_from_rotation, rotation_from_fixed_xyz};
use robcal_sdk::model::RobotModelFile;

use super::acquire::{Cell, check_limits};
use super::calibrate::Calibrated;
use super::observer::Observer;
use super::validate::{compensated_joints, compensation_requests};
use crate::io::journal::JournalEntry;
use crate::iso9283::{
    Iso9283Report, Iso9283Series, SeriesPose, TestPose, characteristics, test_poses,
};
use crate::job::{Iso9283Cube, Job};
use crate::plan::feasibility::Feasibility;
use crate::plan::planning_ik;
use crate::role::Role;

/// The poses of a job's `[iso9283]` section, placed before anything moves.
#[derive(Debug, Clone)]
pub struct Iso9283Plan {
    /// The cube.
    pub cube: Iso9283Cube,
    /// The diagonal plane's name.
    pub plane: String,
    /// TCP orientation (deg, fixed-axis XYZ, nominal base frame).
    pub orientation_deg: [f64; 3],
    /// Cycles per series.
    pub cycles: usize,
    /// P1 … P5 in the nominal base frame (mm).
    pub targets: [Isometry3<f64>; 5],
    /// Nominal model joints reaching each (rad / mm).
    pub joints: Vec<Vec<f64>>,
}

/// The test poses of the job's `[iso9283]` section and the nominal joints reaching them (IK
/// from the plan's seed, each pose from the previous one); `None` without the section. A pose
/// out of reach or too near a joint limit or a singularity is an error naming it.
pub fn plan(job: &Job, model: &RobotModelFile) -> anyhow::Result<Option<Iso9283Plan>> {
    let Some(section) = &job.iso9283 else {
        return Ok(None);
    };
    let at = job.path.display();
    let cube = section.cube(&job.volumes)?;
    let orientation_deg = section.orientation.unwrap_or(job.plan.orientation);
    let [rx, ry, rz] = orientation_deg.map(f64::to_radians);
    let targets = test_poses(&cube, section.plane, rotation_from_fixed_xyz(rx, ry, rz));
    let chain = model.chain();
    let kinds = chain.joint_kinds();
    let mut seed = match &job.plan.ik_seed {
        Some(s) => crate::io::units::joints_from_file(s, &kinds),
        None => vec![0.0; chain.joint_count()],
    };
    let feasibility = Feasibility::new(chain, &job.plan, true);
    let mut joints = Vec::with_capacity(targets.len());
    for (i, target) in targets.iter().enumerate() {
        let p = target.translation.vector;
        let name = format!(
            "{at}: [iso9283] pose P{} at ({:.1}, {:.1}, {:.1}) mm",
            i + 1,
            p.x,
            p.y,
            p.z
        );
        let q = inverse_kinematics_nearest(chain, target, &seed, &[], &planning_ik())
            .map_err(|e| anyhow::anyhow!("{name}: not reachable ({e})"))?;
        feasibility
            .check(chain, &q)
            .map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
        check_limits(chain, &q).with_context(|| name.clone())?;
        seed = q.clone();
        joints.push(q);
    }
    Ok(Some(Iso9283Plan {
        cube,
        plane: section.plane.as_str().to_string(),
        orientation_deg,
        cycles: section.cycles,
        targets,
        joints,
    }))
}

/// Moves the robot through both series and computes AP and RP. The compensated joints come
/// from `compensator` with the model calibrated on every region, once per pose (a pose's
/// correction is the same every cycle); joint limits are checked before every move and the
/// compensator refuses corrections beyond its limit.
pub fn run(
    cell: &mut Cell,
    model: &RobotModelFile,
    iso: &Iso9283Plan,
    calibrated: &Calibrated,
    compensator: &mut dyn Compensator,
    observer: &mut dyn Observer,
) -> anyhow::Result<Iso9283Report> {
    let to_measuring = calibrated.controller_frame;
    let desired: Vec<Isometry3<f64>> = iso.targets.iter().map(|t| to_measuring * t).collect();
    let uncompensated = cycles(cell, iso, Role::Iso9283Nominal, &iso.joints, observer)?;
    let requests = compensation_requests(
        model,
        &calibrated.calibrated,
        &desired,
        &iso.joints,
        to_measuring,
    );
    let (joints, _) = compensated_joints(compensator, &requests, "[iso9283] pose")?;
    let compensated = cycles(cell, iso, Role::Iso9283Compensated, &joints, observer)?;
    let poses = desired
        .iter()
        .zip(&iso.targets)
        .enumerate()
        .map(|(i, (d, t))| TestPose {
            name: format!("P{}", i + 1),
            target_mm: t.translation.vector.into(),
            command_mm: d.translation.vector.into(),
            command_orientation_deg: fixed_xyz_from_rotation(&d.rotation).map(f64::to_degrees),
        })
        .collect();
    Ok(Iso9283Report {
        volume: iso.cube.volume.clone(),
        center_mm: iso.cube.center,
        side_mm: iso.cube.side,
        plane: iso.plane.clone(),
        orientation_deg: iso.orientation_deg,
        cycles: iso.cycles,
        poses,
        uncompensated: series(&desired, &uncompensated)?,
        compensated: series(&desired, &compensated)?,
    })
}

/// `iso.cycles` cycles P1 → P5 at `joints`, journaled under `role` with index
/// cycle × 5 + pose; per pose, its entries in cycle order.
fn cycles(
    cell: &mut Cell,
    iso: &Iso9283Plan,
    role: Role,
    joints: &[Vec<f64>],
    observer: &mut dyn Observer,
) -> anyhow::Result<Vec<Vec<JournalEntry>>> {
    let n = joints.len();
    let mut per_pose = vec![Vec::with_capacity(iso.cycles); n];
    for cycle in 0..iso.cycles {
        for (k, q) in joints.iter().enumerate() {
            let region = format!("iso9283-P{}", k + 1);
            let entry = cell
                .acquire(cycle * n + k, &region, role, q, observer)
                .with_context(|| format!("[iso9283] cycle {}, pose P{}", cycle + 1, k + 1))?;
            per_pose[k].push(entry);
        }
    }
    Ok(per_pose)
}

/// AP and RP of every pose from its entries; orientations count when every entry has one.
fn series(
    desired: &[Isometry3<f64>],
    per_pose: &[Vec<JournalEntry>],
) -> anyhow::Result<Iso9283Series> {
    let mut poses = Vec::with_capacity(desired.len());
    for (i, (command, entries)) in desired.iter().zip(per_pose).enumerate() {
        let attained: Vec<Point3<f64>> = entries.iter().map(|e| e.measured.into()).collect();
        let orientations: Option<Vec<UnitQuaternion<f64>>> = entries
            .iter()
            .map(|e| {
                e.orientation.map(|[rx, ry, rz]| {
                    rotation_from_fixed_xyz(rx.to_radians(), ry.to_radians(), rz.to_radians())
                })
            })
            .collect();
        let Some(characteristics) = characteristics(command, &attained, orientations.as_deref())
        else {
            bail!("[iso9283] pose P{}: fewer than two cycles", i + 1);
        };
        poses.push(SeriesPose {
            pose: format!("P{}", i + 1),
            characteristics,
            attained_mm: entries.iter().map(|e| e.measured).collect(),
        });
    }
    Ok(Iso9283Series::new(poses))
}
