//! What can go wrong finding, loading or using a plugin.

use std::path::PathBuf;

use robcal_sdk::ComponentKind;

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
    /// wrong kind. The plugin's error is the source, not part of this message, so that a
    /// report of the whole chain names it once.
    #[error("{context}: {kind} `{name}` (plugin {})", path.display())]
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
