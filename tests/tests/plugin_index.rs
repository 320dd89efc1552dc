//! The plugin index and the catalog built on it: a command opens only the library offering the
//! component it asks for; a stale, corrupt, wrong or unwritable index costs a full load, never
//! a wrong answer. Each test keeps its index in its own temporary folder.

use std::path::{Path, PathBuf};
use std::process::Command;

use robcal::components::ComponentSource;
use robcal::plugins::{
    DirOrigin, PLUGIN_INDEX_ENV, PluginCatalog, PluginError, PluginIndex, PluginRegistry,
    SearchDir, plugin_files,
};
use robcal_sdk::ComponentKind;
use robcal_tests::{assert_success, fixture_library, fixture_plugin_dir, plugin_dir, robcal_bin};

fn explicit(dirs: &[&Path]) -> Vec<SearchDir> {
    dirs.iter()
        .map(|d| SearchDir {
            path: d.to_path_buf(),
            origin: DirOrigin::Explicit,
        })
        .collect()
}

fn catalog(dirs: &[&Path], index: &Path) -> PluginCatalog {
    PluginCatalog::with_index(explicit(dirs), PluginIndex::read(Some(index.to_path_buf())))
        .expect("the folders exist")
}

/// A folder holding a copy of the vendor example and of the second fixture device, so that a
/// test can change one.
fn copied_plugins() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let vendor = dir.path().join("librobcal_vendor_tracker.so");
    let second = dir.path().join("librobcal_fixture_second.so");
    std::fs::copy(fixture_library("robcal_vendor_tracker"), &vendor).unwrap();
    std::fs::copy(fixture_library("robcal_fixture_second"), &second).unwrap();
    (dir, vendor, second)
}

fn names(paths: Vec<&Path>) -> Vec<String> {
    paths
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect()
}

#[test]
fn with_a_current_index_only_the_library_offering_the_component_is_opened() {
    let state = tempfile::tempdir().unwrap();
    let index = state.path().join("index.json");
    let (plugins, fixtures) = (plugin_dir(), fixture_plugin_dir());
    let dirs = [plugins.as_path(), fixtures];
    // No index yet: every library is loaded, and the index written.
    let first = catalog(&dirs, &index);
    assert!(first.opened().len() >= 9, "{:?}", first.opened());
    assert!(index.is_file());

    let second = catalog(&dirs, &index);
    assert!(second.opened().is_empty(), "{:?}", second.opened());
    let (path, library) = second.find(ComponentKind::Solver, "lm").unwrap();
    assert_eq!(library.manifest().library, "lm");
    assert_eq!(path, plugins.join("librobcal_lm.so"));
    assert_eq!(names(second.opened()), ["librobcal_lm.so"]);
    // A component of another library opens that one too, and it works.
    let source: &dyn ComponentSource = &second;
    let mut device = source
        .create::<dyn robcal_sdk::MeasurementDevice>(
            "sim-tracker",
            "position = [950.0, 0.0, 1585.0]",
            "test",
        )
        .unwrap();
    assert!(device.measure().is_ok());
    assert_eq!(
        names(second.opened()),
        ["librobcal_lm.so", "librobcal_vendor_tracker.so"]
    );
}

#[test]
fn a_missing_or_twice_offered_component_is_the_registrys_error() {
    let state = tempfile::tempdir().unwrap();
    let index = state.path().join("index.json");
    let dirs = [fixture_plugin_dir()];
    let registry = PluginRegistry::load(plugin_files(&explicit(&dirs)).unwrap());
    drop(catalog(&dirs, &index));
    for (kind, name) in [
        (ComponentKind::MeasurementDevice, "shared-name"),
        (ComponentKind::MeasurementDevice, "no-such-device"),
        (ComponentKind::Solver, "skewed-layout"),
    ] {
        let lazy = catalog(&dirs, &index);
        let got = lazy.find(kind, name).map(|_| ()).unwrap_err();
        let expected = registry.find(kind, name).map(|_| ()).unwrap_err();
        assert_eq!(
            std::mem::discriminant(&got),
            std::mem::discriminant(&expected),
            "{got} / {expected}"
        );
        if let PluginError::DuplicateComponent { paths, .. } = &got {
            let mut paths = paths.clone();
            paths.sort();
            assert_eq!(
                paths,
                [
                    fixture_library("robcal_fixture_panicking"),
                    fixture_library("robcal_fixture_second")
                ]
            );
        }
        assert_eq!(got.to_string(), expected.to_string());
    }
}

#[test]
fn a_changed_library_makes_every_library_load_and_the_index_current_again() {
    let state = tempfile::tempdir().unwrap();
    let index = state.path().join("index.json");
    let (plugins, vendor, _) = copied_plugins();
    let dirs = [plugins.path()];
    drop(catalog(&dirs, &index));
    assert!(catalog(&dirs, &index).opened().is_empty());

    // Rebuilt in place: same size, a new modification time.
    let file = std::fs::File::options().write(true).open(&vendor).unwrap();
    file.set_modified(std::time::SystemTime::now() + std::time::Duration::from_secs(60))
        .unwrap();
    let stale = catalog(&dirs, &index);
    assert_eq!(
        names(stale.opened()),
        ["librobcal_fixture_second.so", "librobcal_vendor_tracker.so"]
    );
    // Written anew: the next catalog opens nothing until asked.
    let current = catalog(&dirs, &index);
    assert!(current.opened().is_empty(), "{:?}", current.opened());
    current
        .find(ComponentKind::MeasurementDevice, "second-tracker")
        .unwrap();
    assert_eq!(names(current.opened()), ["librobcal_fixture_second.so"]);
}

#[test]
fn a_library_added_to_a_folder_is_found() {
    let state = tempfile::tempdir().unwrap();
    let index = state.path().join("index.json");
    let (plugins, _, _) = copied_plugins();
    let dirs = [plugins.path()];
    drop(catalog(&dirs, &index));
    assert!(catalog(&dirs, &index).opened().is_empty());
    std::fs::copy(
        fixture_library("robcal_fixture_panicking"),
        plugins.path().join("librobcal_fixture_panicking.so"),
    )
    .unwrap();
    let grown = catalog(&dirs, &index);
    assert_eq!(grown.opened().len(), 3, "{:?}", grown.opened());
    grown
        .find(ComponentKind::MeasurementDevice, "panicking")
        .unwrap();
}

#[test]
fn a_corrupt_index_is_written_anew() {
    let state = tempfile::tempdir().unwrap();
    let index = state.path().join("index.json");
    std::fs::write(&index, "{\"format\": 1, \"libraries\": [{\"path\": 3").unwrap();
    let (plugins, _, _) = copied_plugins();
    let dirs = [plugins.path()];
    assert_eq!(catalog(&dirs, &index).opened().len(), 2);
    let text = std::fs::read_to_string(&index).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).expect("valid JSON now");
    assert_eq!(json["libraries"].as_array().unwrap().len(), 2, "{text}");
    assert!(catalog(&dirs, &index).opened().is_empty());
}

#[test]
fn an_index_wrong_about_a_library_is_caught_when_the_library_is_opened() {
    let state = tempfile::tempdir().unwrap();
    let index = state.path().join("index.json");
    let (plugins, _, _) = copied_plugins();
    let dirs = [plugins.path()];
    drop(catalog(&dirs, &index));
    // The vendor library's entry, its stamp current, now claims a device it does not have.
    let text = std::fs::read_to_string(&index).unwrap();
    assert_eq!(text.matches("\"sim-tracker\"").count(), 1, "{text}");
    std::fs::write(&index, text.replace("\"sim-tracker\"", "\"phantom\"")).unwrap();
    let lied_to = catalog(&dirs, &index);
    assert!(lied_to.opened().is_empty());
    let err = lied_to
        .find(ComponentKind::MeasurementDevice, "phantom")
        .map(|_| ())
        .unwrap_err();
    assert!(
        matches!(&err, PluginError::UnknownComponent { available, .. }
            if available.contains("sim-tracker")),
        "{err}"
    );
    // What the libraries really offer is found, and the index corrected.
    lied_to
        .find(ComponentKind::MeasurementDevice, "sim-tracker")
        .unwrap();
    let text = std::fs::read_to_string(&index).unwrap();
    assert!(
        text.contains("\"sim-tracker\"") && !text.contains("phantom"),
        "{text}"
    );
}

fn robcal_with_index(index: &Path, args: &[&str]) -> std::process::Output {
    Command::new(robcal_bin())
        .args(args)
        .env(PLUGIN_INDEX_ENV, index)
        .env_remove("RUST_LOG")
        .current_dir(robcal_tests::workspace_root())
        .output()
        .expect("robcal runs")
}

/// `robcal plugins` with the index at `index`: its standard output.
fn plugins_listing(index: &Path) -> String {
    let out = robcal_with_index(index, &["plugins"]);
    assert_success(&out);
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// `robcal -vv identify` on 40 IRB2000 points, with the index at `index`.
fn identify(index: &Path) -> std::process::Output {
    let root = robcal_tests::workspace_root();
    let (robot, data) = (
        root.join("configs/robots/irb2000.toml"),
        root.join("tests/bad-inputs/data/irb2000-measurements.csv"),
    );
    let out = robcal_with_index(
        index,
        &[
            "-vv",
            "identify",
            "--robot",
            robot.to_str().unwrap(),
            "--data",
            data.to_str().unwrap(),
        ],
    );
    assert_success(&out);
    out
}

/// The plugin libraries a `-vv` run says it loaded.
fn loaded(stderr: &[u8]) -> Vec<String> {
    String::from_utf8_lossy(stderr)
        .lines()
        .filter(|l| l.contains("plugin library loaded"))
        .filter_map(|l| {
            l.split("library=")
                .nth(1)
                .and_then(|p| Path::new(p.trim()).file_name())
                .map(|n| n.to_string_lossy().into_owned())
        })
        .collect()
}

#[test]
fn robcal_plugins_writes_the_index_and_identify_then_loads_only_the_solver() {
    let state = tempfile::tempdir().unwrap();
    let index = state.path().join("index.json");
    let text = plugins_listing(&index);
    assert!(
        text.contains(&format!("Plugin index written: {}", index.display())),
        "{text}"
    );
    let out = identify(&index);
    assert_eq!(loaded(&out.stderr), ["librobcal_lm.so"]);
    // Without an index every library is loaded, and the result is the same.
    let full = identify(Path::new(""));
    assert!(
        loaded(&full.stderr).len() >= 9,
        "{:?}",
        loaded(&full.stderr)
    );
    assert_eq!(out.stdout, full.stdout);
}

#[test]
fn an_unwritable_index_is_reported_and_every_command_still_works() {
    let state = tempfile::tempdir().unwrap();
    let blocker = state.path().join("a-file");
    std::fs::write(&blocker, "").unwrap();
    let index = blocker.join("index.json");
    let text = plugins_listing(&index);
    assert!(
        text.contains(&format!("Plugin index {} not written:", index.display())),
        "{text}"
    );
    let out = identify(&index);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("plugin index {} not written", index.display())),
        "{err}"
    );
    assert!(loaded(&out.stderr).len() >= 9, "{err}");
}
