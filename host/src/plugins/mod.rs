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
//! never unloaded. Before a file is opened its ELF headers are checked against its size
//! ([`elf`]), so a truncated or corrupt copy is listed as broken instead of crashing the host.
//!
//! The same file found twice (a hard link in `deps/` and next to the executable, a symlink, a
//! byte-identical copy) counts once. Two different libraries offering the same (kind, name) are
//! an error naming both paths, raised when that component is requested.
//!
//! [`PluginRegistry`] loads and checks every library found (`robcal plugins`);
//! [`PluginCatalog`] opens only the library offering a requested component, from the
//! [`PluginIndex`] of what each library offers (every other command).

mod catalog;
#[cfg(target_os = "linux")]
mod elf;
mod error;
mod index;
mod load;
mod registry;
mod search;
mod stamp;

pub use catalog::PluginCatalog;
pub use error::PluginError;
pub use index::{Outcome, PLUGIN_INDEX_ENV, PluginIndex};
pub use load::load_library;
pub use registry::{Duplicate, LibraryEntry, LibraryState, PluginRegistry, create_in};
pub use search::{DirOrigin, SearchDir, is_plugin_file_name, plugin_files, search_dirs};
pub use stamp::FileStamp;

/// The plugin libraries a component is looked up in: every library loaded
/// ([`PluginRegistry`]) or the one offering it ([`PluginCatalog`]).
pub trait Libraries: Send + Sync {
    /// The library offering `(kind, name)`, and its path.
    fn find(
        &self,
        kind: robcal_sdk::ComponentKind,
        name: &str,
    ) -> Result<(&std::path::Path, &robcal_sdk::abi::PluginLibrary), PluginError>;
}

impl Libraries for PluginRegistry {
    fn find(
        &self,
        kind: robcal_sdk::ComponentKind,
        name: &str,
    ) -> Result<(&std::path::Path, &robcal_sdk::abi::PluginLibrary), PluginError> {
        PluginRegistry::find(self, kind, name)
    }
}

impl Libraries for PluginCatalog {
    fn find(
        &self,
        kind: robcal_sdk::ComponentKind,
        name: &str,
    ) -> Result<(&std::path::Path, &robcal_sdk::abi::PluginLibrary), PluginError> {
        PluginCatalog::find(self, kind, name)
    }
}

/// Environment variable with extra plugin directories, separated like `PATH`.
pub const PLUGIN_PATH_ENV: &str = "ROBCAL_PLUGIN_PATH";
