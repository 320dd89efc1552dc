//! Robot model served from any robot TOML file.
//!
//! Settings (the plugin's TOML table): `path = "configs/robots/puma560.toml"`, relative to the
//! working directory of the host. The file is read and checked once, when the component is
//! created, so a wrong model is reported with its file, line and column before a job starts.

use robcal_sdk::model::RobotModelFile;
use robcal_sdk::{Error, Result, RobotModel};
use serde::Deserialize;

/// The plugin's settings table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Settings {
    /// Path of the robot TOML file.
    path: String,
}

/// A robot model read from a robot TOML file.
#[derive(Debug, Clone)]
pub struct TomlRobotModel {
    path: String,
    text: String,
    model: RobotModelFile,
}

impl TomlRobotModel {
    /// Builds the model from the plugin's settings, TOML text with `path = "..."`.
    /// Unreadable settings or file, or an invalid model, give [`Error::Config`] naming the
    /// file (and line and column for the model).
    pub fn from_settings(settings_toml: &str) -> Result<Self> {
        let settings: Settings = toml::from_str(settings_toml).map_err(|e| {
            Error::Config(format!(
                "robot-toml settings: {} (expected `path = \"<robot>.toml\"`)",
                e.message().trim_end()
            ))
        })?;
        Self::from_path(&settings.path)
    }

    /// Reads and checks the robot TOML at `path`.
    pub fn from_path(path: &str) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::Config(format!("cannot read robot model {path}: {e}")))?;
        let model = RobotModelFile::from_toml(&text, path)?;
        Ok(TomlRobotModel {
            path: path.to_owned(),
            text,
            model,
        })
    }

    /// The file the model was read from.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// The parsed model.
    pub fn model(&self) -> &RobotModelFile {
        &self.model
    }
}

impl RobotModel for TomlRobotModel {
    fn description(&self) -> Result<String> {
        Ok(self.text.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped(name: &str) -> String {
        format!("{}/../../configs/robots/{name}", env!("CARGO_MANIFEST_DIR"))
    }

    #[test]
    fn serves_a_shipped_model() {
        let settings = format!("path = {:?}", shipped("puma560.toml"));
        let m = TomlRobotModel::from_settings(&settings).unwrap();
        assert_eq!(m.model().name(), "PUMA 560");
        let text = m.description().unwrap();
        let again = RobotModelFile::from_toml(&text, "again").unwrap();
        assert_eq!(again.chain(), m.model().chain());
    }

    #[test]
    fn rejects_bad_settings_missing_files_and_bad_models() {
        let e = TomlRobotModel::from_settings("file = \"x.toml\"").unwrap_err();
        assert!(
            matches!(&e, Error::Config(m) if m.contains("unknown field `file`")),
            "{e}"
        );
        let e = TomlRobotModel::from_settings("path = \"/nonexistent/robot.toml\"").unwrap_err();
        assert!(e.to_string().contains("/nonexistent/robot.toml"), "{e}");

        let dir = std::env::temp_dir().join(format!("robcal-robot-toml-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bad = dir.join("bad.toml");
        std::fs::write(
            &bad,
            "name = \"x\"\n[[links]]\nname = \"1\"\nconvention = \"hx\"\n",
        )
        .unwrap();
        let e = TomlRobotModel::from_path(bad.to_str().unwrap()).unwrap_err();
        let shown = e.to_string();
        std::fs::remove_dir_all(&dir).ok();
        assert!(
            shown.contains("bad.toml:4:14: unknown convention `hx`"),
            "{shown}"
        );
    }
}
