//! Helpers for the host's unit tests.

use std::path::{Path, PathBuf};

/// A scratch directory for one test, removed when dropped.
pub(crate) struct Scratch(pub PathBuf);

impl Scratch {
    /// A new empty directory named after `tag` and the process.
    pub fn new(tag: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!("robcal-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }

    /// Writes `text` to `name` in the directory and returns its path.
    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let path = self.0.join(name);
        std::fs::write(&path, text).unwrap();
        path
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The shipped IRB2000 model (Table 1).
pub(crate) fn irb2000_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/robots/irb2000.toml")
}
