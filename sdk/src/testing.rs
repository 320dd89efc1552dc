//! Test support: exercise a plugin's components in-process, exactly as the host will see them.
//!
//! [`InProcess`] takes the `RobcalPlugin` type that [`crate::export_plugin!`] generates, builds
//! its root module without dlopen, and creates components through the same `extern "C"` entry
//! points, `#[sabi_trait]` objects and adapters the host uses. A component that works here works
//! through a dynamic library, apart from what only dlopen can break (symbols, ABI checks).
//!
//! ```text
//! robcal_sdk::export_plugin! {
//!     device "sim-tracker": "Simulated tracker" => SimTracker::from_settings,
//! }
//!
//! #[test]
//! fn measures_through_the_abi() {
//!     let plugin = robcal_sdk::testing::InProcess::<RobcalPlugin>::new().unwrap();
//!     let mut device = plugin
//!         .create::<dyn MeasurementDevice>("sim-tracker", "offset = [1.0, 0.0, 0.0]")
//!         .unwrap();
//!     let m = device.measure().unwrap();
//! }
//! ```

use std::marker::PhantomData;

use crate::abi::{Component, ExportedPlugin, Kind, Manifest, PluginLibrary};
use crate::{ComponentKind, Result};

/// A plugin library linked into the test binary, reached through its ABI entry points.
#[derive(Debug)]
pub struct InProcess<P> {
    library: PluginLibrary,
    plugin: PhantomData<P>,
}

impl<P: ExportedPlugin> InProcess<P> {
    /// Builds the library's root module and reads its manifest.
    pub fn new() -> Result<Self> {
        Ok(InProcess {
            library: PluginLibrary::new(P::root_module())?,
            plugin: PhantomData,
        })
    }

    /// The manifest, as the host would read it.
    pub fn manifest(&self) -> &Manifest {
        self.library.manifest()
    }

    /// Creates component `name` of kind `K` (`dyn MeasurementDevice`, …) from the TOML text of
    /// its settings table.
    pub fn create<K: Kind + ?Sized>(&self, name: &str, settings_toml: &str) -> Result<Box<K>> {
        self.library.create(name, settings_toml)
    }

    /// Creates a component of any kind, type-erased.
    pub fn create_component(
        &self,
        kind: ComponentKind,
        name: &str,
        settings_toml: &str,
    ) -> Result<Component> {
        self.library.create_component(kind, name, settings_toml)
    }
}
