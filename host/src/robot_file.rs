//! Loading a robot model TOML from a path.

use std::path::Path;

use anyhow::Context;
use robcal_sdk::model::RobotModelFile;

/// Reads and parses a robot model file; errors name the path, line and column.
pub fn load_robot(path: &Path) -> anyhow::Result<RobotModelFile> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read robot model {}", path.display()))?;
    RobotModelFile::from_toml(&text, &path.display().to_string()).map_err(|e| anyhow::anyhow!("{e}"))
}
