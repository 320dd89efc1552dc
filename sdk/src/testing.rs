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
//!     let mut device = plugin.device("sim-tracker", "offset = [1.0, 0.0, 0.0]").unwrap();
//!     let m = device.measure().unwrap();
//! }
//! ```

use std::marker::PhantomData;

use crate::abi::{Component, ExportedPlugin, Manifest, PluginLibrary};
use crate::{
    Compensator, ComponentKind, Error, MeasurementDevice, Result, RobotController, RobotModel,
    Solver,
};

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

    /// Creates a component of any kind from the TOML text of its settings table.
    pub fn create(
        &self,
        kind: ComponentKind,
        name: &str,
        settings_toml: &str,
    ) -> Result<Component> {
        self.library.create(kind, name, settings_toml)
    }

    /// Creates robot model `name`.
    pub fn robot_model(&self, name: &str, settings_toml: &str) -> Result<Box<dyn RobotModel>> {
        match self.create(ComponentKind::RobotModel, name, settings_toml)? {
            Component::RobotModel(c) => Ok(c),
            other => Err(wrong_kind(ComponentKind::RobotModel, &other)),
        }
    }

    /// Creates controller `name`.
    pub fn controller(&self, name: &str, settings_toml: &str) -> Result<Box<dyn RobotController>> {
        match self.create(ComponentKind::RobotController, name, settings_toml)? {
            Component::RobotController(c) => Ok(c),
            other => Err(wrong_kind(ComponentKind::RobotController, &other)),
        }
    }

    /// Creates measuring device `name`.
    pub fn device(&self, name: &str, settings_toml: &str) -> Result<Box<dyn MeasurementDevice>> {
        match self.create(ComponentKind::MeasurementDevice, name, settings_toml)? {
            Component::MeasurementDevice(c) => Ok(c),
            other => Err(wrong_kind(ComponentKind::MeasurementDevice, &other)),
        }
    }

    /// Creates solver `name`.
    pub fn solver(&self, name: &str, settings_toml: &str) -> Result<Box<dyn Solver>> {
        match self.create(ComponentKind::Solver, name, settings_toml)? {
            Component::Solver(c) => Ok(c),
            other => Err(wrong_kind(ComponentKind::Solver, &other)),
        }
    }

    /// Creates compensator `name`.
    pub fn compensator(&self, name: &str, settings_toml: &str) -> Result<Box<dyn Compensator>> {
        match self.create(ComponentKind::Compensator, name, settings_toml)? {
            Component::Compensator(c) => Ok(c),
            other => Err(wrong_kind(ComponentKind::Compensator, &other)),
        }
    }
}

fn wrong_kind(expected: ComponentKind, got: &Component) -> Error {
    Error::Invalid(format!("expected a {expected}, got a {}", got.kind()))
}
