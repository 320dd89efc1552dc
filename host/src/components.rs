//! Where a job's components come from: normally the plugin registry, in tests possibly
//! components built in-process. The pipeline only sees this trait.

use robcal_sdk::{
    Compensator, ComponentKind, MeasurementDevice, RobotController, RobotModel, Solver,
};

/// Builds named components from their settings (TOML text). `context` names the file the
/// settings came from, for error messages.
pub trait ComponentSource {
    /// A robot model.
    fn robot_model(
        &self,
        name: &str,
        settings: &str,
        context: &str,
    ) -> anyhow::Result<Box<dyn RobotModel>>;
    /// A controller link.
    fn controller(
        &self,
        name: &str,
        settings: &str,
        context: &str,
    ) -> anyhow::Result<Box<dyn RobotController>>;
    /// A measuring device.
    fn device(
        &self,
        name: &str,
        settings: &str,
        context: &str,
    ) -> anyhow::Result<Box<dyn MeasurementDevice>>;
    /// A solver.
    fn solver(&self, name: &str, settings: &str, context: &str) -> anyhow::Result<Box<dyn Solver>>;
    /// A compensator.
    fn compensator(
        &self,
        name: &str,
        settings: &str,
        context: &str,
    ) -> anyhow::Result<Box<dyn Compensator>>;
    /// Where a component comes from, for reports: library name, library version and the SDK
    /// version it was built against. `None` when unknown (e.g. built in-process).
    fn provenance(&self, _kind: ComponentKind, _name: &str) -> Option<Provenance> {
        None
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

impl ComponentSource for crate::plugins::PluginRegistry {
    fn robot_model(
        &self,
        name: &str,
        settings: &str,
        context: &str,
    ) -> anyhow::Result<Box<dyn RobotModel>> {
        Ok(self.create_robot_model(name, settings, context)?)
    }
    fn controller(
        &self,
        name: &str,
        settings: &str,
        context: &str,
    ) -> anyhow::Result<Box<dyn RobotController>> {
        Ok(self.create_controller(name, settings, context)?)
    }
    fn device(
        &self,
        name: &str,
        settings: &str,
        context: &str,
    ) -> anyhow::Result<Box<dyn MeasurementDevice>> {
        Ok(self.create_device(name, settings, context)?)
    }
    fn solver(&self, name: &str, settings: &str, context: &str) -> anyhow::Result<Box<dyn Solver>> {
        Ok(self.create_solver(name, settings, context)?)
    }
    fn compensator(
        &self,
        name: &str,
        settings: &str,
        context: &str,
    ) -> anyhow::Result<Box<dyn Compensator>> {
        Ok(self.create_compensator(name, settings, context)?)
    }
    fn provenance(&self, kind: ComponentKind, name: &str) -> Option<Provenance> {
        let (_, library) = self.find(kind, name).ok()?;
        let m = library.manifest();
        Some(Provenance {
            library: m.library.clone(),
            version: m.version.clone(),
            sdk_version: m.sdk_version.clone(),
        })
    }
}
