//! The `robcal` binary's command line.

use std::process::Command;

fn robcal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_robcal"))
}

#[test]
fn help_lists_the_plugins_subcommand() {
    let out = robcal().arg("--help").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("plugins"), "{text}");
}

#[test]
fn plugins_lists_the_search_path_and_every_library_found() {
    let out = robcal()
        .arg("plugins")
        .env_remove("ROBCAL_PLUGIN_PATH")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let exe_dir = std::path::Path::new(env!("CARGO_BIN_EXE_robcal"))
        .parent()
        .unwrap();
    assert!(
        text.contains(&format!("{} (next to the executable)", exe_dir.display())),
        "{text}"
    );
    assert!(text.contains("(the executable's deps/)"), "{text}");
    // The first-party plugin crates are built with the host, so their cdylibs are found and
    // every component they export is listed with its kind.
    for (kind, name) in [
        ("robot-model", "irb2000"),
        ("robot-model", "robot-toml"),
        ("controller", "irb2000-arap"),
        ("controller", "virtual-controller"),
        ("device", "romer"),
        ("device", "virtual-arm"),
        ("solver", "lm"),
        ("solver", "clarabel"),
        ("compensator", "pose-redefinition"),
    ] {
        let listed = text.lines().any(|l| {
            let mut words = l.split_whitespace();
            words.next() == Some(kind) && words.next() == Some(name)
        });
        assert!(listed, "{kind} `{name}` not listed:\n{text}");
    }
}

#[test]
fn a_missing_plugin_dir_is_a_clear_error() {
    let out = robcal()
        .args(["plugins", "--plugin-dir", "/nonexistent/robcal-plugins"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("error: plugin directory /nonexistent/robcal-plugins (plugin directory given): no such directory"),
        "{err}"
    );
}
