//! The accepted ranges of every input: file and line sizes, lengths, angles, counts, names
//! usable as file names, and the command-line numbers. Each check's error names what was
//! read and the accepted range; callers add the file and field.

use std::io::Read;
use std::path::Path;

use anyhow::{Context, bail};

pub use robcal_sdk::model::{MAX_ANGLE_DEG, MAX_LENGTH_MM};

/// Largest input file read (bytes): 64 MiB, far beyond any measurement file.
pub const MAX_FILE_BYTES: u64 = 64 << 20;
/// Largest line of a text input (bytes).
pub const MAX_LINE_BYTES: usize = 64 << 10;
/// Largest number of points a job may plan per volume and kind (held-out, validation).
pub const MAX_POINTS_PER_VOLUME: usize = 1000;
/// Smallest cube side a job may plan (mm): below it the points are closer than the
/// repeatability of any robot and the fit is noise.
pub const MIN_SIDE_MM: f64 = 1.0;
/// Largest tilt of the TCP orientation spread (deg).
pub const MAX_SPREAD_DEG: f64 = 90.0;

/// Reads a whole input file, refusing a folder, a file over [`MAX_FILE_BYTES`] and a line
/// over [`MAX_LINE_BYTES`] before holding more than that in memory (`/dev/zero` included).
/// `what` names the kind of file ("measurement file").
pub fn read_bounded(path: &Path, what: &str) -> anyhow::Result<Vec<u8>> {
    if path.is_dir() {
        bail!("{}: is a folder, expected a {what}", path.display());
    }
    let file = std::fs::File::open(path)
        .with_context(|| format!("cannot open {what} {}", path.display()))?;
    read_bounded_from(file, &path.display().to_string())
}

/// [`read_bounded`] of any reader; `source` names it in errors.
pub fn read_bounded_from(reader: impl Read, source: &str) -> anyhow::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    let mut limited = reader.take(MAX_FILE_BYTES + 1);
    let mut chunk = vec![0u8; 64 << 10];
    let mut line_len = 0usize;
    let mut line = 1u64;
    loop {
        let n = limited
            .read(&mut chunk)
            .with_context(|| format!("cannot read {source}"))?;
        if n == 0 {
            break;
        }
        for &b in &chunk[..n] {
            if b == b'\n' {
                line += 1;
                line_len = 0;
            } else {
                line_len += 1;
                if line_len > MAX_LINE_BYTES {
                    bail!(
                        "{source}:{line}: line longer than {} KiB; expected a text file of short lines",
                        MAX_LINE_BYTES >> 10
                    );
                }
            }
        }
        bytes.extend_from_slice(&chunk[..n]);
        if bytes.len() as u64 > MAX_FILE_BYTES {
            bail!(
                "{source}: larger than {} MiB, the largest input read",
                MAX_FILE_BYTES >> 20
            );
        }
    }
    Ok(bytes)
}

/// [`read_bounded`] as UTF-8 text.
pub fn read_text(path: &Path, what: &str) -> anyhow::Result<String> {
    String::from_utf8(read_bounded(path, what)?)
        .map_err(|e| anyhow::anyhow!("{}: not UTF-8 text ({e})", path.display()))
}

/// A length within ±[`MAX_LENGTH_MM`] (mm); `what` names it in the error.
pub fn length(value: f64, what: &str) -> anyhow::Result<f64> {
    if value.abs() <= MAX_LENGTH_MM {
        Ok(value)
    } else {
        bail!(
            "{what} is {value:?}, expected a finite length in [-{MAX_LENGTH_MM}, {MAX_LENGTH_MM}] mm"
        )
    }
}

/// An angle within ±[`MAX_ANGLE_DEG`] (deg).
pub fn angle(value: f64, what: &str) -> anyhow::Result<f64> {
    if value.abs() <= MAX_ANGLE_DEG {
        Ok(value)
    } else {
        bail!(
            "{what} is {value:?}, expected a finite angle in [-{MAX_ANGLE_DEG}, {MAX_ANGLE_DEG}] deg"
        )
    }
}

/// A finite number > 0.
pub fn positive(value: f64, what: &str) -> anyhow::Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        bail!("{what} is {value:?}, expected a finite number > 0")
    }
}

/// A name that is usable as (part of) a file name on every platform: non-empty, no path
/// separators, no `..`, no control or reserved characters, at most 100 bytes.
pub fn file_name_part(name: &str, what: &str) -> anyhow::Result<()> {
    const RESERVED: &[char] = &['/', '\\', ':', '*', '?', '"', '<', '>', '|'];
    if name.is_empty()
        || name.len() > 100
        || name == "."
        || name == ".."
        || name.trim() != name
        || name
            .chars()
            .any(|c| c.is_control() || RESERVED.contains(&c))
    {
        bail!(
            "{what} `{}` cannot be used in a file name: expected 1 to 100 characters without / \\ : * ? \" < > |, control characters or surrounding spaces",
            name.escape_debug()
        );
    }
    Ok(())
}

/// Command-line parser for a finite number > 0 (`--orientation-weight`, `--resolution`).
pub fn positive_arg(text: &str) -> Result<f64, String> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a number"))?;
    positive(v, "the value").map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_endless_line_is_refused_early() {
        let endless = std::io::repeat(0u8);
        let err = read_bounded_from(endless, "/dev/zero")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("/dev/zero:1: line longer than 64 KiB"),
            "{err}"
        );
    }

    #[test]
    fn a_file_of_short_lines_over_the_size_limit_is_refused() {
        let big = std::io::repeat(b'\n').take(MAX_FILE_BYTES + 10);
        let err = read_bounded_from(big, "big.csv").unwrap_err().to_string();
        assert!(err.contains("big.csv: larger than 64 MiB"), "{err}");
        assert_eq!(read_bounded_from(&b"a\nb\n"[..], "s").unwrap(), b"a\nb\n");
    }

    #[test]
    fn ranges_and_names() {
        assert!(
            length(1e300, "x")
                .unwrap_err()
                .to_string()
                .contains("1e300")
        );
        assert!(length(f64::NAN, "x").is_err() && length(-5.0, "x").is_ok());
        assert!(angle(f64::INFINITY, "rx").is_err());
        assert!(positive(0.0, "w").is_err() && positive(f64::NAN, "w").is_err());
        assert_eq!(positive_arg("2.5"), Ok(2.5));
        assert!(positive_arg("-5").unwrap_err().contains("> 0"));
        assert!(positive_arg("nan").is_err() && positive_arg("x").is_err());
        for bad in ["ext/left", "", "..", "a\\b", " a", "a:b"] {
            assert!(file_name_part(bad, "volume").is_err(), "{bad}");
        }
        file_name_part("external-left 2", "volume").unwrap();
    }
}
