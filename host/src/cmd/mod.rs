//! The `robcal` command line: one subcommand per module, each holding its arguments, the calls
//! into the library and the printing. No module here imports another; nothing outside
//! imports this one but the binary.

pub mod analyze;
pub mod check;
pub mod compensate;
pub mod controller_model;
pub mod evaluate;
pub mod export;
pub mod identify;
pub mod import;
pub mod plan;
pub mod plugins;
pub mod predict;
pub mod run;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use crate::components::ComponentSource;
use crate::job::Job;
use crate::plugins::PluginCatalog;

/// robcal — kinematic calibration of industrial robots.
#[derive(Debug, Parser)]
#[command(name = "robcal", version, about)]
pub struct Cli {
    /// More log output (-v info, -vv debug, -vvv trace); `RUST_LOG` overrides it.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a calibration job: plan, acquire, identify, evaluate, compensate, report.
    Run(run::RunArgs),
    /// Validate a job and print its plan (reachability, identifiability) without moving.
    Check(check::CheckArgs),
    /// Write a job's planned points (joints and TCP poses) as CSV without moving.
    Plan(plan::PlanArgs),
    /// Identify a model's error parameters from a measurement file.
    Identify(WithPlugins<identify::IdentifyArgs>),
    /// Mean and σ of the position errors (Eq. 8) of a model on a measurement file.
    Evaluate(evaluate::EvaluateArgs),
    /// Identify the controller's own nominal model from its reported TCP (Table 2).
    ControllerModel(WithPlugins<controller_model::ControllerModelArgs>),
    /// Compensate a CSV of target poses or a robot program by pose redefinition (Eq. 7).
    Compensate(WithPlugins<CompensateCommand>),
    /// TCP poses of a robot model for a CSV of joint values.
    Predict(predict::PredictArgs),
    /// Identifiability of a model's error parameters over a set of joint values.
    Analyze(analyze::AnalyzeArgs),
    /// List the plugin libraries found, their versions and components, and failures.
    Plugins(plugins::Args),
    /// Build a robot model or a measurement file from another format (`robcal import urdf …`,
    /// `robcal import three-reflectors …`).
    Import(import::ImportArgs),
    /// Write a calibrated robot model into another format (`robcal export urdf …`).
    Export(export::ExportArgs),
}

/// A subcommand's arguments plus the plugin folders to search.
#[derive(Debug, clap::Args)]
pub struct WithPlugins<T: clap::Args> {
    /// The subcommand's own arguments.
    #[command(flatten)]
    pub args: T,
    /// Extra folder to search for plugin libraries (repeatable).
    #[arg(long = "plugin-dir", value_name = "DIR")]
    pub plugin_dirs: Vec<PathBuf>,
}

/// `robcal compensate` with the compensator's name.
#[derive(Debug, clap::Args)]
pub struct CompensateCommand {
    /// The compensator component.
    #[arg(long, default_value = "pose-redefinition")]
    pub compensator: String,
    /// The compensation arguments.
    #[command(flatten)]
    pub args: compensate::CompensateArgs,
}

static STARTED: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();

/// When the command started ([`main`] was called; the first call of this otherwise).
fn started() -> std::time::Instant {
    *STARTED.get_or_init(std::time::Instant::now)
}

/// Runs the command line; returns the process exit code.
pub fn main() -> std::process::ExitCode {
    started();
    let cli = Cli::parse();
    init_tracing(cli.verbose);
    let result = dispatch(&cli.command);
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Every command but `plugins` opens only the plugin libraries whose components it uses.
fn dispatch(command: &Command) -> anyhow::Result<std::process::ExitCode> {
    match command {
        Command::Run(args) => {
            let job = Job::read(&args.job)?;
            let plugins = PluginCatalog::discover(&job.plugin_dirs())?;
            run::run(args, &job, &plugins)
        }
        Command::Check(args) => {
            let job = Job::read(&args.job)?;
            let plugins = PluginCatalog::discover(&job.plugin_dirs())?;
            check::run(&job, &plugins)
        }
        Command::Plan(args) => {
            let job = Job::read(&args.job)?;
            let plugins = PluginCatalog::discover(&job.plugin_dirs())?;
            plan::run(args, &job, &plugins)
        }
        Command::Identify(w) => identify::run(&w.args, &PluginCatalog::discover(&w.plugin_dirs)?),
        Command::Evaluate(args) => evaluate::run(args),
        Command::ControllerModel(w) => {
            controller_model::run(&w.args, &PluginCatalog::discover(&w.plugin_dirs)?)
        }
        Command::Compensate(w) => {
            let catalog = PluginCatalog::discover(&w.plugin_dirs)?;
            let plugins: &dyn ComponentSource = &catalog;
            let mut compensator = plugins.create::<dyn robcal_sdk::Compensator>(
                &w.args.compensator,
                &w.args.args.settings_toml()?,
                "command line",
            )?;
            if let Some(program) = &w.args.args.program {
                let formats = match &w.args.args.format {
                    Some(_) => Vec::new(),
                    // Every program format is asked which extensions it reads: all loaded.
                    None => crate::program::file::program_formats(catalog.load_all())?,
                };
                let format = w.args.args.format.as_deref();
                let format_name = crate::program::file::program_format(format, program, &formats)?;
                let format = plugins.create::<dyn robcal_sdk::ProgramFormat>(
                    &format_name,
                    "",
                    "command line",
                )?;
                return compensate::run_program(
                    &w.args.args,
                    compensator.as_mut(),
                    format.as_ref(),
                    &format_name,
                );
            }
            compensate::run(&w.args.args, compensator.as_mut())
        }
        Command::Predict(args) => predict::run(args),
        Command::Analyze(args) => analyze::run(args),
        Command::Plugins(args) => plugins::run(args),
        Command::Import(args) => import::run(args),
        Command::Export(args) => export::run(args),
    }
}

fn init_tracing(verbose: u8) {
    use tracing_subscriber::EnvFilter;
    let default = match verbose {
        0 => "warn",
        1 => "info",
        2 => "debug",
        _ => "trace",
    };
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(default));
    // Colours only on a terminal: a log piped to a file or a test stays plain text.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_writer(std::io::stderr)
        .try_init();
}
