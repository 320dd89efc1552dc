//! `robcal predict`: the TCP pose a robot model gives for each row of joint values.

use std::path::PathBuf;
use std::process::ExitCode;

use robcal_sdk::kinematics::fixed_xyz_from_rotation;

use crate::identification::{EXIT_OUTSIDE_RANGE, range_summary, range_warning};
use crate::io::{OutputFiles, load_robot, read_joint_rows, write_stdout};

/// Arguments of `robcal predict`.
#[derive(Debug, Clone, clap::Args)]
pub struct PredictArgs {
    /// Robot model TOML (e.g. configs/robots/irb2000.toml).
    #[arg(long, value_name = "FILE")]
    pub robot: PathBuf,
    /// CSV with a header and columns q1..qN: joint values as the controller reports them, in
    /// deg (mm for prismatic joints); other columns are ignored.
    #[arg(long, value_name = "FILE")]
    pub joints: PathBuf,
    /// Where to write the CSV `x,y,z,rx,ry,rz` (mm, deg fixed-axis XYZ), with a column
    /// `outside_range` (1 or 0) when the model records its calibrated range; standard output
    /// if not given.
    #[arg(long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Exit with code 3 when a row lies outside the model's calibrated range (otherwise a
    /// warning).
    #[arg(long)]
    pub strict: bool,
}

/// Runs `robcal predict`: one output row `x,y,z,rx,ry,rz` per input row, with the model's
/// controller → model joint mapping applied; rows outside the model's calibrated range (its
/// joints or the predicted TCP) are warned about by line and marked in `outside_range`.
pub fn run(args: &PredictArgs) -> anyhow::Result<ExitCode> {
    let model = load_robot(&args.robot)?;
    let chain = model.chain();
    let rows = read_joint_rows(&args.joints, &chain.joint_kinds())?;
    let with_range = model.calibrated_range().is_some();
    let mut out = String::from(if with_range {
        "x,y,z,rx,ry,rz,outside_range\n"
    } else {
        "x,y,z,rx,ry,rz\n"
    });
    let source = args.joints.display().to_string();
    let mut outside = 0;
    for (line, q) in &rows {
        let q = model.mapping().to_model(q);
        let pose = chain.forward(&q, &[]);
        let p = pose.translation.vector;
        let [rx, ry, rz] = fixed_xyz_from_rotation(&pose.rotation).map(f64::to_degrees);
        let v = [p.x, p.y, p.z, rx, ry, rz].map(|x| {
            // Six decimals are written; keep rounding noise from printing as "-0.000000".
            let x = if x.abs() < 5e-7 { 0.0 } else { x };
            format!("{x:.6}")
        });
        out.push_str(&v.join(","));
        if with_range {
            let p = nalgebra::Point3::from(p);
            let excesses = model.outside_calibrated_range(Some(&q), Some(&p));
            if !excesses.is_empty() {
                outside += 1;
                eprintln!(
                    "warning: {}",
                    range_warning(&format!("{source}:{line}"), &excesses)
                );
            }
            out.push_str(if excesses.is_empty() { ",0" } else { ",1" });
        }
        out.push('\n');
    }
    if outside > 0 {
        eprintln!("warning: {}", range_summary(outside, rows.len(), "rows"));
    }
    match &args.output {
        Some(path) => {
            let mut outputs = OutputFiles::new(&[&args.robot, &args.joints]);
            outputs.add(path, &out)?;
            outputs.commit()?;
        }
        None => write_stdout(&out)?,
    }
    if args.strict && outside > 0 {
        return Ok(ExitCode::from(EXIT_OUTSIDE_RANGE));
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::read_joints;
    use crate::test_support::{Scratch, irb2000_path};
    use robcal_sdk::kinematics::JointKind;

    #[test]
    fn predicts_the_irb2000_check_poses() {
        let dir = Scratch::new("predict");
        let joints = dir.0.join("joints.csv");
        std::fs::write(
            &joints,
            "region,q1,q2,q3,q4,q5,q6\na,0,0,0,0,0,0\nb,30,-20,15,45,60,-90\n",
        )
        .unwrap();
        let output = dir.0.join("tcp.csv");
        let args = PredictArgs {
            robot: irb2000_path(),
            joints,
            output: Some(output.clone()),
            strict: false,
        };
        assert_eq!(run(&args).unwrap(), ExitCode::SUCCESS);
        let text = std::fs::read_to_string(&output).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("x,y,z,rx,ry,rz"));
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), 2);
        let expected = [[950.0, 0.0, 1585.0], [530.7249, 377.1248, 1559.1420]];
        for (row, e) in rows.iter().zip(expected) {
            let d = ((row[0] - e[0]).powi(2) + (row[1] - e[1]).powi(2) + (row[2] - e[2]).powi(2))
                .sqrt();
            assert!(d < 1e-3, "{row:?} vs {e:?}");
        }
        // q = 0: the base's orientation.
        assert!(rows[0][3..].iter().all(|a| a.abs() < 1e-6), "{:?}", rows[0]);
    }

    #[test]
    fn bad_rows_and_missing_columns_name_file_line_column() {
        let dir = Scratch::new("predict-bad");
        let joints = dir.0.join("joints.csv");
        std::fs::write(&joints, "q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n1,2,x3,4,5,6\n").unwrap();
        let err = format!(
            "{:#}",
            read_joints(&joints, &[JointKind::Revolute; 6]).unwrap_err()
        );
        assert!(
            err.contains("joints.csv:3:3: `q3` is `x3`, expected a number (deg)"),
            "{err}"
        );

        std::fs::write(&joints, "q1,q2,q3\n0,0,0\n").unwrap();
        let err = format!(
            "{:#}",
            read_joints(&joints, &[JointKind::Revolute; 6]).unwrap_err()
        );
        assert!(err.contains("joints.csv:1: missing column `q4`"), "{err}");

        std::fs::write(&joints, "q1,q2\n0,0\n1\n").unwrap();
        let err = format!(
            "{:#}",
            read_joints(&joints, &[JointKind::Revolute; 2]).unwrap_err()
        );
        assert!(err.contains("joints.csv:3:"), "{err}");
    }
}
