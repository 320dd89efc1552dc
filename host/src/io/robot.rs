//! Loading a robot model TOML file from disk.

use std::path::Path;

use robcal_sdk::model::RobotModelFile;

/// Reads and parses the robot TOML at `path`. Errors name the path, and for an invalid model
/// also the line and column (`"{path}:{line}:{col}: …"`).
pub fn load_robot(path: &Path) -> anyhow::Result<RobotModelFile> {
    Ok(read_robot(path)?.1)
}

/// [`load_robot`], also returning the file's text (as compensators take it).
pub fn read_robot(path: &Path) -> anyhow::Result<(String, RobotModelFile)> {
    let text = super::limits::read_text(path, "robot model")?;
    let model = RobotModelFile::from_toml(&text, &path.display().to_string())?;
    Ok((text, model))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loads_the_shipped_model_and_names_the_path_in_errors() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let m = load_robot(&root.join("configs/robots/irb2000.toml")).unwrap();
        assert_eq!(m.name(), "ABB IRB2000");
        let missing = root.join("configs/robots/nope.toml");
        let err = format!("{:#}", load_robot(&missing).unwrap_err());
        assert!(err.contains("nope.toml"), "{err}");
    }
}
