//! Support for the end-to-end tests: where the built binary and plugins are.

use std::path::{Path, PathBuf};

/// The `robcal` binary of this build (`target/<profile>/robcal`), next to which the
/// first-party plugins are found. Build it first (`cargo build --workspace`); panics with that
/// advice when it is missing.
pub fn robcal_bin() -> PathBuf {
    // A test executable lives in target/<profile>/deps/.
    let exe = std::env::current_exe().expect("the test executable has a path");
    let profile_dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("test executable inside target/<profile>/deps");
    let bin = profile_dir.join(format!("robcal{}", std::env::consts::EXE_SUFFIX));
    assert!(
        bin.exists(),
        "{} not found: build the binary and plugins first (cargo build --workspace)",
        bin.display()
    );
    bin
}

/// The repository's root folder (for `configs/…`).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ is inside the repository")
        .to_path_buf()
}
