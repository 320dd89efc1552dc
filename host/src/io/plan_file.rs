//! Plan files (`robcal plan --output`): every planned point of a job, one row each, with
//! header `region,role,q1..qN,x,y,z,rx,ry,rz`: role `calibration`, `held-out` or
//! `validation`; joints in the controller's convention (deg, mm for a prismatic joint); the
//! TCP target in the controller's base frame (mm; deg, fixed-axis XYZ, R = Rz·Ry·Rx).

use std::io::Write;
use std::path::Path;

use anyhow::Context;
use nalgebra::Isometry3;
use robcal_sdk::kinematics::fixed_xyz_from_rotation;
use robcal_sdk::model::RobotModelFile;

use super::measurements::format_number;
use super::units::joints_to_file;
use crate::role::Role;

/// One row of a plan file: a planned point or a validation target.
#[derive(Debug, Clone, Copy)]
pub struct PlanFileRow<'a> {
    /// The point's region (volume name).
    pub region: &'a str,
    /// What the point is for; the file says `calibration`, `held-out` or `validation`.
    pub role: Role,
    /// Model joints (rad; mm for a prismatic joint).
    pub joints: &'a [f64],
    /// TCP target in the controller's base frame (mm).
    pub target: &'a Isometry3<f64>,
}

/// Writes `rows` for `model` as a plan file.
pub fn write_plan<'a>(
    path: &Path,
    model: &RobotModelFile,
    rows: impl IntoIterator<Item = PlanFileRow<'a>>,
) -> anyhow::Result<()> {
    let mut file =
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    plan_to_writer(&mut file, model, rows)
        .with_context(|| format!("cannot write {}", path.display()))?;
    file.sync_all()
        .with_context(|| format!("cannot sync {}", path.display()))
}

/// The role's name in a plan file.
fn file_role(role: Role) -> &'static str {
    match role {
        Role::Calibration => "calibration",
        Role::HeldOut => "held-out",
        Role::ValidationNominal | Role::ValidationCompensated | Role::ValidationIterated => {
            "validation"
        }
        Role::Iso9283Nominal | Role::Iso9283Compensated => "iso9283",
    }
}

/// Writes `rows` as CSV to any writer.
pub fn plan_to_writer<'a>(
    writer: impl Write,
    model: &RobotModelFile,
    rows: impl IntoIterator<Item = PlanFileRow<'a>>,
) -> anyhow::Result<()> {
    let kinds = model.chain().joint_kinds();
    let mut csv = csv::Writer::from_writer(writer);
    let mut header = vec!["region".to_string(), "role".to_string()];
    header.extend((1..=kinds.len()).map(|i| format!("q{i}")));
    header.extend(["x", "y", "z", "rx", "ry", "rz"].map(String::from));
    csv.write_record(&header)?;
    for row in rows {
        let controller = model.mapping().to_controller(row.joints);
        let mut r = vec![row.region.to_string(), file_role(row.role).to_string()];
        r.extend(
            joints_to_file(&controller, &kinds)
                .iter()
                .map(|v| format_number(*v)),
        );
        r.extend(
            row.target
                .translation
                .vector
                .iter()
                .map(|v| format_number(*v)),
        );
        r.extend(
            fixed_xyz_from_rotation(&row.target.rotation)
                .iter()
                .map(|v| format_number(v.to_degrees())),
        );
        csv.write_record(&r)?;
    }
    csv.flush()?;
    Ok(())
}
