//! Target files: desired TCP poses, a CSV with header columns `x,y,z,rx,ry,rz` (mm; deg,
//! fixed-axis XYZ, R = Rz(rz)·Ry(ry)·Rx(rx)); other columns are ignored.

use std::path::Path;

use anyhow::bail;
use nalgebra::{Isometry3, Translation3};
use robcal_sdk::kinematics::rotation_from_fixed_xyz;

use super::csv::CsvTable;
use super::limits::{MAX_ANGLE_DEG, MAX_LENGTH_MM};

/// The pose columns of a targets file, in order.
pub const POSE_COLUMNS: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];

/// One desired pose read from a targets file.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetRow {
    /// Its line in the file.
    pub line: u64,
    /// The pose (mm).
    pub pose: Isometry3<f64>,
}

/// Reads a targets file. Every bad row and field is reported, each as `file:line[:column]: …`,
/// in one error.
pub fn read_targets(path: &Path) -> anyhow::Result<Vec<TargetRow>> {
    let table = CsvTable::read(path, "targets")?;
    let mut columns = [0usize; 6];
    for (slot, name) in columns.iter_mut().zip(POSE_COLUMNS) {
        *slot = table.require(name, "expected a header with x,y,z,rx,ry,rz")?;
    }
    let mut rows = Vec::new();
    let mut errors: Vec<(u64, String)> = table.malformed().to_vec();
    for row in table.rows() {
        let mut values = [0.0; 6];
        let mut ok = true;
        for (k, &c) in columns.iter().enumerate() {
            match if k < 3 {
                row.number_within(c, "mm", MAX_LENGTH_MM)
            } else {
                row.number_within(c, "deg", MAX_ANGLE_DEG)
            } {
                Ok(v) => values[k] = v,
                Err(e) => {
                    ok = false;
                    errors.push((row.line(), e.0));
                }
            }
        }
        if ok {
            let [x, y, z, rx, ry, rz] = values;
            rows.push(TargetRow {
                line: row.line(),
                pose: Isometry3::from_parts(
                    Translation3::new(x, y, z),
                    rotation_from_fixed_xyz(rx.to_radians(), ry.to_radians(), rz.to_radians()),
                ),
            });
        }
    }
    if !errors.is_empty() {
        errors.sort_by_key(|(line, _)| *line);
        let messages: Vec<String> = errors.into_iter().map(|(_, m)| m).collect();
        bail!("{}", messages.join("\n"));
    }
    if rows.is_empty() {
        bail!(
            "{}: no data rows after the header (expected one target pose per row)",
            table.source()
        );
    }
    Ok(rows)
}
