//! Where plugins are looked for: the search directories in order, the file-name convention,
//! and the choice between cargo's two copies of a freshly built library.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use super::{FileStamp, PLUGIN_PATH_ENV, PluginError};

/// Where a plugin directory came from, in search order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DirOrigin {
    /// The directory of the running executable.
    Executable,
    /// The executable's `deps/` folder (where `cargo test` leaves cdylibs).
    ExecutableDeps,
    /// `<exe dir>/../lib/robcal/plugins`, where `scripts/install.sh` puts the plugins.
    Installed,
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
            DirOrigin::Installed => "installed beside the executable",
            DirOrigin::Explicit => "plugin directory given",
            DirOrigin::Environment => PLUGIN_PATH_ENV,
        })
    }
}

/// Where an installation keeps the plugins, relative to the prefix holding `bin/robcal`.
pub const INSTALLED_PLUGIN_DIR: &str = "lib/robcal/plugins";

/// One directory to search.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SearchDir {
    /// The directory.
    pub path: PathBuf,
    /// Where it came from.
    pub origin: DirOrigin,
}

/// The directories to search, in order: executable dir, its `deps/`,
/// `<exe dir>/../lib/robcal/plugins` (an installation), `extra_dirs`, then `ROBCAL_PLUGIN_PATH`.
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
        if let Some(prefix) = exe_dir.parent() {
            dirs.push(SearchDir {
                path: prefix.join(INSTALLED_PLUGIN_DIR),
                origin: DirOrigin::Installed,
            });
        }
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
    plugin_files_listed(dirs, plugin_names)
}

/// The names in folder `dir` that follow the plugin naming convention, in no order.
pub(super) fn plugin_names(dir: &Path) -> std::io::Result<Vec<String>> {
    Ok(std::fs::read_dir(dir)?
        .filter_map(|entry| entry.ok()?.file_name().into_string().ok())
        .filter(|name| is_plugin_file_name(name))
        .collect())
}

/// [`plugin_files`], with the plugin names of each folder from `list` (a cached listing, or
/// [`plugin_names`]).
pub(super) fn plugin_files_listed(
    dirs: &[SearchDir],
    mut list: impl FnMut(&Path) -> std::io::Result<Vec<String>>,
) -> Result<Vec<PathBuf>, PluginError> {
    let mut files = Vec::new();
    for dir in dirs {
        let names = match list(&dir.path) {
            Ok(names) => names,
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
        let mut found: Vec<PathBuf> = names
            .iter()
            .map(|name| dir.path.join(name))
            .filter(|path| path.is_file())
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
    let deps = Some(std::ffi::OsStr::new("deps"));
    let twin = |p: &Path| -> Option<PathBuf> {
        let (dir, name) = (p.parent()?, p.file_name()?);
        if dir.file_name() == deps {
            Some(dir.parent()?.join(name))
        } else {
            Some(dir.join("deps").join(name))
        }
    };
    // Each file's modification time, read once, for the files whose twin was found too.
    let found: HashSet<&PathBuf> = files.iter().collect();
    let modified: HashMap<&Path, Option<std::time::SystemTime>> = files
        .iter()
        .filter(|p| twin(p).is_some_and(|t| found.contains(&t)))
        .map(|p| {
            let time = std::fs::metadata(p).and_then(|m| m.modified()).ok();
            (p.as_path(), time)
        })
        .collect();
    let keep = |p: &Path| match twin(p) {
        Some(t) if found.contains(&t) => {
            let (mine, theirs) = (modified[p], modified[t.as_path()]);
            // Of two equal times (cargo's hard link) the copy in deps/ stands for both.
            let keep =
                mine > theirs || (mine == theirs && p.parent().and_then(Path::file_name) == deps);
            if !keep {
                tracing::debug!(skipped = %p.display(), newer = %t.display(), "older build copy of a plugin");
            }
            keep
        }
        _ => true,
    };
    files.iter().filter(|p| keep(p)).cloned().collect()
}

/// A plugin file found, and whether it is the same file as an earlier one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct FoundFile {
    /// The path as found.
    pub path: PathBuf,
    /// Its canonical path (the path as found when that fails).
    pub canonical: PathBuf,
    /// The stamp of the file it names (`None` if it cannot be read).
    pub stamp: Option<FileStamp>,
    /// The position of an earlier file that is this same file.
    pub same_as: Option<usize>,
}

/// The files in order, each marked with the earlier file it is the same file as: the same
/// canonical path (a repeat, a symlink) or the same inode (a hard link, as cargo's `deps/`).
pub(super) fn distinct_files(files: impl IntoIterator<Item = PathBuf>) -> Vec<FoundFile> {
    let mut by_canonical: HashMap<PathBuf, usize> = HashMap::new();
    let mut by_inode: HashMap<(u64, u64), usize> = HashMap::new();
    // Resolving a path costs a system call per component: each folder is resolved once.
    let mut folders: HashMap<PathBuf, Option<PathBuf>> = HashMap::new();
    let mut found = Vec::new();
    for (position, path) in files.into_iter().enumerate() {
        let link = std::fs::symlink_metadata(&path).map_or(true, |m| m.file_type().is_symlink());
        let canonical = match (link, path.parent(), path.file_name()) {
            (false, Some(dir), Some(name)) => folders
                .entry(dir.to_path_buf())
                .or_insert_with(|| std::fs::canonicalize(dir).ok())
                .as_ref()
                .map(|dir| dir.join(name)),
            _ => std::fs::canonicalize(&path).ok(),
        }
        .unwrap_or_else(|| path.clone());
        let stamp = FileStamp::of(&canonical);
        let inode = stamp.map(|s| s.file).filter(|&id| id != (0, 0));
        let same_as = by_canonical
            .get(&canonical)
            .copied()
            .or_else(|| inode.and_then(|id| by_inode.get(&id).copied()));
        if same_as.is_none() {
            by_canonical.insert(canonical.clone(), position);
            if let Some(id) = inode {
                by_inode.insert(id, position);
            }
        }
        found.push(FoundFile {
            path,
            canonical,
            stamp,
            same_as,
        });
    }
    found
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
    fn search_order_is_exe_deps_installed_explicit_then_environment() {
        let dirs = search_dirs(&[PathBuf::from("/job/plugins")]);
        let origins: Vec<DirOrigin> = dirs.iter().map(|d| d.origin).collect();
        assert_eq!(
            &origins[..4],
            &[
                DirOrigin::Executable,
                DirOrigin::ExecutableDeps,
                DirOrigin::Installed,
                DirOrigin::Explicit
            ]
        );
        assert!(dirs[1].path.ends_with("deps"));
        // <prefix>/bin/robcal → <prefix>/lib/robcal/plugins.
        let prefix = dirs[0].path.parent().unwrap();
        assert_eq!(dirs[2].path, prefix.join("lib/robcal/plugins"));
        assert_eq!(dirs[3].path, PathBuf::from("/job/plugins"));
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
