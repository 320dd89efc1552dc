//! `robcal evaluate`: Eq. 8 for a model on a measurement file, overall and per region.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::html::evaluation::evaluation_page;
use crate::identification::evaluation::evaluate;
use crate::identification::{
    EXIT_OUTSIDE_RANGE, by_region, observations, outside_limits, range_summary, range_warning,
};
use crate::io::{MeasurementSet, OutputFiles, load_robot};

/// Arguments of `robcal evaluate`.
#[derive(Debug, clap::Args)]
pub struct EvaluateArgs {
    /// Robot model TOML.
    #[arg(long)]
    pub robot: PathBuf,
    /// Measurement CSV.
    #[arg(long)]
    pub data: PathBuf,
    /// Print JSON instead of a table (per group: statistics and per-point errors).
    #[arg(long)]
    pub json: bool,
    /// Where to write the evaluation as a self-contained HTML page.
    #[arg(long, value_name = "FILE")]
    pub html: Option<PathBuf>,
    /// Exit with code 3 when a point lies outside the model's calibrated range (otherwise a
    /// warning).
    #[arg(long)]
    pub strict: bool,
}

/// Runs `robcal evaluate`.
pub fn run(args: &EvaluateArgs) -> anyhow::Result<ExitCode> {
    let model = load_robot(&args.robot)?;
    let set = MeasurementSet::read(&args.data, model.chain().joint_count())?;
    for row in outside_limits(&model, &set, &args.data.display().to_string()) {
        eprintln!("warning: {row}");
    }
    let obs = observations(&model, &set);
    let mut groups = vec![("all".to_string(), obs.clone())];
    if !set.regions().is_empty() {
        groups.extend(by_region(&set, &obs));
    }
    let rows: Vec<_> = groups
        .iter()
        .map(|(region, sub)| evaluate(&model, region, sub))
        .collect();
    // The first group holds every point, in file order.
    let outside: Vec<_> = rows[0]
        .points
        .iter()
        .filter(|p| !p.outside_range.is_empty())
        .collect();
    let source = args.data.display().to_string();
    for p in &outside {
        eprintln!(
            "warning: {}",
            range_warning(&format!("{source}:{}", p.line), &p.outside_range)
        );
    }
    if !outside.is_empty() {
        eprintln!(
            "warning: {}",
            range_summary(outside.len(), obs.len(), "points")
        );
    }
    if let Some(path) = &args.html {
        let mut outputs = OutputFiles::new(&[&args.robot, &args.data]);
        outputs.add(
            path,
            &evaluation_page(&model, &args.robot, &args.data, &groups)?.render(),
        )?;
        outputs.commit()?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        print_table(&rows, model.calibrated_range().is_some());
    }
    if args.strict && !outside.is_empty() {
        return Ok(ExitCode::from(EXIT_OUTSIDE_RANGE));
    }
    Ok(ExitCode::SUCCESS)
}

/// The table of `robcal evaluate`: per group, Eq. 8 as given and base registered, and with
/// `split` (the model records its calibrated range) inside and outside that range.
fn print_table(rows: &[crate::identification::evaluation::Evaluation], split: bool) {
    let mut header = format!(
        "{:<16} {:>6} {:>24} {:>24}",
        "region", "points", "as given Ē ± σ (mm)", "base registered Ē ± σ"
    );
    if split {
        header += &format!(
            " {:>24} {:>24}",
            "inside range Ē ± σ (n)", "outside Ē ± σ (n)"
        );
    }
    println!("{header}");
    let stats = |e: &crate::identification::ErrorStats| format!("{:.4} ± {:.4}", e.mean, e.std_dev);
    for r in rows {
        let mut line = format!(
            "{:<16} {:>6} {:>24} {:>24}",
            r.region,
            r.as_given.n,
            stats(&r.as_given),
            stats(&r.base_registered)
        );
        for part in [&r.inside, &r.outside].into_iter().flatten() {
            let text = if part.n == 0 {
                "-".to_string()
            } else {
                format!("{} ({})", stats(part), part.n)
            };
            line += &format!(" {text:>24}");
        }
        println!("{line}");
    }
}
