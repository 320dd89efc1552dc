//! `robcal check JOB`: validate a job and print its plan, without moving anything.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::components::ComponentSource;
use crate::job::Job;
use crate::pipeline::check::{CheckReport, check};

/// Arguments of `robcal check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// The job file (TOML).
    pub job: PathBuf,
}

/// Runs `robcal check`: the plan per volume, reachability, and the identifiability of the
/// calibration points (position-only, at the nominal model).
pub fn run(job: &Job, components: &dyn ComponentSource) -> anyhow::Result<ExitCode> {
    let report = check(job, components)?;
    print_plan(&report);
    print_identifiability(&report);
    print_predicted_accuracy(&report);
    print_designs(&report);
    Ok(ExitCode::SUCCESS)
}

fn print_plan(r: &CheckReport) {
    println!("job `{}`: robot `{}`, {} joints", r.job, r.robot, r.joints);
    println!(
        "{:<16} {:>6} {:>12} {:>9} {:>11}",
        "volume", "side", "calibration", "held-out", "validation"
    );
    for v in &r.volumes {
        println!(
            "{:<16} {:>6.0} {:>12} {:>9} {:>11}",
            v.name, v.side_mm, v.calibration, v.held_out, v.validation
        );
    }
    println!("all {} points reachable within the joint limits", r.points);
    if let Some(iso) = &r.iso9283 {
        println!(
            "ISO 9283: P1–P5 on plane {} of the {:.0} mm cube, reachable; {} cycles uncompensated and {} compensated ({} measurements)",
            iso.plane, iso.side_mm, iso.cycles, iso.cycles, iso.measurements
        );
    }
}

fn print_identifiability(r: &CheckReport) {
    let position = &r.position;
    let id = &position.identifiability;
    println!(
        "identifiability (position only, all calibration points): rank {} of {}, condition number {:.3e}",
        id.rank, id.parameters, id.condition_number
    );
    println!(
        "identifiability (with orientation, a 6-DoF device): rank {} of {}",
        r.with_orientation.identifiability.rank, r.with_orientation.identifiability.parameters
    );
    if id.rank < id.parameters {
        println!(
            "warning: {} of {} parameter directions are not identifiable from this plan",
            id.parameters - id.rank,
            id.parameters
        );
        for group in &id.groups {
            println!("warning: cannot be told apart: {}", group.join(", "));
        }
    }
    println!("{}", r.selection);
    println!(
        "the guard lets identification fit {} of {} ([identification] min_singular_ratio = {:e}){}",
        position.fitted_rank,
        id.parameters,
        r.min_singular_ratio,
        if position.not_fitted.is_empty() {
            String::new()
        } else {
            format!("; never fitted: {}", position.not_fitted.join(", "))
        }
    );
    if !position.weak.is_empty() {
        let weak: Vec<String> = position
            .weak
            .iter()
            .map(|w| format!("{} ± {:.3} {}", w.name, w.std_error, w.unit))
            .collect();
        let assumed = &position.assumed;
        println!(
            "warning: weakly determined from all calibration points at {} mm noise (errors of {} mm / {}°): {}",
            assumed.noise_mm,
            assumed.length_mm,
            assumed.angle_deg,
            weak.join(", ")
        );
    }
}

fn print_predicted_accuracy(r: &CheckReport) {
    let (prior_mm, prior_deg) = r.prior;
    println!(
        "\npredicted accuracy (noise {} mm; directions left out at {prior_mm} mm / {prior_deg}°; a direction is fitted when the noise determines it better than that):",
        r.noise_mm
    );
    println!(
        "{:<16} {:>6} {:>22} {:>26}",
        "volume", "fitted", "from noise mean/max", "unidentified mean/max"
    );
    for region in &r.predicted {
        let p = &region.accuracy;
        println!(
            "{:<16} {:>6} {:>22} {:>26}",
            region.name,
            format!("{}/{}", p.rank, p.parameters),
            format!("{:.3} / {:.3} mm", p.noise_mean_mm, p.noise_max_mm),
            format!(
                "{:.3} / {:.3} mm",
                p.unidentified_mean_mm, p.unidentified_max_mm
            )
        );
    }
    for region in r.predicted.iter().filter(|p| p.off) {
        let p = &region.accuracy;
        println!(
            "warning: region `{}` will be off: {} unidentified directions can still cause \
             {:.2} mm mean, {:.2} mm at worst, at the held-out and validation poses (for errors \
             of {prior_mm} mm / {prior_deg}°), though its own points will fit",
            region.name,
            p.parameters - p.rank,
            p.unidentified_mean_mm,
            p.unidentified_max_mm,
        );
    }
}

fn print_designs(r: &CheckReport) {
    if r.designs.is_empty() {
        return;
    }
    println!(
        "\n{:<16} {:>10} {:>5} {:>9} {:>12} {:>12} {:>12}",
        "orientations", "candidates", "dim", "criterion", "chosen", "fixed", "random"
    );
    let show = |v: f64| {
        if v.is_finite() {
            format!("{v:.3}")
        } else {
            "singular".to_string()
        }
    };
    for d in &r.designs {
        println!(
            "{:<16} {:>10} {:>5} {:>9} {:>12} {:>12} {:>12}",
            d.region,
            d.candidates,
            d.dimension,
            d.criterion.as_str(),
            show(d.chosen),
            d.nominal.map_or("-".to_string(), show),
            show(d.random)
        );
    }
    println!(
        "(criterion on the column-scaled position Jacobian over the pool's identifiable \
         directions: the chosen orientations, the nominal orientation at every point, a \
         random feasible orientation per point; larger is better)"
    );
}
