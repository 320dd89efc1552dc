//! Plugin discovery and loading.
//!
//! A plugin is a dynamic library whose file name is the platform's library prefix and suffix
//! around a name starting with `robcal_` (`librobcal_*.so` on Linux). The convention keeps the
//! proc-macro libraries that cargo leaves in `deps/` out of the search.
//!
//! Search order ([`search_dirs`]): the directory of the running executable, its `deps/` folder,
//! the extra directories a caller passes (a job's `plugin_dirs`, `--plugin-dir`), then each
//! entry of `ROBCAL_PLUGIN_PATH` (colon-separated). Each library is loaded as its own module
//! with `lib_header_from_path(path)?.init_root_module()`, never with abi_stable's cached
//! loaders, which return the first module of a type for every later library. Libraries are
//! never unloaded.
//!
//! The same file found twice (a hard link in `deps/` and next to the executable, a symlink, a
//! byte-identical copy) counts once. Two different libraries offering the same (kind, name) are
//! an error naming both paths, raised when that component is requested.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use abi_stable::library::{LibraryError, RootModule, lib_header_from_path};
use robcal_sdk::abi::{Component, ComponentInfo, Manifest, PluginLibrary, PluginModuleRef};
use robcal_sdk::{
    Compensator, ComponentKind, MeasurementDevice, RobotController, RobotModel, SDK_VERSION, Solver,
};
use sha2::{Digest, Sha256};

/// Environment variable with extra plugin directories, separated like `PATH`.
pub const PLUGIN_PATH_ENV: &str = "ROBCAL_PLUGIN_PATH";

/// Everything that can go wrong finding, loading or using a plugin.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PluginError {
    /// A plugin file that was named explicitly does not exist.
    #[error("plugin library {}: no such file", path.display())]
    FileNotFound {
        /// The path given.
        path: PathBuf,
    },
    /// A plugin directory that was named explicitly does not exist or is not a directory.
    #[error("plugin directory {} ({origin}): no such directory", path.display())]
    DirNotFound {
        /// The directory.
        path: PathBuf,
        /// Where it came from (`--plugin-dir`, a job's `plugin_dirs`, …).
        origin: String,
    },
    /// The file is not a dynamic library, or has no robcal root module.
    #[error("{} is not a robcal plugin: {detail}", path.display())]
    NotAPlugin {
        /// The file.
        path: PathBuf,
        /// What the loader found.
        detail: String,
    },
    /// The library was built against an SDK whose version is incompatible with the host's.
    #[error(
        "plugin library {} was built against robcal-sdk {library}, but this robcal uses \
         robcal-sdk {host} (for 0.x versions major.minor must match, otherwise the major \
         version); rebuild the plugin against robcal-sdk {host}", path.display()
    )]
    IncompatibleSdkVersion {
        /// The library.
        path: PathBuf,
        /// The SDK version the library was built against.
        library: String,
        /// The host's SDK version.
        host: String,
    },
    /// The library's ABI types differ from the host's (built against a changed SDK).
    #[error(
        "plugin library {} has an incompatible ABI layout: its robcal-sdk types differ from \
         this robcal's (robcal-sdk {host}); rebuild the plugin against the same SDK. Layout \
         check: {detail}", path.display()
    )]
    IncompatibleLayout {
        /// The library.
        path: PathBuf,
        /// The host's SDK version.
        host: String,
        /// The first lines of abi_stable's layout report.
        detail: String,
    },
    /// Any other load failure (the root module failed to initialise, its manifest failed).
    #[error("plugin library {} failed to load: {detail}", path.display())]
    LoadFailed {
        /// The library.
        path: PathBuf,
        /// What failed.
        detail: String,
    },
    /// No loaded library offers the component.
    #[error(
        "no {kind} named `{name}` in the loaded plugins (available {kind}s: {available}){}",
        if *failed == 0 { String::new() } else {
            format!("; {failed} plugin file(s) failed to load, `robcal plugins` shows why")
        }
    )]
    UnknownComponent {
        /// Requested kind.
        kind: ComponentKind,
        /// Requested name.
        name: String,
        /// The names of that kind that are available, comma-separated, or `none`.
        available: String,
        /// How many plugin files failed to load (one of them may have offered it).
        failed: usize,
    },
    /// More than one library offers the component.
    #[error(
        "{kind} `{name}` is offered by more than one plugin library: {}; remove all but one",
        paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(" and ")
    )]
    DuplicateComponent {
        /// Requested kind.
        kind: ComponentKind,
        /// Requested name.
        name: String,
        /// Every library that offers it.
        paths: Vec<PathBuf>,
    },
    /// The plugin refused to build the component (typically its settings), or returned the
    /// wrong kind.
    #[error("{context}: {kind} `{name}` (plugin {}): {source}", path.display())]
    Component {
        /// Where the request came from (the job or config file, `[device]` table, …).
        context: String,
        /// Requested kind.
        kind: ComponentKind,
        /// Requested name.
        name: String,
        /// The library that was asked.
        path: PathBuf,
        /// The plugin's error.
        source: robcal_sdk::Error,
    },
}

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

/// Loads one plugin library as its own module and reads its manifest.
pub fn load_library(path: &Path) -> Result<PluginLibrary, PluginError> {
    if !path.is_file() {
        return Err(PluginError::FileNotFound {
            path: path.to_path_buf(),
        });
    }
    let module = lib_header_from_path(path)
        .and_then(|header| header.init_root_module::<PluginModuleRef>())
        .map_err(|error| library_error(path, error))?;
    PluginLibrary::new(module).map_err(|error| PluginError::LoadFailed {
        path: path.to_path_buf(),
        detail: format!("its manifest failed: {error}"),
    })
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

/// What became of one plugin file.
#[derive(Debug, Clone)]
pub enum LibraryState {
    /// Loaded; its components are available.
    Loaded(PluginLibrary),
    /// Not loaded, and why.
    Failed(PluginError),
    /// The same library as an earlier file (hard link, symlink or identical copy): skipped.
    SameAs(PathBuf),
}

/// One plugin file the registry has seen.
#[derive(Debug, Clone)]
pub struct LibraryEntry {
    /// The file.
    pub path: PathBuf,
    /// What became of it.
    pub state: LibraryState,
}

impl LibraryEntry {
    /// Its manifest, if it loaded.
    pub fn manifest(&self) -> Option<&Manifest> {
        match &self.state {
            LibraryState::Loaded(library) => Some(library.manifest()),
            _ => None,
        }
    }
}

/// A component offered by more than one library.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Duplicate {
    /// Its kind.
    pub kind: ComponentKind,
    /// Its name.
    pub name: String,
    /// The libraries offering it.
    pub paths: Vec<PathBuf>,
}

/// The loaded plugin libraries and the components they offer, by (kind, name).
#[derive(Debug, Default)]
pub struct PluginRegistry {
    libraries: Vec<LibraryEntry>,
    components: BTreeMap<(ComponentKind, String), Vec<usize>>,
}

/// Identity of a file for deduplication: the same inode is the same file.
fn file_identity(path: &Path) -> Option<(u64, u64)> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = path;
        None
    }
}

/// Whether two files hold the same bytes (sizes first, then SHA-256).
fn same_content(a: &Path, b: &Path) -> bool {
    let size = |p: &Path| std::fs::metadata(p).map(|m| m.len()).ok();
    let hash = |p: &Path| {
        std::fs::read(p)
            .ok()
            .map(|bytes| <[u8; 32]>::from(Sha256::digest(&bytes)))
    };
    size(a).is_some() && size(a) == size(b) && hash(a).is_some() && hash(a) == hash(b)
}

/// Cargo leaves a copy of each plugin in `target/<profile>/` and another in its `deps/`; after a
/// partial rebuild (`cargo test -p …`) the two differ. Of such a pair keep only the newer file,
/// so a stale build artefact is neither loaded nor reported as a second library.
fn newest_build_copies(files: Vec<PathBuf>) -> Vec<PathBuf> {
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

impl PluginRegistry {
    /// Searches [`search_dirs`]`(extra_dirs)` and loads every plugin found.
    ///
    /// Fails only when an explicitly given directory is missing; a library that fails to load
    /// is kept in [`Self::libraries`] with its reason.
    pub fn discover(extra_dirs: &[PathBuf]) -> Result<Self, PluginError> {
        let files = plugin_files(&search_dirs(extra_dirs))?;
        Ok(Self::load(newest_build_copies(files)))
    }

    /// Loads the given plugin files (in order), skipping repeats of the same library.
    pub fn load(files: impl IntoIterator<Item = PathBuf>) -> Self {
        let mut registry = PluginRegistry::default();
        let mut by_canonical: HashMap<PathBuf, usize> = HashMap::new();
        let mut by_inode: HashMap<(u64, u64), usize> = HashMap::new();
        // Distinct files that load as the same (library, version) are compared by content;
        // hashing is left to that rare case because reading every library is slow.
        let mut by_name_version: HashMap<(String, String), Vec<usize>> = HashMap::new();
        for path in files {
            let canonical = std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
            let inode = file_identity(&canonical);
            let same = by_canonical
                .get(&canonical)
                .copied()
                .or_else(|| inode.and_then(|id| by_inode.get(&id).copied()));
            if let Some(first) = same {
                registry.push_same_as(path, first);
                continue;
            }
            let index = registry.libraries.len();
            by_canonical.insert(canonical, index);
            if let Some(id) = inode {
                by_inode.insert(id, index);
            }
            let library = match load_library(&path) {
                Ok(library) => library,
                Err(error) => {
                    // Not a warning: unrelated files fail too; a missing component says so.
                    tracing::debug!("{error}");
                    registry.libraries.push(LibraryEntry {
                        path,
                        state: LibraryState::Failed(error),
                    });
                    continue;
                }
            };
            let key = (
                library.manifest().library.clone(),
                library.manifest().version.clone(),
            );
            let earlier = by_name_version.entry(key).or_default();
            if let Some(first) = earlier
                .iter()
                .copied()
                .find(|&i| same_content(&registry.libraries[i].path, &path))
            {
                registry.push_same_as(path, first);
                continue;
            }
            earlier.push(index);
            for info in &library.manifest().components {
                registry
                    .components
                    .entry((info.kind, info.name.clone()))
                    .or_default()
                    .push(index);
            }
            registry.libraries.push(LibraryEntry {
                path,
                state: LibraryState::Loaded(library),
            });
        }
        registry
    }

    fn push_same_as(&mut self, path: PathBuf, first: usize) {
        let first_path = self.libraries[first].path.clone();
        tracing::debug!(path = %path.display(), same_as = %first_path.display(), "same plugin library found twice");
        self.libraries.push(LibraryEntry {
            path,
            state: LibraryState::SameAs(first_path),
        });
    }

    /// Every plugin file seen, in search order, with what became of it.
    pub fn libraries(&self) -> &[LibraryEntry] {
        &self.libraries
    }

    /// Every available component: its manifest entry and the library offering it.
    pub fn components(&self) -> Vec<(&ComponentInfo, &Path)> {
        self.libraries
            .iter()
            .filter_map(|entry| entry.manifest().map(|m| (m, entry.path.as_path())))
            .flat_map(|(m, path)| m.components.iter().map(move |c| (c, path)))
            .collect()
    }

    /// Components offered by more than one library.
    pub fn duplicates(&self) -> Vec<Duplicate> {
        self.components
            .iter()
            .filter(|(_, libraries)| libraries.len() > 1)
            .map(|((kind, name), libraries)| Duplicate {
                kind: *kind,
                name: name.clone(),
                paths: libraries
                    .iter()
                    .map(|&i| self.libraries[i].path.clone())
                    .collect(),
            })
            .collect()
    }

    /// The library offering `(kind, name)`, and its path.
    pub fn find(
        &self,
        kind: ComponentKind,
        name: &str,
    ) -> Result<(&Path, &PluginLibrary), PluginError> {
        let libraries = self
            .components
            .get(&(kind, name.to_owned()))
            .map(Vec::as_slice)
            .unwrap_or_default();
        match libraries {
            [] => {
                let available: Vec<&str> = self
                    .components
                    .keys()
                    .filter(|(k, _)| *k == kind)
                    .map(|(_, n)| n.as_str())
                    .collect();
                Err(PluginError::UnknownComponent {
                    kind,
                    name: name.to_owned(),
                    available: if available.is_empty() {
                        "none".to_owned()
                    } else {
                        available.join(", ")
                    },
                    failed: self
                        .libraries
                        .iter()
                        .filter(|e| matches!(e.state, LibraryState::Failed(_)))
                        .count(),
                })
            }
            [index] => {
                let entry = &self.libraries[*index];
                match &entry.state {
                    LibraryState::Loaded(library) => Ok((entry.path.as_path(), library)),
                    // Only loaded libraries register components.
                    _ => unreachable!("component registered for a library that did not load"),
                }
            }
            many => Err(PluginError::DuplicateComponent {
                kind,
                name: name.to_owned(),
                paths: many
                    .iter()
                    .map(|&i| self.libraries[i].path.clone())
                    .collect(),
            }),
        }
    }

    /// Builds component `(kind, name)` from the TOML text of its settings table; `context`
    /// (the job or config file and table) prefixes the plugin's error.
    pub fn create(
        &self,
        kind: ComponentKind,
        name: &str,
        settings_toml: &str,
        context: &str,
    ) -> Result<Component, PluginError> {
        let (path, library) = self.find(kind, name)?;
        library
            .create(kind, name, settings_toml)
            .map_err(|source| PluginError::Component {
                context: context.to_owned(),
                kind,
                name: name.to_owned(),
                path: path.to_path_buf(),
                source,
            })
    }

    /// Builds robot model `name` (see [`Self::create`]).
    pub fn create_robot_model(
        &self,
        name: &str,
        settings_toml: &str,
        context: &str,
    ) -> Result<Box<dyn RobotModel>, PluginError> {
        match self.create(ComponentKind::RobotModel, name, settings_toml, context)? {
            Component::RobotModel(c) => Ok(c),
            _ => unreachable!("PluginLibrary::create checks the kind"),
        }
    }

    /// Builds controller `name` (see [`Self::create`]).
    pub fn create_controller(
        &self,
        name: &str,
        settings_toml: &str,
        context: &str,
    ) -> Result<Box<dyn RobotController>, PluginError> {
        match self.create(ComponentKind::RobotController, name, settings_toml, context)? {
            Component::RobotController(c) => Ok(c),
            _ => unreachable!("PluginLibrary::create checks the kind"),
        }
    }

    /// Builds measuring device `name` (see [`Self::create`]).
    pub fn create_device(
        &self,
        name: &str,
        settings_toml: &str,
        context: &str,
    ) -> Result<Box<dyn MeasurementDevice>, PluginError> {
        match self.create(
            ComponentKind::MeasurementDevice,
            name,
            settings_toml,
            context,
        )? {
            Component::MeasurementDevice(c) => Ok(c),
            _ => unreachable!("PluginLibrary::create checks the kind"),
        }
    }

    /// Builds solver `name` (see [`Self::create`]).
    pub fn create_solver(
        &self,
        name: &str,
        settings_toml: &str,
        context: &str,
    ) -> Result<Box<dyn Solver>, PluginError> {
        match self.create(ComponentKind::Solver, name, settings_toml, context)? {
            Component::Solver(c) => Ok(c),
            _ => unreachable!("PluginLibrary::create checks the kind"),
        }
    }

    /// Builds compensator `name` (see [`Self::create`]).
    pub fn create_compensator(
        &self,
        name: &str,
        settings_toml: &str,
        context: &str,
    ) -> Result<Box<dyn Compensator>, PluginError> {
        match self.create(ComponentKind::Compensator, name, settings_toml, context)? {
            Component::Compensator(c) => Ok(c),
            _ => unreachable!("PluginLibrary::create checks the kind"),
        }
    }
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

    #[test]
    fn a_text_file_is_not_a_plugin_and_the_others_still_load() {
        let dir = tempfile::tempdir().unwrap();
        let bogus = dir.path().join("librobcal_bogus.so");
        std::fs::write(&bogus, "not an ELF file").unwrap();
        let registry = PluginRegistry::discover(&[dir.path().to_path_buf()]).unwrap();
        let entry = registry
            .libraries()
            .iter()
            .find(|e| e.path == bogus)
            .expect("the bogus file is listed");
        let LibraryState::Failed(err) = &entry.state else {
            panic!("expected a failure, got {:?}", entry.state)
        };
        assert!(matches!(err, PluginError::NotAPlugin { .. }), "{err:?}");
        assert!(
            err.to_string()
                .contains("librobcal_bogus.so is not a robcal plugin")
        );
    }

    #[test]
    fn a_repeated_path_or_symlink_is_the_same_library() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("librobcal_a.so");
        let b = dir.path().join("librobcal_b.so");
        std::fs::write(&a, "not a library").unwrap();
        std::os::unix::fs::symlink(&a, &b).unwrap();
        let registry = PluginRegistry::load([a.clone(), b.clone(), a.clone()]);
        let states: Vec<_> = registry.libraries().iter().map(|e| &e.state).collect();
        assert!(matches!(states[0], LibraryState::Failed(_)));
        assert!(matches!(states[1], LibraryState::SameAs(p) if *p == a));
        assert!(matches!(states[2], LibraryState::SameAs(p) if *p == a));
    }
}

#[cfg(test)]
mod thread_safety {
    /// The registry is shared by the pipeline's stages; this fails to compile if it stops being
    /// `Send + Sync`.
    #[test]
    fn registry_is_send_and_sync() {
        fn assert_send_sync<T: Send + Sync>() {}
        assert_send_sync::<super::PluginRegistry>();
    }
}
