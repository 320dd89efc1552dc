//! Where a job's components come from: normally the plugin catalog (or registry), in tests possibly
//! components built in-process. The pipeline only sees this trait.

use anyhow::Context;
use robcal_sdk::ComponentKind;
use robcal_sdk::abi::{Component, Kind};

/// Builds named components from their settings (TOML text). `context` names the file the
/// settings came from, for error messages.
pub trait ComponentSource {
    /// Component `name` of `kind`, type-erased; [`create`](#method.create) gives it its type.
    fn create_component(
        &self,
        kind: ComponentKind,
        name: &str,
        settings: &str,
        context: &str,
    ) -> anyhow::Result<Component>;

    /// Where a component comes from, for reports: library name, library version and the SDK
    /// version it was built against. `None` when unknown (e.g. built in-process).
    fn provenance(&self, _kind: ComponentKind, _name: &str) -> Option<Provenance> {
        None
    }
}

impl dyn ComponentSource + '_ {
    /// Component `name` of kind `K`: `create::<dyn RobotController>(name, settings, context)`
    /// gives a `Box<dyn RobotController>`.
    pub fn create<K: Kind + ?Sized>(
        &self,
        name: &str,
        settings: &str,
        context: &str,
    ) -> anyhow::Result<Box<K>> {
        self.create_component(K::KIND, name, settings, context)?
            .into_kind::<K>()
            .with_context(|| format!("{context}: {} `{name}`", K::KIND))
    }
}

/// The plugin library a component comes from.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Provenance {
    /// The library's name.
    pub library: String,
    /// The library's version.
    pub version: String,
    /// The robcal-sdk version it was built against.
    pub sdk_version: String,
}

impl From<&robcal_sdk::abi::Manifest> for Provenance {
    fn from(m: &robcal_sdk::abi::Manifest) -> Self {
        Provenance {
            library: m.library.clone(),
            version: m.version.clone(),
            sdk_version: m.sdk_version.clone(),
        }
    }
}

impl<T: crate::plugins::Libraries> ComponentSource for T {
    fn create_component(
        &self,
        kind: ComponentKind,
        name: &str,
        settings: &str,
        context: &str,
    ) -> anyhow::Result<Component> {
        let (path, library) = self.find(kind, name)?;
        Ok(crate::plugins::create_in(
            path, library, kind, name, settings, context,
        )?)
    }

    fn provenance(&self, kind: ComponentKind, name: &str) -> Option<Provenance> {
        let (_, library) = self.find(kind, name).ok()?;
        Some(library.manifest().into())
    }
}
