//! `robcal analyze`: identifiability of a model's error parameters over a set of poses.

use std::fmt::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use crate::identification::analysis::{Assumed, PoseSetAnalysis, analyze_poses};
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
    /// The numerical guard `robcal identify` uses (same option there): the smallest relative
    /// singular value of a fitted direction.
    #[arg(long, default_value_t = crate::identification::options::DEFAULT_MIN_SINGULAR_RATIO)]
    pub min_singular_ratio: f64,
    /// Measurement noise to judge the poses by: 3-D RMS (mm), σ/√3 per axis.
    #[arg(long, value_name = "MM", default_value_t = Assumed::default().noise_mm)]
    pub noise_mm: f64,
    /// Error magnitude assumed for a length parameter without a prior (mm).
    #[arg(long, value_name = "MM", default_value_t = Assumed::default().length_mm)]
    pub prior_mm: f64,
    /// Error magnitude assumed for an angle parameter without a prior (deg).
    #[arg(long, value_name = "DEG", default_value_t = Assumed::default().angle_deg)]
    pub prior_deg: f64,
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
    for (flag, v) in [
        ("--noise-mm", args.noise_mm),
        ("--prior-mm", args.prior_mm),
        ("--prior-deg", args.prior_deg),
    ] {
        if !(v.is_finite() && v > 0.0) {
            anyhow::bail!("{flag} is {v}, expected a positive number");
        }
    }
    Ok(analyze_poses(
        &model,
        &poses,
        args.position_only,
        args.min_singular_ratio,
        Assumed {
            noise_mm: args.noise_mm,
            length_mm: args.prior_mm,
            angle_deg: args.prior_deg,
        },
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
    let _ = writeln!(
        s,
        "rank: {} of {} (relative singular value ≥ {:e}: the numerical guard of identify, --min-singular-ratio)",
        a.rank, a.parameters, r.min_singular_ratio
    );
    let _ = writeln!(
        s,
        "identify would fit {} of {} (the guard's){}",
        r.fitted_rank,
        a.parameters,
        if r.not_fitted.is_empty() {
            String::new()
        } else {
            format!(
                "; never fitted from these poses: {}",
                r.not_fitted.join(", ")
            )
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
    if !a.groups.is_empty() {
        let _ = writeln!(s, "parameters that cannot be told apart:");
        for g in &a.groups {
            let _ = writeln!(s, "  {{{}}}", g.join(", "));
        }
        let _ = writeln!(
            s,
            "drop for a minimal set (kept first: the tool point, the base last; at one tool orientation the tool point last): {}",
            a.unidentifiable.join(", ")
        );
    }
    let assumed = format!(
        "{} mm noise (3-D RMS, --noise-mm) and errors of {} mm / {}° (--prior-mm, --prior-deg; the model's prior where it gives one)",
        r.assumed.noise_mm, r.assumed.length_mm, r.assumed.angle_deg
    );
    if r.weak.is_empty() {
        let _ = writeln!(
            s,
            "at {assumed}, every parameter identify may fit is determined better than its assumed error"
        );
    } else {
        let _ = writeln!(
            s,
            "weakly determined at {assumed}: standard error above the assumed error"
        );
        for w in &r.weak {
            let _ = writeln!(
                s,
                "  {} ± {:.4} {} (assumed {} {})",
                w.name, w.std_error, w.unit, w.assumed, w.unit
            );
        }
        let _ = writeln!(
            s,
            "identify fits these only where k-fold cross-validation on the measurements says they lower the held-out error (with a prior: held near nominal by it)"
        );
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
            min_singular_ratio: crate::identification::options::DEFAULT_MIN_SINGULAR_RATIO,
            noise_mm: 0.087,
            prior_mm: 1.0,
            prior_deg: 0.1,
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
        // The guard fits no more than the numerical rank; of the pair it keeps the link's
        // offset and leaves the base's at its registration.
        assert_eq!(r.fitted_rank, 24);
        assert_eq!(r.not_fitted, vec!["B.Tz".to_string()]);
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

    /// A cube measured with the tool held within ±0.3° of one orientation: every direction is
    /// there numerically (σmin/σmax ≈ 1e-5), yet at the arm's 0.087 mm the tool point comes
    /// out with millimetres of standard error. analyze says so, in mm, instead of calling the
    /// set identifiable.
    #[test]
    fn a_nearly_fixed_orientation_names_the_weak_tool_point_in_mm() {
        use robcal_sdk::kinematics::ik::{IkOptions, inverse_kinematics};
        use robcal_sdk::kinematics::rotation_from_fixed_xyz;
        let dir = Scratch::new("analyze-weak");
        let model = crate::io::load_robot(&irb2000_path()).unwrap();
        let chain = model.chain();
        let mut q = vec![0.0, 0.0, 0.0, 0.0, 0.5, 0.0];
        let mut csv = String::from("q1,q2,q3,q4,q5,q6\n");
        let mut k = 0.0f64;
        for x in [800.0, 1100.0, 1400.0] {
            for y in [-300.0, 0.0, 300.0] {
                for z in [600.0, 900.0, 1200.0] {
                    k += 1.0;
                    let tilt = 0.3f64.to_radians();
                    let r = rotation_from_fixed_xyz(
                        tilt * (2.3 * k).sin(),
                        90f64.to_radians() + tilt * (1.7 * k).cos(),
                        tilt * (0.9 * k).sin(),
                    );
                    let target =
                        nalgebra::Isometry3::from_parts(nalgebra::Translation3::new(x, y, z), r);
                    q = inverse_kinematics(chain, &target, &q, &[], &IkOptions::default()).unwrap();
                    let deg: Vec<String> = q.iter().map(|v| v.to_degrees().to_string()).collect();
                    csv.push_str(&(deg.join(",") + "\n"));
                }
            }
        }
        let args = AnalyzeArgs {
            robot: irb2000_path(),
            joints: dir.write("poses.csv", &csv),
            position_only: true,
            json: false,
            min_singular_ratio: crate::identification::options::DEFAULT_MIN_SINGULAR_RATIO,
            noise_mm: 0.087,
            prior_mm: 1.0,
            prior_deg: 0.1,
        };
        let r = report(&args).unwrap();
        let text = to_text(&r);
        // Only the exact pair is left out by the guard: the rest is resolvable.
        assert_eq!(r.identifiability.rank, 24, "{text}");
        for name in ["6.Tx", "6.Ty", "6.Tz"] {
            let w = r
                .weak
                .iter()
                .find(|w| w.name == name)
                .unwrap_or_else(|| panic!("{name} not weak:\n{text}"));
            assert!(w.std_error > 1.0 && w.unit == "mm", "{w:?}");
            assert!(text.contains(&format!("{name} ± ")), "{text}");
        }
        assert!(
            text.contains("weakly determined at 0.087 mm noise"),
            "{text}"
        );
        assert!(
            !text.contains("determined better than its assumed error"),
            "{text}"
        );
        // With ten times less noise, the standard errors shrink tenfold.
        let quiet = report(&AnalyzeArgs {
            noise_mm: 0.0087,
            ..args
        })
        .unwrap();
        let i = r.parameters.iter().position(|n| n == "6.Tz").unwrap();
        let ratio = r.std_errors[i].unwrap() / quiet.std_errors[i].unwrap();
        assert!((ratio - 10.0).abs() < 1e-6, "{ratio}");
    }
}
