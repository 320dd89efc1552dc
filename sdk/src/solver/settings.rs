//! Parsing a component's settings, given to it as the text of a TOML table.

use serde::de::DeserializeOwned;

use crate::{Error, Result};

/// Parses `text` (a TOML table) into `T`; empty or blank text gives `T::default()`.
///
/// `component` names the component in error messages (e.g. `"solver lm"`). Unknown keys and
/// wrong types are rejected when `T` derives `Deserialize` with `#[serde(deny_unknown_fields)]`;
/// the error then names the key, the line and what was expected.
pub fn parse_settings<T: DeserializeOwned + Default>(text: &str, component: &str) -> Result<T> {
    if text.trim().is_empty() {
        return Ok(T::default());
    }
    toml::from_str(text).map_err(|e| {
        // toml's message already holds line, column, the offending key and the expectation.
        Error::Config(format!(
            "settings of {component}: {}",
            e.to_string().trim_end()
        ))
    })
}

/// Checks `lo < value < hi`, else a [`Error::Config`] naming `key` and the interval.
pub fn require_open_interval(
    component: &str,
    key: &str,
    value: f64,
    lo: f64,
    hi: f64,
) -> Result<()> {
    if value > lo && value < hi {
        Ok(())
    } else {
        Err(Error::Config(format!(
            "settings of {component}: `{key}` = {value} is outside the open interval ({lo}, {hi})"
        )))
    }
}

/// Checks `value > 0` and finite, else a [`Error::Config`] naming `key`.
pub fn require_positive(component: &str, key: &str, value: f64) -> Result<()> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(Error::Config(format!(
            "settings of {component}: `{key}` = {value} must be a positive finite number"
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Default, serde::Deserialize, PartialEq)]
    #[serde(default, deny_unknown_fields)]
    struct Demo {
        alpha: f64,
        count: usize,
    }

    #[test]
    fn empty_text_gives_defaults() {
        assert_eq!(
            parse_settings::<Demo>("  \n", "demo").unwrap(),
            Demo::default()
        );
    }

    #[test]
    fn unknown_key_is_named() {
        let err = parse_settings::<Demo>("alhpa = 1.0", "demo").unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("alhpa") && msg.contains("demo"), "{msg}");
    }

    #[test]
    fn wrong_type_is_named() {
        let err = parse_settings::<Demo>("alpha = 1.0\ncount = \"three\"", "demo").unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("count") && msg.contains("line 2"), "{msg}");
    }

    #[test]
    fn open_interval_is_open() {
        assert!(require_open_interval("demo", "lambda", 2.5, 2.5, 10.0).is_err());
        assert!(require_open_interval("demo", "lambda", 10.0, 2.5, 10.0).is_err());
        assert!(require_open_interval("demo", "lambda", f64::NAN, 2.5, 10.0).is_err());
        assert!(require_open_interval("demo", "lambda", 3.0, 2.5, 10.0).is_ok());
    }
}
