//! Support for the end-to-end tests: where the built binary and plugins are.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The `robcal` binary of this build, staged with exactly one copy of each first-party plugin.
///
/// Build it first (`cargo build --workspace`); panics with that advice when it is missing.
///
/// Why staged: the binary searches its own folder and its `deps/`. `cargo test` on the plugin
/// crates rebuilds `target/<profile>/deps/librobcal_*.so` with the test feature set (their
/// dev-dependencies unify features) but leaves the copies next to the binary alone, and two
/// different libraries offering one component are refused. The tests therefore run a hard
/// link of the binary in `target/<profile>/e2e/<test>/` with links to the `deps/` plugins only
/// (the latest build of the current sources).
pub fn robcal_bin() -> PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(stage_binary).clone()
}

fn stage_binary() -> PathBuf {
    // A test executable lives in target/<profile>/deps/.
    let exe = std::env::current_exe().expect("the test executable has a path");
    let deps = exe
        .parent()
        .expect("test executable inside target/<profile>/deps");
    let profile_dir = deps
        .parent()
        .expect("test executable inside target/<profile>/deps");
    let name = format!("robcal{}", std::env::consts::EXE_SUFFIX);
    let bin = profile_dir.join(&name);
    assert!(
        bin.exists(),
        "{} not found: build the binary and plugins first (cargo build --workspace)",
        bin.display()
    );
    let test_name = exe.file_stem().unwrap_or_default().to_string_lossy();
    let stage = profile_dir.join("e2e").join(test_name.as_ref());
    let _ = std::fs::remove_dir_all(&stage);
    std::fs::create_dir_all(stage.join("deps")).expect("cannot create the e2e stage folder");
    link_or_copy(&bin, &stage.join(&name));
    let prefix = format!("{}robcal_", std::env::consts::DLL_PREFIX);
    for entry in std::fs::read_dir(deps).expect("cannot list target/<profile>/deps") {
        let path = entry.expect("cannot list target/<profile>/deps").path();
        let file = path.file_name().unwrap_or_default().to_string_lossy();
        if file.starts_with(&prefix) && file.ends_with(std::env::consts::DLL_SUFFIX) {
            link_or_copy(&path, &stage.join("deps").join(file.as_ref()));
        }
    }
    stage.join(name)
}

fn link_or_copy(from: &Path, to: &Path) {
    if std::fs::hard_link(from, to).is_err() {
        std::fs::copy(from, to)
            .unwrap_or_else(|e| panic!("cannot stage {} as {}: {e}", from.display(), to.display()));
    }
}

/// The repository's root folder (for `configs/…`).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ is inside the repository")
        .to_path_buf()
}
