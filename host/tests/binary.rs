//! The `robcal` binary itself. Besides checking it, this integration test makes
//! `cargo test --workspace` build `target/<profile>/robcal`, which the end-to-end tests of the
//! `robcal-tests` crate run.

use std::process::Command;

#[test]
fn plugins_lists_the_serial_link_components() {
    let out = Command::new(env!("CARGO_BIN_EXE_robcal"))
        .arg("plugins")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for component in ["irb2000-arap", "romer", "virtual-controller", "virtual-arm"] {
        assert!(
            text.lines()
                .any(|l| l.split_whitespace().nth(1) == Some(component)),
            "`robcal plugins` does not list `{component}`:\n{text}"
        );
    }
}
