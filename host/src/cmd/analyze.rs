//! `robcal analyze`: identifiability of a model's error parameters over a set of poses.

use std::fmt::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use crate::identification::analysis::{PoseSetAnalysis, analyze_poses};
use crate::io::{load_robot, read_joints, write_stdout};

/// Arguments of `robcal analyze`.
#[derive(Debug, Clone, clap::Args)]
pub struct AnalyzeArgs {
    /// Robot model TOML (e.g. configs/robots/irb2000.toml).
    #[arg(long, value_name = "FILE")]
    pub robot: PathBuf,
    /// CSV with a header and columns q1..qN (controller joints, deg / mm): the poses to
    /// analyse, e.g. a planned calibration pose set.
    #[arg(long, value_name = "FILE")]
    pub joints: PathBuf,
    /// Use only the TCP position rows (a position-measuring device such as the ROMER arm).
    #[arg(long)]
    pub position_only: bool,
    /// Print the report as JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// The selection threshold `robcal identify` uses (same option there): the smallest
    /// relative singular value of a fitted direction.
    #[arg(long, default_value_t = crate::identification::calibration::DEFAULT_MIN_SINGULAR_RATIO)]
    pub min_singular_ratio: f64,
}

/// The report of `robcal analyze --json`.
pub type AnalyzeReport = PoseSetAnalysis;

/// Builds the report: the model's identifiability over the poses of the joint file.
pub fn report(args: &AnalyzeArgs) -> anyhow::Result<AnalyzeReport> {
    let model = load_robot(&args.robot)?;
    let poses = read_joints(&args.joints, &model.chain().joint_kinds())?;
    if poses.is_empty() {
        anyhow::bail!(
            "{}: no poses (the file has a header but no rows)",
            args.joints.display()
        );
    }
    if !(0.0..1.0).contains(&args.min_singular_ratio) {
        anyhow::bail!(
            "--min-singular-ratio is {}, expected a number in [0, 1)",
            args.min_singular_ratio
        );
    }
    Ok(analyze_poses(
        &model,
        &poses,
        args.position_only,
        args.min_singular_ratio,
    ))
}

/// The report as text for a person.
pub fn to_text(r: &AnalyzeReport) -> String {
    let a = &r.identifiability;
    let mut s = String::new();
    let data = if r.position_only {
        "positions"
    } else {
        "poses (position and orientation)"
    };
    let _ = writeln!(s, "model: {}", r.model);
    let _ = writeln!(
        s,
        "data: {} {data}, {} error parameters",
        r.poses, a.parameters
    );
    let _ = writeln!(s, "rank: {} of {}", a.rank, a.parameters);
    let _ = writeln!(
        s,
        "identify would fit {} of {} (directions with relative singular value ≥ {:e}, --min-singular-ratio){}",
        r.fitted_rank,
        a.parameters,
        r.min_singular_ratio,
        if r.not_fitted.is_empty() {
            String::new()
        } else {
            format!("; not fitted without a prior: {}", r.not_fitted.join(", "))
        }
    );
    let _ = writeln!(s, "condition number: {:.6e}", a.condition_number);
    let _ = writeln!(
        s,
        "observability: O1 = {:.6e}, O2 = {:.6e}, O3 = {:.6e}, O4 = {:.6e}",
        a.o1, a.o2, a.o3, a.o4
    );
    let sv: Vec<String> = a
        .singular_values
        .iter()
        .map(|v| format!("{v:.4e}"))
        .collect();
    let _ = writeln!(s, "singular values: {}", sv.join(" "));
    if a.groups.is_empty() {
        let _ = writeln!(s, "all parameters are identifiable from these data");
    } else {
        let _ = writeln!(s, "parameters that cannot be told apart:");
        for g in &a.groups {
            let _ = writeln!(s, "  {{{}}}", g.join(", "));
        }
        let _ = writeln!(s, "drop for a minimal set: {}", a.unidentifiable.join(", "));
    }
    if let Some(m) = &r.minimal {
        let _ = writeln!(
            s,
            "minimal set ({} parameters): condition number {:.6e}, O1 = {:.6e}, O2 = {:.6e}, O3 = {:.6e}, O4 = {:.6e}",
            m.parameters, m.condition_number, m.o1, m.o2, m.o3, m.o4
        );
    }
    s
}

/// Runs `robcal analyze`.
pub fn run(args: &AnalyzeArgs) -> anyhow::Result<ExitCode> {
    let r = report(args)?;
    let text = if args.json {
        serde_json::to_string_pretty(&r)? + "\n"
    } else {
        to_text(&r)
    };
    write_stdout(&text)?;
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{Scratch, irb2000_path};

    /// A spread of IRB2000 poses (deg) on a grid of the first five joints.
    fn pose_csv() -> String {
        let mut s = String::from("q1,q2,q3,q4,q5,q6\n");
        let mut k = 0.0;
        for q1 in [-60.0, 0.0, 45.0] {
            for q2 in [-30.0, 10.0, 40.0] {
                for q3 in [-40.0, 0.0, 30.0] {
                    k += 1.0;
                    let _ = writeln!(
                        s,
                        "{q1},{q2},{q3},{},{},{}",
                        -90.0 + 7.0 * k,
                        -80.0 + 5.5 * k,
                        100.0 - 9.0 * k
                    );
                }
            }
        }
        s
    }

    #[test]
    fn irb2000_position_only_rank_24_with_group_base_tz_link1_tz() {
        let dir = Scratch::new("analyze");
        let joints = dir.0.join("poses.csv");
        std::fs::write(&joints, pose_csv()).unwrap();
        let args = AnalyzeArgs {
            robot: irb2000_path(),
            joints,
            position_only: true,
            json: false,
            min_singular_ratio: 1e-4,
        };
        let r = report(&args).unwrap();
        assert_eq!(r.poses, 27);
        assert_eq!(r.identifiability.rank, 24);
        assert_eq!(
            r.identifiability.groups,
            vec![vec!["B.Tz".to_string(), "1.Tz".to_string()]]
        );
        let text = to_text(&r);
        assert!(
            text.contains("rank: 24 of 25") && text.contains("{B.Tz, 1.Tz}"),
            "{text}"
        );
        let json = serde_json::to_value(&r).unwrap();
        assert_eq!(json["identifiability"]["rank"], 24);
        assert!(json["identifiability"]["condition_number"].is_null());
        let minimal = r
            .minimal
            .as_ref()
            .expect("rank-deficient, so a minimal set");
        assert_eq!((minimal.rank, minimal.parameters), (24, 24));
        assert!(minimal.condition_number.is_finite() && minimal.o3 > 0.0);
        // The identification's threshold fits no more than the numerical rank.
        assert!(r.fitted_rank <= 24 && r.not_fitted.contains(&"1.Tz".to_string()));
        assert!(text.contains("identify would fit"), "{text}");
        assert!(text.contains("minimal set (24 parameters)"), "{text}");

        // With orientation rows as well, the base and link-1 Tz are still one translation.
        let full = report(&AnalyzeArgs {
            position_only: false,
            ..args
        })
        .unwrap();
        assert_eq!(full.identifiability.rank, 24);
    }
}
