//! `robcal plugins`: every plugin library found, what it offers, and why any failed; the plugin
//! index is written from it.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use crate::plugins::{
    LibraryState, PLUGIN_INDEX_ENV, PLUGIN_PATH_ENV, PluginIndex, PluginRegistry, search_dirs,
};

/// Arguments of `robcal plugins`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Extra directory to search for plugin libraries (repeatable), searched after the
    /// executable's directory and its deps/, before ROBCAL_PLUGIN_PATH.
    #[arg(long = "plugin-dir", value_name = "DIR")]
    pub plugin_dirs: Vec<PathBuf>,
}

/// Loads and checks every plugin library, lists them and writes the plugin index from what it
/// found; fails only if a `--plugin-dir` does not exist.
pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let registry = PluginRegistry::discover(&args.plugin_dirs)?;
    print!("{}", render(&registry, &args.plugin_dirs));
    let mut index = PluginIndex::read(PluginIndex::default_location());
    index.record(&registry);
    println!();
    match index.write() {
        Ok(Some(path)) => println!("Plugin index written: {}", path.display()),
        Ok(None) => println!(
            "No plugin index ({PLUGIN_INDEX_ENV} is empty, or no HOME): every command loads every library"
        ),
        Err(e) => println!(
            "Plugin index {} not written: {e}",
            index
                .location()
                .map(|p| p.display().to_string())
                .unwrap_or_default()
        ),
    }
    Ok(ExitCode::SUCCESS)
}

/// The listing as text.
pub fn render(registry: &PluginRegistry, extra_dirs: &[PathBuf]) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "Searched (in order):");
    for dir in search_dirs(extra_dirs) {
        let _ = writeln!(out, "  {} ({})", dir.path.display(), dir.origin);
    }
    if std::env::var_os(PLUGIN_PATH_ENV).is_none() {
        let _ = writeln!(out, "  ({PLUGIN_PATH_ENV} is not set)");
    }
    let _ = writeln!(out);
    if registry.libraries().is_empty() {
        let _ = writeln!(out, "No plugin libraries found.");
    }
    for entry in registry.libraries() {
        let _ = writeln!(out, "{}", entry.path.display());
        match &entry.state {
            LibraryState::Loaded(library) => {
                let m = library.manifest();
                let _ = writeln!(
                    out,
                    "  library {} {}, built against robcal-sdk {}",
                    m.library, m.version, m.sdk_version
                );
                if m.components.is_empty() {
                    let _ = writeln!(out, "  (no components)");
                }
                for c in &m.components {
                    let _ = writeln!(
                        out,
                        "  {:<12} {:<24} {}",
                        c.kind.as_str(),
                        c.name,
                        c.description
                    );
                }
            }
            LibraryState::Failed(error) => {
                let _ = writeln!(out, "  FAILED: {error}");
            }
            LibraryState::SameAs(first) => {
                let _ = writeln!(out, "  same library as {} (skipped)", first.display());
            }
        }
    }
    let duplicates = registry.duplicates();
    if !duplicates.is_empty() {
        let _ = writeln!(out);
        let _ = writeln!(
            out,
            "Conflicts (requesting one of these is an error until all but one library is removed):"
        );
        for d in duplicates {
            let paths: Vec<String> = d.paths.iter().map(|p| p.display().to_string()).collect();
            let _ = writeln!(out, "  {} `{}`: {}", d.kind, d.name, paths.join(", "));
        }
    }
    out
}
