//! `scripts/install.sh`: the binary in `DIR/bin`, every first-party plugin in
//! `DIR/lib/robcal/plugins`, found by the installed binary from any working directory.

use std::process::Command;

/// Library names (`robcal_lm`, …) of every workspace plugin crate that builds a cdylib.
fn first_party_plugins() -> Vec<String> {
    let root = robcal_tests::workspace_root();
    let mut names = Vec::new();
    for entry in std::fs::read_dir(root.join("plugins")).unwrap() {
        let manifest = entry.unwrap().path().join("Cargo.toml");
        let Ok(text) = std::fs::read_to_string(&manifest) else {
            continue;
        };
        let value: toml::Value = toml::from_str(&text).unwrap();
        let cdylib = value
            .get("lib")
            .and_then(|l| l.get("crate-type"))
            .and_then(|t| t.as_array())
            .is_some_and(|t| t.iter().any(|k| k.as_str() == Some("cdylib")));
        if cdylib {
            let name = value["package"]["name"].as_str().unwrap();
            names.push(name.replace('-', "_"));
        }
    }
    names.sort();
    names
}

#[test]
fn installed_binary_lists_every_first_party_plugin_from_another_folder() {
    let plugins = first_party_plugins();
    assert!(plugins.len() >= 8, "{plugins:?}");
    // Make sure the binary this build made exists before installing it.
    let _ = robcal_tests::robcal_bin();
    let root = tempfile::tempdir().unwrap();
    let profile = robcal_tests::profile_dir();
    let target_dir = profile.parent().unwrap();
    let mut install = Command::new("bash");
    install
        .arg(robcal_tests::workspace_root().join("scripts/install.sh"))
        .arg("--root")
        .arg(root.path())
        .arg("--no-build")
        .arg("--target-dir")
        .arg(target_dir);
    if profile.file_name().is_some_and(|n| n == "debug") {
        install.arg("--debug");
    }
    let o = install.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let elsewhere = tempfile::tempdir().unwrap();
    let o = Command::new(root.path().join("bin/robcal"))
        .arg("plugins")
        .current_dir(elsewhere.path())
        .env_remove("ROBCAL_PLUGIN_PATH")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let listing = String::from_utf8_lossy(&o.stdout);
    let installed = root.path().join("lib/robcal/plugins");
    for name in &plugins {
        let file = installed.join(format!(
            "{}{name}{}",
            std::env::consts::DLL_PREFIX,
            std::env::consts::DLL_SUFFIX
        ));
        assert!(
            listing.contains(&file.display().to_string()),
            "{} not listed:\n{listing}",
            file.display()
        );
    }
    assert!(!listing.contains("failed"), "{listing}");
}

#[test]
fn without_plugins_the_error_names_the_searched_folders_and_the_variable() {
    let root = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(root.path().join("bin")).unwrap();
    let exe = root.path().join("bin/robcal");
    std::fs::copy(robcal_tests::robcal_bin(), &exe).unwrap();
    let robot = robcal_tests::workspace_root().join("configs/robots/irb2000.toml");
    let robot = robot.to_str().unwrap();
    let o = Command::new(&exe)
        .args(["compensate", "--nominal", robot, "--calibrated", robot])
        .args(["--targets", "t.csv", "--output", "o.csv"])
        .current_dir(root.path())
        .env_remove("ROBCAL_PLUGIN_PATH")
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no plugin library was found in"), "{err}");
    let installed = root.path().join("lib/robcal/plugins");
    assert!(err.contains(&installed.display().to_string()), "{err}");
    assert!(err.contains("ROBCAL_PLUGIN_PATH"), "{err}");
}
