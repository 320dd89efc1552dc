//! The stable plugin ABI, on `abi_stable` 0.11.
//!
//! Plugin authors use [`crate::export_plugin!`] and never touch these types directly; the host
//! loads a library's [`PluginModuleRef`] and wraps it in a [`PluginLibrary`], which hands out
//! components behind the plain traits of [`crate::component`].
//!
//! The rules (see also `docs/plugins.md`):
//! - One root module per library, [`PluginModule`], a prefix type: a later minor SDK version may
//!   append fields after `create`; the host then sees them as optional on older libraries.
//! - abi_stable checks the library's SDK version (`major.minor` for 0.x, `major` otherwise) and
//!   the layout of every type reachable from the root module when the library is loaded.
//! - Each component kind is a `#[sabi_trait]` object ([`traits`]); data crosses as the FFI-safe
//!   types of [`data`]; errors as [`PluginError`].
//! - Every entry point and every component method runs inside `catch_unwind`: a panic becomes
//!   [`crate::Error::Panic`] naming the component and the method.
//! - Libraries are never unloaded (abi_stable leaks them by design).

mod adapters;
mod data;
mod error;
mod export;
mod kind;
pub mod traits;

use abi_stable::{
    StableAbi,
    library::RootModule,
    sabi_types::VersionStrings,
    std_types::{RResult, RStr},
};

pub use adapters::{Exported, Imported, guard, panic_message};
pub use data::*;
pub use error::{ErrorKind, PluginError};
pub use export::{ComponentEntry, ExportedPlugin, PluginTable};
pub use kind::{Component, FfiComponent, FfiComponentKind, Kind};
pub use traits::*;

use crate::{ComponentKind, Error, Result};

/// What the generated export code needs, so that a plugin crate needs no `abi_stable` import.
#[doc(hidden)]
pub mod __private {
    pub use super::export::root_module_loader;
    pub use abi_stable::library::{CheckTypeLayout, LibHeader, ROOT_MODULE_LOADER_NAME};
}

/// The root module of a plugin library.
#[repr(C)]
#[derive(StableAbi)]
#[sabi(kind(Prefix(prefix_ref = PluginModuleRef)))]
pub struct PluginModule {
    /// The library's manifest.
    pub manifest: extern "C" fn() -> RResult<FfiManifest, PluginError>,
    /// Builds the component `(kind, name)` from its settings (TOML text of its table).
    #[sabi(last_prefix_field)]
    pub create: extern "C" fn(
        kind: FfiComponentKind,
        name: RStr<'_>,
        settings_toml: RStr<'_>,
    ) -> RResult<FfiComponent, PluginError>,
}

impl RootModule for PluginModuleRef {
    abi_stable::declare_root_module_statics! {PluginModuleRef}
    const BASE_NAME: &'static str = "robcal_plugin";
    const NAME: &'static str = "robcal_plugin";
    const VERSION_STRINGS: VersionStrings = VersionStrings::new(crate::SDK_VERSION);
}

/// One component in a manifest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ComponentInfo {
    /// Its kind.
    pub kind: ComponentKind,
    /// Its name (unique per kind across the loaded libraries).
    pub name: String,
    /// One-line description.
    pub description: String,
}

/// What a library says about itself.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Manifest {
    /// Library name.
    pub library: String,
    /// Library version.
    pub version: String,
    /// The robcal-sdk version the library was built against.
    pub sdk_version: String,
    /// The components it provides.
    pub components: Vec<ComponentInfo>,
}

impl From<&FfiManifest> for Manifest {
    fn from(m: &FfiManifest) -> Self {
        Manifest {
            library: m.library.to_string(),
            version: m.version.to_string(),
            sdk_version: m.sdk_version.to_string(),
            components: m
                .components
                .iter()
                .map(|c| ComponentInfo {
                    kind: c.kind.into(),
                    name: c.name.to_string(),
                    description: c.description.to_string(),
                })
                .collect(),
        }
    }
}

/// A plugin library's root module with its manifest: builds components behind the plain traits.
///
/// The same type serves a library loaded with dlopen (the host) and one linked in-process
/// ([`crate::testing`]), so both go through exactly the same ABI calls.
#[derive(Clone)]
pub struct PluginLibrary {
    module: PluginModuleRef,
    manifest: Manifest,
}

impl std::fmt::Debug for PluginLibrary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PluginLibrary")
            .field("manifest", &self.manifest)
            .finish_non_exhaustive()
    }
}

impl PluginLibrary {
    /// Reads the manifest of `module`.
    pub fn new(module: PluginModuleRef) -> Result<Self> {
        let manifest = module.manifest();
        let manifest = Manifest::from(&manifest().into_result().map_err(Error::from)?);
        Ok(PluginLibrary { module, manifest })
    }

    /// The library's manifest.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// Builds component `name` of `kind` from `settings_toml` (the text of its TOML table).
    pub fn create_component(
        &self,
        kind: ComponentKind,
        name: &str,
        settings_toml: &str,
    ) -> Result<Component> {
        let create = self.module.create();
        let component = create(kind.into(), name.into(), settings_toml.into())
            .into_result()
            .map_err(Error::from)?;
        let label = format!(
            "{kind} `{name}` ({} {})",
            self.manifest.library, self.manifest.version
        );
        if component.kind() != kind {
            return Err(Error::Invalid(format!(
                "{label}: asked for a {kind}, the library returned a {}",
                component.kind()
            )));
        }
        Ok(component.into_component(&label))
    }

    /// Builds component `name` of kind `K` (`dyn RobotController`, …) from `settings_toml`.
    pub fn create<K: Kind + ?Sized>(&self, name: &str, settings_toml: &str) -> Result<Box<K>> {
        self.create_component(K::KIND, name, settings_toml)?
            .into_kind()
    }
}

#[cfg(test)]
mod tests;
