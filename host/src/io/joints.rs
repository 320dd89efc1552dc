//! Joint files: a CSV with a header and columns `q1..qN` (controller joints, deg; mm for a
//! prismatic joint), one pose per row; other columns are ignored, but not a joint column
//! `qK` beyond the model's joints.

use std::path::Path;

use robcal_sdk::kinematics::JointKind;

use super::csv::CsvTable;
use super::limits::MAX_LENGTH_MM;
use super::units::joint_unit;

/// Reads the joint columns `q1..qN` of a CSV file and returns one joint vector per data row in
/// internal units (rad, mm). A missing column or a value that is not a number is an error
/// naming `file:line:column`.
pub fn read_joints(path: &Path, kinds: &[JointKind]) -> anyhow::Result<Vec<Vec<f64>>> {
    Ok(read_joint_rows(path, kinds)?
        .into_iter()
        .map(|(_, q)| q)
        .collect())
}

/// [`read_joints`] with each row's line in the file (1 is the header).
pub fn read_joint_rows(path: &Path, kinds: &[JointKind]) -> anyhow::Result<Vec<(u64, Vec<f64>)>> {
    let table = CsvTable::read_well_formed(path, "joint file")?;
    let n = kinds.len();
    let columns = (1..=n)
        .map(|i| {
            table.require(
                &format!("q{i}"),
                &format!(
                    "the model has {n} joints: expected columns q1..q{n} in deg, mm for prismatic joints"
                ),
            )
        })
        .collect::<anyhow::Result<Vec<usize>>>()?;
    // A joint column beyond the model's is a file for another robot, not a column to ignore.
    for (col, name) in table.header().iter().enumerate() {
        if let Some(k) = name.strip_prefix('q').and_then(|k| k.parse::<usize>().ok())
            && !(1..=n).contains(&k)
        {
            return Err(table.header_error(
                col,
                &format!("joint column `{name}`, but the model has {n} joints (q1..q{n})"),
            ));
        }
    }
    if table.is_empty() {
        anyhow::bail!("{}: no data rows after the header", table.source());
    }
    table
        .rows()
        .map(|row| {
            let file: Vec<f64> = columns
                .iter()
                .zip(kinds)
                .map(|(&c, &kind)| row.number_within(c, joint_unit(kind), MAX_LENGTH_MM))
                .collect::<Result<_, _>>()?;
            Ok((row.line(), super::units::joints_from_file(&file, kinds)))
        })
        .collect()
}
