//! `robcal run --trace-serial FILE`: record the raw bytes of the job's serial sessions.
//!
//! The host cannot reach into a plugin's port, so it asks the serial client components to
//! trace themselves: `trace_file` is set in the settings of each component that has a
//! `[port]` table (the serial links: `irb2000-arap`, `romer`). The controller's session goes
//! to FILE; the device's to FILE with `.device` before the extension (`session.trace` →
//! `session.device.trace`), or to FILE itself when the controller is not on a serial port.
//! Format: `plugins/serial-link/src/trace.rs`.

use std::path::{Path, PathBuf};

use anyhow::bail;

/// Where each link's trace goes: `(controller, device)`, `None` for a non-serial component.
/// `controller` and `device` are the components' settings tables.
pub fn trace_files(
    file: &Path,
    controller: &toml::Table,
    device: &toml::Table,
) -> anyhow::Result<(Option<PathBuf>, Option<PathBuf>)> {
    let serial = |t: &toml::Table| t.get("port").is_some_and(toml::Value::is_table);
    match (serial(controller), serial(device)) {
        (false, false) => bail!(
            "--trace-serial {}: neither the controller nor the device is on a serial port (no [port] in their settings)",
            file.display()
        ),
        (true, false) => Ok((Some(file.to_path_buf()), None)),
        (false, true) => Ok((None, Some(file.to_path_buf()))),
        (true, true) => Ok((Some(file.to_path_buf()), Some(device_file(file)))),
    }
}

/// `session.trace` → `session.device.trace`; `session` → `session.device`.
fn device_file(file: &Path) -> PathBuf {
    let stem = file.file_stem().unwrap_or_default().to_string_lossy();
    let name = match file.extension() {
        Some(ext) => format!("{stem}.device.{}", ext.to_string_lossy()),
        None => format!("{stem}.device"),
    };
    file.with_file_name(name)
}

/// `settings` with `trace_file` set to `path` when there is one.
pub fn with_trace(settings: toml::Table, path: Option<&Path>) -> toml::Table {
    let mut t = settings;
    if let Some(p) = path {
        t.insert(
            "trace_file".into(),
            toml::Value::String(p.display().to_string()),
        );
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_go_to_the_serial_components() {
        let serial: toml::Table = toml::from_str("[port]\npath = \"/dev/ttyS0\"\n").unwrap();
        let other: toml::Table = toml::from_str("cell = \"main\"\n").unwrap();
        let f = Path::new("out/session.trace");
        let (c, d) = trace_files(f, &serial, &serial).unwrap();
        assert_eq!(c.as_deref(), Some(f));
        assert_eq!(d.unwrap(), Path::new("out/session.device.trace"));
        let (c, d) = trace_files(f, &other, &serial).unwrap();
        assert_eq!((c, d.as_deref()), (None, Some(f)));
        let err = trace_files(f, &other, &other).unwrap_err().to_string();
        assert!(err.contains("no [port]"), "{err}");
        let t = with_trace(serial, Some(f));
        assert_eq!(t["trace_file"].as_str(), Some("out/session.trace"));
    }
}
