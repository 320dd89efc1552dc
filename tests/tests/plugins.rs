//! Plugin loading end to end: real cdylibs (the fixtures and the vendor example) opened with
//! dlopen by the host library and by the `robcal` binary.

use std::path::{Path, PathBuf};
use std::process::Command;

use robcal::plugins::{LibraryState, PluginError, PluginRegistry, load_library};
use robcal_sdk::{Error, MeasurementDevice};
use robcal_tests::{fixture_library, fixture_plugin_dir, robcal_bin};

fn registry() -> PluginRegistry {
    PluginRegistry::discover(&[fixture_plugin_dir().to_path_buf()]).unwrap()
}

fn state_of<'a>(registry: &'a PluginRegistry, path: &Path) -> &'a LibraryState {
    &registry
        .libraries()
        .iter()
        .find(|e| e.path == path)
        .unwrap_or_else(|| panic!("{} was not found by discovery", path.display()))
        .state
}

fn expect_err<T>(result: std::result::Result<T, PluginError>) -> PluginError {
    match result {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

#[test]
fn two_libraries_with_devices_give_two_distinct_components() {
    let registry = registry();
    let mut vendor = registry
        .create::<dyn MeasurementDevice>(
            "sim-tracker",
            "position = [950.0, 0.0, 1585.0]\noffset = [0.5, -0.25, 0.0]",
            "test job",
        )
        .unwrap();
    let mut second = registry
        .create::<dyn MeasurementDevice>("second-tracker", "", "test job")
        .unwrap();
    let a = vendor.measure().unwrap();
    let b = second.measure().unwrap();
    assert_eq!(a.position, [950.5, -0.25, 1585.0].into());
    assert_eq!(a.uncertainty, 0.015);
    assert_eq!(b.position, [-1.0, -2.0, -3.0].into());
    assert_eq!(b.uncertainty, 0.5);
    // Each library reports its own manifest (the cached loader would return the first one).
    let (vendor_path, vendor_lib) = registry
        .find(robcal_sdk::ComponentKind::MeasurementDevice, "sim-tracker")
        .unwrap();
    let (second_path, second_lib) = registry
        .find(
            robcal_sdk::ComponentKind::MeasurementDevice,
            "second-tracker",
        )
        .unwrap();
    assert_ne!(vendor_path, second_path);
    assert_eq!(vendor_lib.manifest().library, "vendor-tracker");
    assert_eq!(vendor_lib.manifest().version, "0.3.1");
    assert_eq!(second_lib.manifest().library, "robcal-fixture-second");
}

#[test]
fn the_same_component_name_in_two_libraries_is_an_error_naming_both() {
    let registry = registry();
    let err = expect_err(registry.create::<dyn MeasurementDevice>("shared-name", "", "test job"));
    let PluginError::DuplicateComponent { paths, .. } = &err else {
        panic!("expected a duplicate error, got {err:?}")
    };
    let mut paths = paths.clone();
    paths.sort();
    assert_eq!(
        paths,
        vec![
            fixture_library("robcal_fixture_panicking"),
            fixture_library("robcal_fixture_second")
        ]
    );
    let message = err.to_string();
    assert!(
        message.contains("device `shared-name` is offered by more than one"),
        "{message}"
    );
    assert!(message.contains("librobcal_fixture_panicking"), "{message}");
    assert!(message.contains("librobcal_fixture_second"), "{message}");
    assert_eq!(registry.duplicates().len(), 1);
}

#[test]
fn a_panicking_plugin_method_is_an_error_and_the_host_keeps_running() {
    let registry = registry();
    let mut device = registry
        .create::<dyn MeasurementDevice>("panicking", "", "test job")
        .unwrap();
    let err = device.measure().unwrap_err();
    let Error::Panic(message) = &err else {
        panic!("expected Error::Panic, got {err:?}")
    };
    assert!(message.contains("device `panicking`"), "{message}");
    assert!(message.contains("panicking-fixture"), "{message}");
    assert!(message.contains("`measure`"), "{message}");
    assert!(
        message.contains("the fixture's measure panics on purpose"),
        "{message}"
    );
    // Still alive: the same library and another one keep working.
    assert!(matches!(device.measure(), Err(Error::Panic(_))));
    let mut picky = registry
        .create::<dyn MeasurementDevice>("picky", "port = \"/dev/ttyUSB0\"", "test job")
        .unwrap();
    assert_eq!(picky.measure().unwrap().uncertainty, 1.0);
    let mut second = registry
        .create::<dyn MeasurementDevice>("second-tracker", "", "test job")
        .unwrap();
    assert!(second.measure().is_ok());
}

/// An error and its sources, as the CLI prints them (`{:#}` of anyhow): joined with `: `.
fn chain(err: &dyn std::error::Error) -> String {
    let mut message = err.to_string();
    let mut source = err.source();
    while let Some(s) = source {
        message.push_str(&format!(": {s}"));
        source = s.source();
    }
    message
}

#[test]
fn rejected_settings_reach_the_user_prefixed_with_the_job_file() {
    let registry = registry();
    let err = expect_err(registry.create::<dyn MeasurementDevice>(
        "picky",
        "baud = 9600",
        "jobs/cell.toml [device]",
    ));
    let message = chain(&err);
    // The plugin's message is the error's source, so the whole chain names it once.
    assert_eq!(message.matches("`port` is missing").count(), 1, "{message}");
    assert!(
        message.starts_with("jobs/cell.toml [device]: device `picky` (plugin "),
        "{message}"
    );
    assert!(
        message.ends_with(
            "invalid configuration: `port` is missing: expected a serial port path such as \
             port = \"/dev/ttyUSB0\""
        ),
        "{message}"
    );
    let PluginError::Component { source, .. } = err else {
        panic!("expected a component error")
    };
    assert!(matches!(source, Error::Config(_)));
}

#[test]
fn a_plugin_built_against_a_changed_sdk_layout_is_refused() {
    let registry = registry();
    let path = fixture_library("robcal_fixture_skew_layout");
    let LibraryState::Failed(err) = state_of(&registry, &path) else {
        panic!("the skewed library must not load")
    };
    assert!(
        matches!(err, PluginError::IncompatibleLayout { .. }),
        "{err:?}"
    );
    let message = err.to_string();
    assert!(message.contains(&path.display().to_string()), "{message}");
    assert!(message.contains("incompatible ABI layout"), "{message}");
    assert!(message.contains("FfiPose: too many fields"), "{message}");
    // Its component is not offered, and the error points at the failures.
    let err = expect_err(registry.create::<dyn MeasurementDevice>("skewed-layout", "", "test job"));
    assert!(
        matches!(err, PluginError::UnknownComponent { failed, .. } if failed >= 2),
        "{err:?}"
    );
    let message = err.to_string();
    assert!(
        message.starts_with(
            "no device named `skewed-layout` in the loaded plugins (available devices: "
        ),
        "{message}"
    );
    assert!(message.contains("sim-tracker"), "{message}");
    assert!(
        message.contains("failed to load, `robcal plugins` shows why"),
        "{message}"
    );
}

#[test]
fn a_plugin_built_against_another_sdk_version_is_refused() {
    let path = fixture_library("robcal_fixture_skew_version");
    let err = expect_err(load_library(&path));
    assert_eq!(
        err,
        PluginError::IncompatibleSdkVersion {
            path: path.clone(),
            library: "999.0.0".into(),
            host: robcal_sdk::SDK_VERSION.into(),
        }
    );
    let message = err.to_string();
    assert!(message.contains(&path.display().to_string()), "{message}");
    assert!(
        message.contains("built against robcal-sdk 999.0.0"),
        "{message}"
    );
}

#[test]
fn missing_files_and_non_plugins_are_named() {
    let missing = PathBuf::from("/nonexistent/librobcal_gone.so");
    assert_eq!(
        expect_err(load_library(&missing)).to_string(),
        "plugin library /nonexistent/librobcal_gone.so: no such file"
    );

    // A real shared library that is not a plugin: one of the proc-macro libraries cargo built.
    let deps = fixture_plugin_dir().join("deps");
    let proc_macro = std::fs::read_dir(&deps)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("libserde_derive-") && n.ends_with(".so"))
        })
        .expect("serde_derive was built for the fixtures");
    let dir = tempfile::tempdir().unwrap();
    let fake = dir.path().join("librobcal_not_a_plugin.so");
    std::fs::copy(&proc_macro, &fake).unwrap();
    let err = expect_err(load_library(&fake));
    assert!(matches!(err, PluginError::NotAPlugin { .. }), "{err:?}");
    assert!(err.to_string().contains(
        "librobcal_not_a_plugin.so is not a robcal plugin: it has no robcal root module"
    ));

    let text = dir.path().join("librobcal_text.so");
    std::fs::write(&text, "hello").unwrap();
    let err = expect_err(load_library(&text));
    assert!(
        err.to_string()
            .contains("librobcal_text.so is not a robcal plugin: not a loadable dynamic library"),
        "{err}"
    );
}

#[test]
fn the_same_library_found_twice_is_not_a_duplicate() {
    let vendor = fixture_library("robcal_vendor_tracker");
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("librobcal_vendor_link.so");
    std::os::unix::fs::symlink(&vendor, &link).unwrap();
    let copy = dir.path().join("librobcal_vendor_copy.so");
    std::fs::copy(&vendor, &copy).unwrap();
    // cargo hard-links the library into deps/ as well.
    let hard_link = fixture_plugin_dir()
        .join("deps")
        .join("librobcal_vendor_tracker.so");
    let registry = PluginRegistry::load([
        vendor.clone(),
        hard_link.clone(),
        link.clone(),
        copy.clone(),
    ]);
    for path in [&hard_link, &link, &copy] {
        assert!(
            matches!(state_of(&registry, path), LibraryState::SameAs(first) if *first == vendor),
            "{}: {:?}",
            path.display(),
            state_of(&registry, path)
        );
    }
    assert!(registry.duplicates().is_empty());
    assert!(
        registry
            .create::<dyn MeasurementDevice>("sim-tracker", "position = [0.0, 0.0, 0.0]", "t")
            .is_ok()
    );
}

#[test]
fn robcal_plugins_lists_versions_components_failures_and_conflicts() {
    let dir = fixture_plugin_dir();
    let out = Command::new(robcal_bin())
        .env("ROBCAL_PLUGIN_PATH", dir)
        .arg("plugins")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let vendor = fixture_library("robcal_vendor_tracker");
    assert!(
        text.contains(&format!("{} (ROBCAL_PLUGIN_PATH)", dir.display())),
        "{text}"
    );
    assert!(text.contains(&format!(
        "{}\n  library vendor-tracker 0.3.1, built against robcal-sdk {}\n  device       sim-tracker",
        vendor.display(),
        robcal_sdk::SDK_VERSION
    )), "{text}");
    assert!(text.contains("device       second-tracker"), "{text}");
    assert!(text.contains("FAILED: plugin library"), "{text}");
    assert!(
        text.contains("was built against robcal-sdk 999.0.0"),
        "{text}"
    );
    assert!(text.contains("incompatible ABI layout"), "{text}");
    assert!(text.contains("device `shared-name`:"), "{text}");
}

/// A folder holding truncated copies of a real plugin (the first 4 KiB, and all but the last
/// byte) under the real name: `robcal plugins` lists them as broken and exits 0, and a command
/// that needs the real plugin still works.
#[test]
fn truncated_copies_of_a_plugin_are_listed_as_broken_and_shadow_nothing() {
    let real = robcal_tests::plugin_dir().join("librobcal_lm.so");
    let bytes = std::fs::read(&real).expect("the lm plugin is built");
    let (short, almost) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    std::fs::write(short.path().join("librobcal_lm.so"), &bytes[..4096]).unwrap();
    std::fs::write(
        almost.path().join("librobcal_lm.so"),
        &bytes[..bytes.len() - 1],
    )
    .unwrap();
    let dirs = [short.path(), almost.path()];
    let with_dirs = |args: &[&str]| {
        let mut cmd = Command::new(robcal_bin());
        cmd.args(args);
        for d in dirs {
            cmd.arg("--plugin-dir").arg(d);
        }
        cmd.output().unwrap()
    };
    let out = with_dirs(&["plugins"]);
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{text}");
    for d in dirs {
        assert!(
            text.contains(&d.join("librobcal_lm.so").display().to_string()),
            "{text}"
        );
    }
    assert!(text.contains("truncated or corrupt"), "{text}");

    let data =
        robcal_tests::workspace_root().join("tests/bad-inputs/data/irb2000-measurements.csv");
    let robot = robcal_tests::workspace_root().join("configs/robots/irb2000.toml");
    let out = with_dirs(&[
        "identify",
        "--robot",
        &robot.display().to_string(),
        "--data",
        &data.display().to_string(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
