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
use crate::plan::{Plan, Role};

/// Writes `plan` for `model` as a plan file.
pub fn write_plan(path: &Path, model: &RobotModelFile, plan: &Plan) -> anyhow::Result<()> {
    let mut file =
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    plan_to_writer(&mut file, model, plan)
        .with_context(|| format!("cannot write {}", path.display()))?;
    file.sync_all()
        .with_context(|| format!("cannot sync {}", path.display()))
}

/// Writes `plan` as CSV to any writer.
pub fn plan_to_writer(
    writer: impl Write,
    model: &RobotModelFile,
    plan: &Plan,
) -> anyhow::Result<()> {
    let kinds = model.chain().joint_kinds();
    let mut csv = csv::Writer::from_writer(writer);
    let mut header = vec!["region".to_string(), "role".to_string()];
    header.extend((1..=kinds.len()).map(|i| format!("q{i}")));
    header.extend(["x", "y", "z", "rx", "ry", "rz"].map(String::from));
    csv.write_record(&header)?;
    let mut row = |region: &str, role: &str, joints: &[f64], target: &Isometry3<f64>| {
        let controller = model.mapping().to_controller(joints);
        let mut r = vec![region.to_string(), role.to_string()];
        r.extend(
            joints_to_file(&controller, &kinds)
                .iter()
                .map(|v| format_number(*v)),
        );
        r.extend(target.translation.vector.iter().map(|v| format_number(*v)));
        r.extend(
            fixed_xyz_from_rotation(&target.rotation)
                .iter()
                .map(|v| format_number(v.to_degrees())),
        );
        csv.write_record(&r)
    };
    for p in &plan.points {
        let role = match p.role {
            Role::HeldOut => "held-out",
            _ => "calibration",
        };
        row(&p.region, role, &p.joints, &p.target)?;
    }
    for v in &plan.validation {
        for (q, t) in v.joints.iter().zip(&v.targets) {
            row(&v.region, "validation", q, t)?;
        }
    }
    csv.flush()?;
    Ok(())
}
