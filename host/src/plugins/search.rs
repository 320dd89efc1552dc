//! Where plugins are looked for: the search directories in order, the file-name convention,
//! and the choice between cargo's two copies of a freshly built library.

use std::path::{Path, PathBuf};

use super::{PLUGIN_PATH_ENV, PluginError};

/// Where a plugin directory came from, in search order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DirOrigin {
    /// The directory of the running executable.
    Executable,
    /// The executable's `deps/` folder (where `cargo test` leaves cdylibs).
    ExecutableDeps,
    /// Given by the caller (a job's `plugin_dirs`, `--plugin-dir`): must exist.
    Explicit,
    /// An entry of `ROBCAL_PLUGIN_PATH`.
    Environment,
}

impl std::fmt::Display for DirOrigin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            DirOrigin::Executable => "next to the executable",
            DirOrigin::ExecutableDeps => "the executable's deps/",
            DirOrigin::Explicit => "plugin directory given",
            DirOrigin::Environment => PLUGIN_PATH_ENV,
        })
    }
}

/// One directory to search.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SearchDir {
    /// The directory.
    pub path: PathBuf,
    /// Where it came from.
    pub origin: DirOrigin,
}

/// The directories to search, in order: executable dir, its `deps/`, `extra_dirs`, then
/// `ROBCAL_PLUGIN_PATH`.
pub fn search_dirs(extra_dirs: &[PathBuf]) -> Vec<SearchDir> {
    let mut dirs = Vec::new();
    if let Some(exe_dir) = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(Path::to_path_buf))
    {
        dirs.push(SearchDir {
            path: exe_dir.join("deps"),
            origin: DirOrigin::ExecutableDeps,
        });
        dirs.insert(
            0,
            SearchDir {
                path: exe_dir,
                origin: DirOrigin::Executable,
            },
        );
    }
    dirs.extend(extra_dirs.iter().map(|path| SearchDir {
        path: path.clone(),
        origin: DirOrigin::Explicit,
    }));
    if let Some(value) = std::env::var_os(PLUGIN_PATH_ENV) {
        dirs.extend(
            std::env::split_paths(&value)
                .filter(|p| !p.as_os_str().is_empty())
                .map(|path| SearchDir {
                    path,
                    origin: DirOrigin::Environment,
                }),
        );
    }
    dirs
}

/// Whether `file_name` follows the plugin naming convention (`librobcal_*.so` on Linux).
pub fn is_plugin_file_name(file_name: &str) -> bool {
    let prefix = format!("{}robcal_", std::env::consts::DLL_PREFIX);
    let suffix = std::env::consts::DLL_SUFFIX;
    file_name.len() > prefix.len() + suffix.len()
        && file_name.starts_with(&prefix)
        && file_name.ends_with(suffix)
}

/// The plugin files in `dirs`, in search order (sorted by name within a directory).
///
/// A missing [`DirOrigin::Explicit`] directory is an error; other missing directories are
/// skipped (the executable may have no `deps/`, `ROBCAL_PLUGIN_PATH` may name stale entries).
pub fn plugin_files(dirs: &[SearchDir]) -> Result<Vec<PathBuf>, PluginError> {
    let mut files = Vec::new();
    for dir in dirs {
        let entries = match std::fs::read_dir(&dir.path) {
            Ok(entries) => entries,
            Err(_) if dir.origin != DirOrigin::Explicit => {
                tracing::debug!(dir = %dir.path.display(), origin = %dir.origin, "plugin directory not readable, skipped");
                continue;
            }
            Err(_) => {
                return Err(PluginError::DirNotFound {
                    path: dir.path.clone(),
                    origin: dir.origin.to_string(),
                });
            }
        };
        let mut found: Vec<PathBuf> = entries
            .filter_map(|entry| entry.ok())
            .map(|entry| entry.path())
            .filter(|path| {
                path.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(is_plugin_file_name)
                    && path.is_file()
            })
            .collect();
        found.sort();
        files.extend(found);
    }
    Ok(files)
}

/// Cargo leaves a copy of each plugin in `target/<profile>/` and another in its `deps/`; after a
/// partial rebuild (`cargo test -p …`) the two differ. Of such a pair keep only the newer file,
/// so a stale build artefact is neither loaded nor reported as a second library.
pub(super) fn newest_build_copies(files: Vec<PathBuf>) -> Vec<PathBuf> {
    let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    let twin = |p: &Path| -> Option<PathBuf> {
        let (dir, name) = (p.parent()?, p.file_name()?);
        if dir.file_name() == Some(std::ffi::OsStr::new("deps")) {
            Some(dir.parent()?.join(name))
        } else {
            Some(dir.join("deps").join(name))
        }
    };
    files
        .iter()
        .filter(|p| match twin(p) {
            Some(t) if files.contains(&t) => {
                let keep = modified(p) >= modified(&t) && (modified(p) != modified(&t) || p.parent().and_then(Path::file_name) == Some(std::ffi::OsStr::new("deps")));
                if !keep {
                    tracing::debug!(skipped = %p.display(), newer = %t.display(), "older build copy of a plugin");
                }
                keep
            }
            _ => true,
        })
        .cloned()
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn naming_convention_keeps_proc_macros_and_rlibs_out() {
        assert!(is_plugin_file_name("librobcal_lm.so"));
        assert!(is_plugin_file_name("librobcal_virtual_cell.so"));
        assert!(!is_plugin_file_name("libserde_derive-a8e79acc9425ed09.so"));
        assert!(!is_plugin_file_name("librobcal_lm.rlib"));
        assert!(!is_plugin_file_name("librobcal.so"));
        assert!(!is_plugin_file_name("librobcal_.so"));
    }

    #[test]
    fn search_order_is_exe_deps_explicit_then_environment() {
        let dirs = search_dirs(&[PathBuf::from("/job/plugins")]);
        let origins: Vec<DirOrigin> = dirs.iter().map(|d| d.origin).collect();
        assert_eq!(
            &origins[..3],
            &[
                DirOrigin::Executable,
                DirOrigin::ExecutableDeps,
                DirOrigin::Explicit
            ]
        );
        assert!(dirs[1].path.ends_with("deps"));
        assert_eq!(dirs[2].path, PathBuf::from("/job/plugins"));
    }

    #[test]
    fn a_missing_explicit_directory_is_an_error_a_missing_default_is_not() {
        let missing = PathBuf::from("/nonexistent/robcal-plugins");
        let explicit = [SearchDir {
            path: missing.clone(),
            origin: DirOrigin::Explicit,
        }];
        let err = plugin_files(&explicit).unwrap_err();
        assert_eq!(
            err.to_string(),
            "plugin directory /nonexistent/robcal-plugins (plugin directory given): no such directory"
        );
        let env = [SearchDir {
            path: missing,
            origin: DirOrigin::Environment,
        }];
        assert_eq!(plugin_files(&env).unwrap(), Vec::<PathBuf>::new());
    }
}
