//! `robcal identify`: fit a robot model's error parameters to a measurement file.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use robcal_sdk::model::ControllerFrame as ModelControllerFrame;

use crate::components::ComponentSource;
use crate::identification::options::{DEFAULT_ASSUMED_DEG, DEFAULT_ASSUMED_MM, DEFAULT_FOLDS};
use crate::identification::options::{
    DEFAULT_HUBER_K, DEFAULT_MAX_PRIOR_RATIO, DEFAULT_MIN_SINGULAR_RATIO, DEFAULT_OUTLIER_THRESHOLD,
};
use crate::identification::{
    Calibration, CalibrationOptions, Loss, SelectMode, Selection, by_region, calibrate_by_held_out,
    calibrate_gated, fitted_range, observations, outside_limits, refit_parameters,
    registered_controller_frame, registration_parameters, tool_point_parameters,
};
use crate::io::{MeasurementSet, OutputFiles, load_robot};
use crate::report::{CalibrationSummary, sha256_hex};

/// Arguments of `robcal identify`.
#[derive(Debug, clap::Args)]
pub struct IdentifyArgs {
    /// Robot model TOML (the nominal model, or a previous calibration).
    #[arg(long)]
    pub robot: PathBuf,
    /// Measurement CSV (q1..qN, x, y, z, …).
    #[arg(long)]
    pub data: PathBuf,
    /// Solver component.
    #[arg(long, default_value = "lm")]
    pub solver: String,
    /// Solver settings as inline TOML, e.g. `lambda = 4.0`.
    #[arg(long, default_value = "")]
    pub solver_settings: String,
    /// Where to write the calibrated model (robot TOML).
    #[arg(long)]
    pub output: Option<PathBuf>,
    /// Where to write the JSON report.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Refit only part of an already calibrated model: `base` (after the robot was moved),
    /// `tool` (after a tool change, from a few poses on marks of known coordinates) or a
    /// comma-separated list of parameter names.
    #[arg(long)]
    pub refit: Option<String>,
    /// Weight of orientation residuals when the file has rx, ry, rz (mm per rad, > 0).
    #[arg(long, default_value_t = 500.0, value_parser = crate::io::limits::positive_arg)]
    pub orientation_weight: f64,
    /// Refuse rows whose joints lie outside the model's joint limits (otherwise a warning).
    #[arg(long)]
    pub strict: bool,
    /// Where to write the report as a self-contained HTML page.
    #[arg(long, value_name = "FILE")]
    pub html: Option<PathBuf>,
    /// Write the outputs even when the solver did not converge (iteration limit); the report
    /// then says `calibration.converged: false`.
    #[arg(long)]
    pub accept_unconverged: bool,
    /// Fit only the base placement and the tool point (the registration) and write that model.
    #[arg(long, conflicts_with = "refit")]
    pub registration_only: bool,
    /// The device's stated position σ per axis (mm); by default estimated from the data
    /// (median point residual). Points with `sx,sy,sz` columns use their own.
    #[arg(long, value_name = "MM")]
    pub measurement_sigma: Option<f64>,
    /// Orientation σ per axis (deg): orientation rows weighted by it instead of
    /// `--orientation-weight`.
    #[arg(long, value_name = "DEG")]
    pub orientation_sigma: Option<f64>,
    /// Robust loss: `huber` or `squared` (plain least squares).
    #[arg(long, default_value = "huber")]
    pub loss: String,
    /// Huber threshold k on the standardised point residual t = ‖(M − P)/σ‖/√3.
    #[arg(long, default_value_t = DEFAULT_HUBER_K)]
    pub huber_k: f64,
    /// Standardised point residual above which a point is reported as an outlier.
    #[arg(long, default_value_t = DEFAULT_OUTLIER_THRESHOLD)]
    pub outlier_threshold: f64,
    /// The numerical guard: a parameter is left out when it adds no direction whose relative
    /// singular value (unit-scaled columns) is at least this.
    #[arg(long, default_value_t = DEFAULT_MIN_SINGULAR_RATIO)]
    pub min_singular_ratio: f64,
    /// How the fitted parameters are chosen: `rule` (guard, priors, and k-fold
    /// cross-validation of the parameters without a prior) or `cv` (the registration, joint
    /// offsets, full and rule sets compared by exact k-fold held-out error, over the points or
    /// the file's session / region column).
    #[arg(long, default_value = "rule")]
    pub select: String,
    /// Folds of the cross-validation (0: fit every parameter the guard keeps; fewer points
    /// than folds: one point a fold).
    #[arg(long, default_value_t = DEFAULT_FOLDS)]
    pub folds: usize,
    /// Error magnitude assumed for a length parameter without a prior (mm): one the data
    /// determine less well is fitted only when cross-validation shows it lowers the held-out
    /// error (as `analyze` and `check` judge a pose set).
    #[arg(long, value_name = "MM", default_value_t = DEFAULT_ASSUMED_MM)]
    pub prior_mm: f64,
    /// The same for an angle parameter (deg).
    #[arg(long, value_name = "DEG", default_value_t = DEFAULT_ASSUMED_DEG)]
    pub prior_deg: f64,
    /// Fit a parameter with a prior only when its posterior σ is below this fraction of its
    /// prior σ.
    #[arg(long, default_value_t = DEFAULT_MAX_PRIOR_RATIO)]
    pub max_prior_ratio: f64,
    /// Payload mass (kg) carried while measuring, replacing the model's `[payload]`.
    #[arg(long, value_name = "KG")]
    pub payload_kg: Option<f64>,
    /// Payload centre of mass in the tool frame, `x,y,z` (mm); default the TCP.
    #[arg(
        long,
        value_name = "MM",
        value_delimiter = ',',
        requires = "payload_kg"
    )]
    pub payload_com: Option<Vec<f64>>,
    /// Links whose joint compliance (rad/(N·m)) to try, comma-separated (e.g. `2,3`); kept only
    /// when the held-out gate says so.
    #[arg(long, value_name = "LINKS", value_delimiter = ',')]
    pub compliance: Vec<String>,
    /// Prior σ of those compliances (rad/(N·m)) where the model gives none.
    #[arg(long, value_name = "RAD_PER_NM")]
    pub compliance_prior: Option<f64>,
    /// Folds of the held-out gate on the compliance class.
    #[arg(long, default_value_t = crate::identification::gate::DEFAULT_FOLDS)]
    pub gate_folds: usize,
}

impl IdentifyArgs {
    /// The calibration settings these arguments give (`seed_base` and `seed_tool` aside).
    pub fn options(&self) -> anyhow::Result<CalibrationOptions> {
        let positive = |v: f64, what: &str| -> anyhow::Result<f64> {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                anyhow::bail!("{what} is {v}, expected a positive number")
            }
        };
        let loss = match self.loss.as_str() {
            "huber" => Loss::Huber(positive(self.huber_k, "--huber-k")?),
            "squared" => Loss::Squared,
            other => anyhow::bail!("--loss `{other}`: expected `huber` or `squared`"),
        };
        if !(self.max_prior_ratio > 0.0 && self.max_prior_ratio <= 1.0) {
            anyhow::bail!(
                "--max-prior-ratio is {}, expected a number in (0, 1]",
                self.max_prior_ratio
            );
        }
        if !(0.0..1.0).contains(&self.min_singular_ratio) {
            anyhow::bail!(
                "--min-singular-ratio is {}, expected a number in [0, 1)",
                self.min_singular_ratio
            );
        }
        if self.folds == 1 {
            anyhow::bail!("--folds is 1, expected 0 (no cross-validation) or at least 2");
        }
        Ok(CalibrationOptions {
            orientation_weight: positive(self.orientation_weight, "--orientation-weight")?,
            orientation_sigma: self
                .orientation_sigma
                .map(|s| positive(s, "--orientation-sigma").map(f64::to_radians))
                .transpose()?,
            seed_base: true,
            seed_tool: false,
            accept_unconverged: self.accept_unconverged,
            selection: Selection {
                min_singular_ratio: self.min_singular_ratio,
                max_prior_ratio: self.max_prior_ratio,
                folds: self.folds,
                assumed_mm: positive(self.prior_mm, "--prior-mm")?,
                assumed_deg: positive(self.prior_deg, "--prior-deg")?,
            },
            loss,
            outlier_threshold: positive(self.outlier_threshold, "--outlier-threshold")?,
            measurement_sigma: self
                .measurement_sigma
                .map(|s| positive(s, "--measurement-sigma"))
                .transpose()?,
        })
    }
}

/// The JSON report of `robcal identify`.
#[derive(Debug, serde::Serialize)]
struct IdentifyReport<'a> {
    robot: String,
    robot_sha256: String,
    data: String,
    data_sha256: String,
    solver: &'a str,
    points: usize,
    calibration: CalibrationSummary,
}

/// Runs `robcal identify`.
pub fn run(args: &IdentifyArgs, components: &dyn ComponentSource) -> anyhow::Result<ExitCode> {
    let mut model = load_robot(&args.robot)?;
    if let Some(kg) = args.payload_kg {
        let com = match args.payload_com.as_deref() {
            None => [0.0; 3],
            Some(&[x, y, z]) => [x, y, z],
            Some(v) => anyhow::bail!(
                "--payload-com has {} values, expected three: x,y,z (mm, tool frame)",
                v.len()
            ),
        };
        model = model.with_payload(Some(crate::job::payload(
            kg,
            com,
            "--payload-kg/--payload-com",
        )?));
    }
    if let Some(p) = args.compliance_prior
        && !(p.is_finite() && p > 0.0)
    {
        anyhow::bail!("--compliance-prior is {p}, expected a positive number (rad/(N·m))");
    }
    if args.gate_folds < 2 {
        anyhow::bail!("--gate-folds is {}, expected at least 2", args.gate_folds);
    }
    if !args.compliance.is_empty() {
        model = model
            .with_compliance(&args.compliance, args.compliance_prior)
            .map_err(|e| anyhow::anyhow!("--compliance: {}", e.message))?;
    }
    let set = MeasurementSet::read(&args.data, model.chain().joint_count())?;
    let data = args.data.display().to_string();
    let outside = outside_limits(&model, &set, &data);
    if !outside.is_empty() {
        let rows = outside.join("\n");
        if args.strict {
            anyhow::bail!(
                "{} rows have joints outside the model's limits (--strict):\n{rows}",
                outside.len()
            );
        }
        eprintln!(
            "warning: {} rows have joints outside the model's limits:\n{rows}",
            outside.len()
        );
    }
    let mut outputs = OutputFiles::new(&[&args.robot, &args.data]);
    let obs = observations(&model, &set);
    let mut options = args.options()?;
    let mut solver = components.create::<dyn robcal_sdk::Solver>(
        &args.solver,
        &args.solver_settings,
        "--solver-settings",
    )?;
    let select = SelectMode::parse(&args.select, "--select")?;
    let (mut fitted, seed_base) = match &args.refit {
        Some(what) => {
            let names = refit_parameters(&model, what)?;
            println!("refitting only: {}", names.join(", "));
            (names, what == "base")
        }
        None if args.registration_only => {
            let names = registration_parameters(&model)?;
            println!("registration only: {}", names.join(", "));
            (names, true)
        }
        None => (model.parameter_names(), true),
    };
    let named_set = args.refit.is_some() || args.registration_only;
    if named_set && select == SelectMode::Cv {
        anyhow::bail!(
            "--select cv chooses the parameters itself: not with --refit or --registration-only"
        );
    }
    let mut fit_model = model.with_identified(&fitted).context("--refit")?;
    options.seed_base = seed_base;
    // Without a refit the tool point is as unknown as the base: register both, to start from
    // and for "before".
    options.seed_tool = args.refit.is_none();
    if named_set {
        // The user named the set: fit all of it that the data can resolve.
        options.selection.folds = 0;
    }
    let context = || format!("identifying from {data} ({} points)", obs.len());
    let result = if select == SelectMode::Cv {
        let groups = set.groups();
        let groups = groups.as_ref().map(|(g, kind)| (g.as_slice(), *kind));
        let (result, names) = calibrate_by_held_out(
            &fit_model,
            &obs,
            groups,
            solver.as_mut(),
            &options,
            args.gate_folds,
        )
        .with_context(context)?;
        fitted = names;
        fit_model = model.with_identified(&fitted)?;
        result
    } else {
        calibrate_gated(&fit_model, &obs, solver.as_mut(), &options, args.gate_folds)
            .with_context(context)?
    };
    let summary = CalibrationSummary::from(&result);
    print!("{}", summary.parameter_table());
    print!("{}", summary.diagnostics());
    if let Some(gate) = &result.gate {
        print!("{}", gate.lines());
    }
    if let Some(candidates) = &result.candidates {
        print!("{}", candidates.lines());
    }
    print!("{}", summary.tool_point());
    let before = match (options.seed_base, options.seed_tool) {
        (true, true) if !tool_point_parameters(fit_model.chain()).is_empty() => {
            "nominal, base and tool point registered"
        }
        (true, _) => "nominal, base registered",
        _ => "as given",
    };
    println!(
        "{} points: mean error {:.4} mm before ({before}), {:.4} mm after; {} iterations, stopped on {}{}",
        obs.len(),
        result.before.mean,
        result.after.mean,
        result.solution.iterations,
        result.solution.stop.as_str(),
        if result.converged {
            ""
        } else {
            " (NOT converged)"
        }
    );
    for group in &result.identifiability.groups {
        println!("not separately identifiable: {}", group.join(", "));
    }
    if let Some(out) = &args.output {
        // Keep the original identify flags so the file can be recalibrated as a whole later;
        // the controller frame registered here goes with it, for `robcal compensate`.
        // So are the joint ranges and TCP box of the points, where the model holds; a refit
        // keeps those of the calibration it refits (its link parameters hold where they did,
        // and the box is in the controller's frame, which moves with the robot).
        let frame = registered_controller_frame(&fit_model, &obs);
        let range = match (&args.refit, model.calibrated_range()) {
            (Some(_), Some(range)) => Some(range.clone()),
            _ => fitted_range(&model, &obs, &frame),
        };
        let calibrated = model
            .with_fitted_delta(&fitted, &result.delta)?
            .with_controller_frame(Some(ModelControllerFrame::from_isometry(&frame)))
            .with_position_only(obs.iter().all(|o| o.orientation.is_none()))
            .with_calibrated_range(range);
        outputs.add(out, &calibrated.to_toml())?;
    }
    if let Some(path) = &args.report {
        let report = IdentifyReport {
            robot: args.robot.display().to_string(),
            robot_sha256: sha256_hex(&std::fs::read(&args.robot)?),
            data: args.data.display().to_string(),
            data_sha256: sha256_hex(&std::fs::read(&args.data)?),
            solver: &args.solver,
            points: obs.len(),
            calibration: summary.clone(),
        };
        outputs.add(path, &serde_json::to_string_pretty(&report)?)?;
    }
    if let Some(path) = &args.html {
        let page = identify_page(args, &fit_model, &set, &obs, &result, summary)?;
        outputs.add(path, &page.render())?;
    }
    outputs.commit()?;
    Ok(ExitCode::SUCCESS)
}

/// The HTML page of `robcal identify`: per region of the file, the fit before (nominal, base
/// and tool point registered) and after, on the points the parameters were fitted to.
fn identify_page(
    args: &IdentifyArgs,
    model: &robcal_sdk::model::RobotModelFile,
    set: &MeasurementSet,
    obs: &[crate::identification::Observation],
    result: &Calibration,
    summary: CalibrationSummary,
) -> anyhow::Result<crate::html::Page> {
    use crate::html::{InputFile, Page, RegionErrors};
    let chain = model.chain();
    let regions = by_region(set, obs)
        .iter()
        .map(|(name, sub)| {
            let detail = format!("{} points of the measurement file", sub.len());
            RegionErrors::from_observations(
                name,
                &detail,
                chain,
                &result.reference_delta,
                &result.delta,
                sub,
            )
        })
        .collect();
    let mut facts = vec![
        ("command".to_string(), "robcal identify".to_string()),
        ("robot".to_string(), model.name().to_string()),
        ("solver".to_string(), args.solver.clone()),
    ];
    if !args.solver_settings.is_empty() {
        facts.push(("solver settings".to_string(), args.solver_settings.clone()));
    }
    if let Some(what) = &args.refit {
        facts.push(("refit".to_string(), what.clone()));
    }
    facts.push((
        "date".to_string(),
        humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string(),
    ));
    facts.push(("robcal".to_string(), env!("CARGO_PKG_VERSION").to_string()));
    Ok(Page {
        title: format!("{} from {}", model.name(), args.data.display()),
        facts,
        inputs: vec![
            InputFile::read("robot model", &args.robot)?,
            InputFile::read("measurements", &args.data)?,
        ],
        series: [
            "before calibration".to_string(),
            "after calibration".to_string(),
        ],
        points_note: format!(
            "Errors on the points the parameters were fitted to (not held out), per region of \
             the measurement file. \u{201c}Before\u{201d} is the given model{}.",
            match args.refit.as_deref() {
                None => " with only its base placement and tool point fitted to all points",
                Some("base") => " with only its base placement fitted to all points",
                Some(_) => " as it is",
            }
        ),
        regions,
        calibration: Some(summary),
        validation: Vec::new(),
        iso9283: None,
        held_out: Vec::new(),
        plan: None,
    })
}
