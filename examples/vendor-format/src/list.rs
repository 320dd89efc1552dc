//! The text of a point list: one target per line, `NAME X Y Z RX RY RZ CONFIGURATION`, blank
//! lines and `#` comments anywhere. Writing replaces the six numbers of a target and no other
//! byte.

use nalgebra::{Isometry3, Translation3};
use robcal_sdk::kinematics::{fixed_xyz_from_rotation, rotation_from_fixed_xyz};
use robcal_sdk::{Error, Program, ProgramTarget, Result, TargetId};

use crate::configuration::Configuration;

/// What the six numbers of a line are, for messages.
const FIELDS: [&str; 6] = [
    "x (mm)", "y (mm)", "z (mm)", "rx (deg)", "ry (deg)", "rz (deg)",
];

/// `line:column: message`.
fn error(line: usize, column: usize, message: impl std::fmt::Display) -> Error {
    Error::Invalid(format!("{line}:{column}: {message}"))
}

/// The words of a line before its comment: (byte offset in the line, text).
fn words(line: &str) -> Vec<(usize, &str)> {
    let code = line.split('#').next().unwrap_or("");
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in code.char_indices() {
        match (c.is_whitespace(), start) {
            (false, None) => start = Some(i),
            (true, Some(s)) => {
                out.push((s, &code[s..i]));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, &code[s..]));
    }
    out
}

/// One target with its six numbers as written.
struct Parsed {
    program: Program,
    numbers: Vec<[f64; 6]>,
}

fn read(text: &str) -> Result<Parsed> {
    let mut program = Program::default();
    let mut numbers = Vec::new();
    let mut line_start = 0;
    for (index, line) in text.split_inclusive('\n').enumerate() {
        let (start, n) = (line_start, index + 1);
        line_start += line.len();
        let words = words(line);
        let Some(&(name_at, name)) = words.first() else {
            continue;
        };
        let column = |at: usize| line[..at].chars().count() + 1;
        let named = name.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
            && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !named {
            return Err(error(
                n,
                column(name_at),
                format!("`{name}` is not a target name"),
            ));
        }
        if let Some(first) = program.targets.iter().find(|t| t.name == name) {
            return Err(error(
                n,
                column(name_at),
                format!("target `{name}` is already on line {}", first.line),
            ));
        }
        if words.len() != 8 {
            let end = words.last().map_or(0, |(at, w)| at + w.len());
            return Err(error(
                n,
                column(words.get(8).map_or(end, |(at, _)| *at)),
                format!(
                    "target `{name}`: expected 6 numbers and a configuration, found {} words",
                    words.len() - 1
                ),
            ));
        }
        let mut values = [0.0; 6];
        let mut spans = Vec::with_capacity(6);
        for (k, &(at, word)) in words[1..7].iter().enumerate() {
            values[k] = word
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    error(
                        n,
                        column(at),
                        format!(
                            "target `{name}`: `{word}` is not a number: expected {}",
                            FIELDS[k]
                        ),
                    )
                })?;
            spans.push((start + at, start + at + word.len()));
        }
        let (config_at, config) = words[7];
        Configuration::parse(config)
            .map_err(|e| error(n, column(config_at), format!("target `{name}`: {e}")))?;
        let [x, y, z, rx, ry, rz] = values;
        program.targets.push(ProgramTarget {
            name: name.to_owned(),
            line: n,
            column: column(words[1].0),
            spans,
            pose: Isometry3::from_parts(
                Translation3::new(x, y, z),
                rotation_from_fixed_xyz(rx.to_radians(), ry.to_radians(), rz.to_radians()),
            ),
            configuration: config.to_owned(),
            tool: None,
            work_object: None,
        });
        numbers.push(values);
    }
    Ok(Parsed { program, numbers })
}

/// The targets of a point list.
pub fn parse(text: &str) -> Result<Program> {
    Ok(read(text)?.program)
}

/// `value` with at most `decimals` decimals, trailing zeros dropped; `old_text` when `value`
/// rounds to `old` there, so a number that did not change keeps its bytes.
fn number(value: f64, old: f64, old_text: &str, decimals: usize) -> String {
    if (value - old).abs() <= 0.5 * 10f64.powi(-(decimals as i32)) {
        return old_text.to_owned();
    }
    let s = format!("{value:.decimals$}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// `text` with the listed targets' numbers replaced by their new poses: positions with 3
/// decimals, angles with 4; an orientation left as it was keeps its numbers.
pub fn write(text: &str, replacements: &[(TargetId, Isometry3<f64>)]) -> Result<String> {
    let parsed = read(text)?;
    let mut edits: Vec<((usize, usize), String)> = Vec::new();
    for (id, pose) in replacements {
        let (Some(target), Some(old)) = (parsed.program.targets.get(*id), parsed.numbers.get(*id))
        else {
            return Err(Error::Invalid(format!(
                "no target {id}: the list has {}",
                parsed.numbers.len()
            )));
        };
        if edits.iter().any(|(span, _)| *span == target.spans[0]) {
            return Err(Error::Invalid(format!(
                "target `{}` given twice",
                target.name
            )));
        }
        let p = pose.translation.vector;
        let mut new = [p.x, p.y, p.z, old[3], old[4], old[5]];
        if pose.rotation.angle_to(&target.pose.rotation) > 1e-12 {
            let [rx, ry, rz] = fixed_xyz_from_rotation(&pose.rotation).map(f64::to_degrees);
            new[3..].copy_from_slice(&[rx, ry, rz]);
        }
        for k in 0..6 {
            let (a, b) = target.spans[k];
            let decimals = if k < 3 { 3 } else { 4 };
            edits.push(((a, b), number(new[k], old[k], &text[a..b], decimals)));
        }
    }
    edits.sort_by_key(|(span, _)| *span);
    let mut out = String::with_capacity(text.len());
    let mut at = 0;
    for ((a, b), new) in edits {
        out.push_str(&text[at..a]);
        out.push_str(&new);
        at = b;
    }
    out.push_str(&text[at..]);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIST: &str =
        "# ACME cell\nP1 1100 50.0 900 0 90 0 NUT   # first\n\n  P2\t1200.5 -80 950 10 80 -5 FUT\n";

    #[test]
    fn reads_the_targets_with_their_spans_and_configuration() {
        let program = parse(LIST).unwrap();
        let names: Vec<(&str, usize, &str)> = program
            .targets
            .iter()
            .map(|t| (t.name.as_str(), t.line, t.configuration.as_str()))
            .collect();
        assert_eq!(names, [("P1", 2, "NUT"), ("P2", 4, "FUT")]);
        let p2 = &program.targets[1];
        assert_eq!(&LIST[p2.spans[0].0..p2.spans[0].1], "1200.5");
        assert_eq!(&LIST[p2.spans[5].0..p2.spans[5].1], "-5");
        assert_eq!(p2.column, 6);
        let expected =
            rotation_from_fixed_xyz(10f64.to_radians(), 80f64.to_radians(), -5f64.to_radians());
        assert!(p2.pose.rotation.angle_to(&expected) < 1e-12);
    }

    #[test]
    fn writes_only_the_numbers_of_the_targets_given() {
        let program = parse(LIST).unwrap();
        let mut p1 = program.targets[0].pose;
        p1.translation.vector.x += 0.1234;
        let out = write(LIST, &[(0, p1)]).unwrap();
        assert_eq!(
            out,
            "# ACME cell\nP1 1100.123 50.0 900 0 90 0 NUT   # first\n\n  P2\t1200.5 -80 950 10 80 -5 FUT\n"
        );
        let mut p2 = program.targets[1].pose;
        p2.rotation *= nalgebra::UnitQuaternion::from_euler_angles(0.001, 0.0, 0.0);
        let back = parse(&write(LIST, &[(1, p2)]).unwrap()).unwrap();
        assert!(back.targets[1].pose.rotation.angle_to(&p2.rotation) < 1e-5);
        assert!(write(LIST, &[(2, p1)]).is_err());
    }

    #[test]
    fn malformed_lines_name_line_column_and_what_was_expected() {
        for (text, expected) in [
            (
                "P1 1 2 3 0 90 0\n",
                "1:16: target `P1`: expected 6 numbers and a configuration, found 6 words",
            ),
            (
                "P1 1 2 x 0 90 0 NUT\n",
                "1:8: target `P1`: `x` is not a number: expected z (mm)",
            ),
            (
                "\nP1 1 2 3 0 90 0 NXT\n",
                "2:17: target `P1`: configuration `NXT`",
            ),
            ("1P 1 2 3 0 90 0 NUT\n", "1:1: `1P` is not a target name"),
            (
                "P1 1 2 3 0 90 0 NUT\nP1 1 2 3 0 90 0 NUT\n",
                "2:1: target `P1` is already on line 1",
            ),
            (
                "P1 1 2 3 0 90 0 NUT extra\n",
                "1:21: target `P1`: expected 6 numbers and a configuration, found 8 words",
            ),
        ] {
            let err = parse(text).unwrap_err().to_string();
            assert!(err.contains(expected), "{text:?}: {err}");
        }
    }
}
