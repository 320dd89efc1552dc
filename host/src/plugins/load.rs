//! Loading one plugin library: dlopen, abi_stable's version and layout checks, the manifest,
//! and load failures translated into errors that say what to do.

use std::path::Path;

use abi_stable::library::{LibraryError, RootModule, lib_header_from_path};
use robcal_sdk::SDK_VERSION;
use robcal_sdk::abi::{PluginLibrary, PluginModuleRef};

use super::PluginError;

/// Loads one plugin library as its own module and reads its manifest.
pub fn load_library(path: &Path) -> Result<PluginLibrary, PluginError> {
    if !path.is_file() {
        return Err(PluginError::FileNotFound {
            path: path.to_path_buf(),
        });
    }
    // Before dlopen: a truncated library would be mapped past its end and crash the host.
    #[cfg(target_os = "linux")]
    if let Some(problem) = super::elf::elf_problem(path) {
        return Err(PluginError::NotAPlugin {
            path: path.to_path_buf(),
            detail: format!("not a loadable dynamic library ({problem})"),
        });
    }
    let module = lib_header_from_path(path)
        .and_then(|header| header.init_root_module::<PluginModuleRef>())
        .map_err(|error| library_error(path, error))?;
    let library = PluginLibrary::new(module).map_err(|error| PluginError::LoadFailed {
        path: path.to_path_buf(),
        detail: format!("its manifest failed: {error}"),
    })?;
    tracing::debug!(library = %path.display(), "plugin library loaded");
    Ok(library)
}

fn library_error(path: &Path, error: LibraryError) -> PluginError {
    let path = path.to_path_buf();
    match error {
        LibraryError::OpenError { err, .. } => PluginError::NotAPlugin {
            path,
            detail: format!("not a loadable dynamic library ({err})"),
        },
        LibraryError::GetSymbolError { .. } => PluginError::NotAPlugin {
            path,
            detail: "it has no robcal root module (a plugin crate must call \
                     robcal_sdk::export_plugin!)"
                .to_owned(),
        },
        LibraryError::IncompatibleVersionNumber { actual_version, .. } => {
            PluginError::IncompatibleSdkVersion {
                path,
                library: actual_version.to_string(),
                host: PluginModuleRef::VERSION_STRINGS.to_string(),
            }
        }
        LibraryError::AbiInstability(report) => PluginError::IncompatibleLayout {
            path,
            host: SDK_VERSION.to_owned(),
            detail: layout_mismatches(&report.to_string()),
        },
        other => PluginError::LoadFailed {
            path,
            detail: first_lines(&other.to_string(), 12),
        },
    }
}

/// The mismatches in abi_stable's layout report (thousands of lines): for each `Error:` entry,
/// the type it was found in, what was expected and what was found.
fn layout_mismatches(report: &str) -> String {
    let lines: Vec<&str> = report.lines().map(str::trim).collect();
    let mut found: Vec<String> = Vec::new();
    let mut current_type = "?";
    let mut in_found_layout = false;
    for (i, line) in lines.iter().enumerate() {
        if *line == "Layout of found type:" {
            in_found_layout = true;
        } else if in_found_layout && let Some(ty) = line.strip_prefix("type:") {
            current_type = ty;
            in_found_layout = false;
        } else if let Some(what) = line.strip_prefix("Error:") {
            let value_after = |label: &str| {
                lines[i..]
                    .iter()
                    .position(|l| *l == label)
                    .and_then(|k| lines.get(i + k + 1))
                    .copied()
                    .unwrap_or("?")
            };
            let entry = format!(
                "{current_type}: {what} (this robcal: {}, the library: {})",
                value_after("Expected:"),
                value_after("Found:")
            );
            if !found.contains(&entry) {
                found.push(entry);
            }
        }
    }
    if found.is_empty() {
        return first_lines(report, 12);
    }
    found.join("; ")
}

/// The first `n` non-empty lines of `text`, joined with ` | `, with a note if cut.
fn first_lines(text: &str, n: usize) -> String {
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    let mut out = lines[..lines.len().min(n)].join(" | ");
    if lines.len() > n {
        out.push_str(&format!(" | … ({} more lines)", lines.len() - n));
    }
    out
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::*;

    #[test]
    fn a_missing_file_is_named() {
        let err = load_library(Path::new("/nonexistent/librobcal_x.so")).unwrap_err();
        assert_eq!(
            err,
            PluginError::FileNotFound {
                path: PathBuf::from("/nonexistent/librobcal_x.so")
            }
        );
        assert!(
            err.to_string()
                .contains("/nonexistent/librobcal_x.so: no such file")
        );
    }
}
