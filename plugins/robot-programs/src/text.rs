//! Positions in a text, error messages naming them, number formatting and span replacement.

use robcal_sdk::{Error, Result};

/// 1-based line and column (in characters) of byte `offset` of `text`.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

/// An error at byte `offset` of `text`: `line:column: message`.
pub fn error_at(text: &str, offset: usize, message: impl std::fmt::Display) -> Error {
    let (line, column) = line_column(text, offset);
    Error::Invalid(format!("{line}:{column}: {message}"))
}

/// `value` with at most `decimals` decimals, trailing zeros dropped, never `-0`.
pub fn format_number(value: f64, decimals: usize) -> String {
    let mut s = format!("{value:.decimals$}");
    if s.contains('.') {
        let trimmed = s.trim_end_matches('0').trim_end_matches('.').len();
        s.truncate(trimmed);
    }
    if s == "-0" {
        s = "0".into();
    }
    s
}

/// The text for a number whose old value is `old` (written as `old_text`): the old text when
/// `new` rounds to the same value at `decimals`, so unchanged numbers keep their bytes.
pub fn number_text(old_text: &str, old: f64, new: f64, decimals: usize) -> String {
    if (new - old).abs() <= 0.5 * 10f64.powi(-(decimals as i32)) {
        old_text.to_owned()
    } else {
        format_number(new, decimals)
    }
}

/// `text` with each byte range replaced; the ranges must not overlap.
pub fn splice(text: &str, mut edits: Vec<((usize, usize), String)>) -> Result<String> {
    edits.sort_by_key(|(span, _)| *span);
    let mut out = String::with_capacity(text.len() + 16 * edits.len());
    let mut at = 0;
    for ((start, end), new) in edits {
        let kept = text
            .get(at..start)
            .ok_or_else(|| Error::Invalid(format!("overlapping or invalid span {start}..{end}")))?;
        out.push_str(kept);
        out.push_str(&new);
        at = end;
    }
    out.push_str(
        text.get(at..)
            .ok_or_else(|| Error::Invalid(format!("invalid span end {at}")))?,
    );
    Ok(out)
}

/// Checks a replacement list against the number of targets: indices in range, no target twice.
pub fn check_replacements(ids: impl Iterator<Item = usize>, count: usize) -> Result<()> {
    let mut seen = vec![false; count];
    for id in ids {
        match seen.get_mut(id) {
            None => {
                return Err(Error::Invalid(format!(
                    "replacement for target {id}, but the program has {count} targets"
                )));
            }
            Some(true) => {
                return Err(Error::Invalid(format!("target {id} is replaced twice")));
            }
            Some(s) => *s = true,
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_count_characters() {
        let text = "ab\nµc d";
        assert_eq!(line_column(text, 0), (1, 1));
        assert_eq!(line_column(text, 3), (2, 1));
        assert_eq!(line_column(text, 6), (2, 3));
    }

    #[test]
    fn numbers_drop_trailing_zeros_and_negative_zero() {
        assert_eq!(format_number(1200.5, 3), "1200.5");
        assert_eq!(format_number(-0.0001, 3), "0");
        assert_eq!(format_number(12.0, 3), "12");
        assert_eq!(number_text("0.25", 0.25, 0.250000001, 6), "0.25");
        assert_eq!(number_text("1", 1.0, 1.25, 3), "1.25");
    }

    #[test]
    fn splice_replaces_only_the_spans() {
        assert_eq!(
            splice(
                "a 12 b 3;",
                vec![((7, 8), "4.5".into()), ((2, 4), "7".into())]
            )
            .unwrap(),
            "a 7 b 4.5;"
        );
        assert!(splice("abc", vec![((0, 2), "x".into()), ((1, 3), "y".into())]).is_err());
    }
}
