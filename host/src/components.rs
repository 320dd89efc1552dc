//! Where a job's components come from: normally the plugin registry, in tests possibly
//! components built in-process. The pipeline only sees this trait.

use robcal_sdk::{Compensator, MeasurementDevice, RobotController, RobotModel, Solver};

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
}
