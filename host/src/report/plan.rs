//! The plan in the report (`report.json` → `plan`): the orientation design the planner
//! computed for each region and every planned point with its TCP orientation, in the nominal
//! model's base frame (mm, deg).

use nalgebra::{Isometry3, UnitQuaternion};
use robcal_sdk::kinematics::{fixed_xyz_from_rotation, rotation_from_fixed_xyz};
use serde::Serialize;

use crate::job::Job;
use crate::plan::{HeldOutSet, Plan, VolumeDesign};
use crate::role::Role;

/// How the calibration orientations were planned, and every planned point.
#[derive(Debug, Clone, Serialize)]
pub struct PlanReport {
    /// Largest tilt of the tool axis from the nominal one at calibration points (deg).
    pub cone_deg: f64,
    /// Largest turn about the tool axis at calibration points, either way (deg).
    pub turn_deg: f64,
    /// Largest tilt of held-out and validation orientations (deg).
    pub orientation_spread_deg: f64,
    /// Largest turn of held-out and validation orientations, either way (deg).
    pub spread_turn_deg: f64,
    /// Feasible candidate poses asked for per volume (`[plan] pool`).
    pub pool: usize,
    /// The criterion the orientations maximise (`D`, `O1` … `O4`).
    pub criterion: String,
    /// How far outside the cube the outside held-out points may lie (mm).
    pub outside_margin_mm: f64,
    /// The tool axis in the TCP frame (unit vector): the axis the cones tilt.
    pub tool_axis: [f64; 3],
    /// One per volume, in job order.
    pub regions: Vec<RegionPlan>,
}

/// One volume's plan.
#[derive(Debug, Clone, Serialize)]
pub struct RegionPlan {
    /// The volume's name.
    pub name: String,
    /// Cube centre (mm, nominal base frame).
    pub center_mm: [f64; 3],
    /// Cube side (mm).
    pub side_mm: f64,
    /// Nominal TCP orientation, the axis of the cones (deg, fixed-axis XYZ).
    pub orientation_deg: [f64; 3],
    /// How the calibration orientations were chosen; `None` with a fixed orientation (no cone).
    pub design: Option<DesignResult>,
    /// Calibration and held-out points in acquisition order, then the validation targets.
    pub points: Vec<PlanPoint>,
}

/// The planner's orientation design of one volume, as it computed it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DesignResult {
    /// Feasible candidate poses in the pool.
    pub candidates: usize,
    /// Dimension of the parameter subspace the pool identifies (the criterion's matrix size).
    pub dimension: usize,
    /// The criterion for the chosen orientations; `None` when singular (−∞ for `D`, `O1`).
    pub chosen: Option<f64>,
    /// The nominal orientation at every position was feasible, so `nominal` was computed.
    pub nominal_feasible: bool,
    /// The criterion for the nominal orientation at every position; `None` when not feasible
    /// everywhere or singular.
    pub nominal: Option<f64>,
    /// The criterion for one random feasible orientation per position; `None` when singular.
    pub random: Option<f64>,
}

impl From<&VolumeDesign> for DesignResult {
    fn from(d: &VolumeDesign) -> Self {
        let finite = |v: f64| v.is_finite().then_some(v);
        DesignResult {
            candidates: d.candidates,
            dimension: d.dimension,
            chosen: finite(d.chosen),
            nominal_feasible: d.nominal.is_some(),
            nominal: d.nominal.and_then(finite),
            random: finite(d.random),
        }
    }
}

/// One planned point: where the TCP is sent and how the tool points.
#[derive(Debug, Clone, Serialize)]
pub struct PlanPoint {
    /// Position in the acquisition order (the journal's index); `None` for a validation
    /// target.
    pub index: Option<usize>,
    /// `calibration`, `held-out` or `validation`.
    pub role: &'static str,
    /// A held-out point's set, named as the region's block: `at_orientation`,
    /// `across_orientations` or `outside`.
    pub set: Option<&'static str>,
    /// TCP position (mm, nominal base frame).
    pub position_mm: [f64; 3],
    /// TCP orientation (deg, fixed-axis XYZ, R = Rz·Ry·Rx, nominal base frame).
    pub orientation_deg: [f64; 3],
    /// The tool axis in the base frame (unit vector).
    pub tool_axis: [f64; 3],
    /// Angle between this tool axis and the nominal orientation's (deg).
    pub tilt_deg: f64,
}

/// The name of a held-out set in the report (the region block it is evaluated in).
pub fn set_name(set: HeldOutSet) -> &'static str {
    match set {
        HeldOutSet::Nominal => "at_orientation",
        HeldOutSet::Spread => "across_orientations",
        HeldOutSet::Outside => "outside",
    }
}

impl PlanReport {
    /// The report of `plan`, planned from `job`.
    pub fn new(job: &Job, plan: &Plan) -> PlanReport {
        let p = &job.plan;
        let local = plan.tool_axis.into_inner();
        let regions = job
            .volumes
            .iter()
            .map(|volume| {
                let orientation_deg = volume.orientation.unwrap_or(p.orientation);
                let [rx, ry, rz] = orientation_deg.map(f64::to_radians);
                let nominal_axis = rotation_from_fixed_xyz(rx, ry, rz) * local;
                let point = |index, role, set, target: &Isometry3<f64>| {
                    let axis = target.rotation * local;
                    PlanPoint {
                        index,
                        role,
                        set,
                        position_mm: target.translation.vector.into(),
                        orientation_deg: degrees(&target.rotation),
                        tool_axis: axis.into(),
                        tilt_deg: axis.angle(&nominal_axis).to_degrees(),
                    }
                };
                let planned = plan
                    .points
                    .iter()
                    .filter(|q| q.region == volume.name)
                    .map(|q| {
                        point(
                            Some(q.index),
                            q.role.as_str(),
                            q.held_out.filter(|_| q.role == Role::HeldOut).map(set_name),
                            &q.target,
                        )
                    });
                let validation = plan
                    .validation
                    .iter()
                    .filter(|v| v.region == volume.name)
                    .flat_map(|v| &v.targets)
                    .map(|t| point(None, "validation", None, t));
                RegionPlan {
                    name: volume.name.clone(),
                    center_mm: volume.center,
                    side_mm: volume.side,
                    orientation_deg,
                    design: plan
                        .designs
                        .iter()
                        .find(|d| d.region == volume.name)
                        .map(DesignResult::from),
                    points: planned.chain(validation).collect(),
                }
            })
            .collect();
        PlanReport {
            cone_deg: p.cone,
            turn_deg: p.turn,
            orientation_spread_deg: p.orientation_spread,
            spread_turn_deg: p.spread_turn,
            pool: p.pool,
            criterion: p.criterion.as_str().to_string(),
            outside_margin_mm: p.outside_margin,
            tool_axis: local.into(),
            regions,
        }
    }
}

/// Fixed-axis XYZ angles of a rotation (deg).
fn degrees(r: &UnitQuaternion<f64>) -> [f64; 3] {
    fixed_xyz_from_rotation(r).map(f64::to_degrees)
}
