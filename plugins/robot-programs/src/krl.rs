//! KUKA KRL data files (`.dat`): `E6POS`, `POS` and `FRAME` declarations, one per line,
//! `DECL [GLOBAL] TYPE NAME={X …,Y …,Z …,A …,B …,C …[,S …,T …][,E1 …]}`. A, B, C are degrees,
//! R = Rz(A)·Ry(B)·Rx(C). Other declarations (`E6AXIS`, `FDAT`, `INT`…) are kept as they are.
//!
//! An `FDAT` record `FNAME={TOOL_NO n,BASE_NO m,…}` names the tool and base of the point
//! `XNAME` (KUKA's inline forms write the two as a pair): the target's tool is `TOOL_DATA[n]`
//! and its work object `BASE_DATA[m]` (0: the flange and the robot's base, `tool0`/`wobj0`).
//! Lines `[$]TOOL_DATA[n]={X …,Y …,Z …,A …,B …,C …}` and `[$]BASE_DATA[n]={…}`, as in a
//! controller's `$config.dat`, are read as the tools and work objects the file declares.

use nalgebra::{Isometry3, Translation3};
use robcal_sdk::kinematics::{fixed_xyz_from_rotation, rotation_from_fixed_xyz};
use robcal_sdk::{
    ConfigurationReading, ConfigurationRequest, Program, ProgramFormat, ProgramFrame,
    ProgramTarget, Result, TargetId,
};

use crate::text::{check_replacements, error_at, line_column, number_text, splice};

const POSITION_DECIMALS: usize = 3;
const ANGLE_DECIMALS: usize = 4;

/// The `krl` program format (see the crate docs).
#[derive(Debug, Clone, Copy, Default)]
pub struct Krl;

impl ProgramFormat for Krl {
    fn extensions(&self) -> Result<Vec<String>> {
        Ok(vec!["dat".into()])
    }

    fn parse(&self, text: &str) -> Result<Program> {
        Ok(parse(text)?.program)
    }

    fn configurations(
        &self,
        request: &ConfigurationRequest,
    ) -> Result<Vec<Result<ConfigurationReading>>> {
        crate::configuration::read::<crate::status_turn::StatusTurn>(request)
    }

    fn write(&self, text: &str, replacements: &[(TargetId, Isometry3<f64>)]) -> Result<String> {
        let parsed = parse(text)?;
        check_replacements(replacements.iter().map(|(id, _)| *id), parsed.values.len())?;
        let mut edits = Vec::new();
        for (id, pose) in replacements {
            let target = &parsed.program.targets[*id];
            let old = parsed.values[*id];
            let p = pose.translation.vector;
            // A rotation left as it was keeps its angles, even where A and C are not unique
            // (B = ±90°).
            let abc = if pose.rotation.angle_to(&target.pose.rotation) < 1e-12 {
                [old[3], old[4], old[5]]
            } else {
                angles_near(pose, [old[3], old[4], old[5]])
            };
            let new = [p.x, p.y, p.z, abc[0], abc[1], abc[2]];
            for k in 0..6 {
                let span = target.spans[k];
                let decimals = if k < 3 {
                    POSITION_DECIMALS
                } else {
                    ANGLE_DECIMALS
                };
                edits.push((
                    span,
                    number_text(&text[span.0..span.1], old[k], new[k], decimals),
                ));
            }
        }
        splice(text, edits)
    }
}

/// A, B, C (deg) of `pose`, of the two Euler solutions and their 360° turns the one nearest
/// `old`, so a small correction writes small changes.
fn angles_near(pose: &Isometry3<f64>, old: [f64; 3]) -> [f64; 3] {
    let [rx, ry, rz] = fixed_xyz_from_rotation(&pose.rotation).map(f64::to_degrees);
    let near = |value: f64, to: f64| value + 360.0 * ((to - value) / 360.0).round();
    [[rz, ry, rx], [rz + 180.0, 180.0 - ry, rx + 180.0]]
        .map(|[a, b, c]| [near(a, old[0]), near(b, old[1]), near(c, old[2])])
        .into_iter()
        .min_by(|x, y| {
            let d = |v: &[f64; 3]| (0..3).map(|k| (v[k] - old[k]).abs()).sum::<f64>();
            d(x).total_cmp(&d(y))
        })
        .unwrap_or([rz, ry, rx])
}

struct Parsed {
    program: Program,
    values: Vec<[f64; 6]>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Tok {
    Ident,
    Number,
    Str,
    Punct(char),
}

#[derive(Debug, Clone, Copy)]
struct Token {
    kind: Tok,
    start: usize,
    end: usize,
}

/// The tokens of one line (`start..end` of `text`), up to its `;` comment.
fn lex_line(text: &str, start: usize, end: usize) -> Result<Vec<Token>> {
    let bytes = text.as_bytes();
    let mut tokens = Vec::new();
    let mut i = start;
    while i < end {
        let c = bytes[i];
        let at = i;
        let kind = if c.is_ascii_whitespace() {
            i += 1;
            continue;
        } else if c == b';' {
            break;
        } else if c.is_ascii_alphabetic() || c == b'_' || c == b'$' {
            while i < end
                && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_' || bytes[i] == b'$')
            {
                i += 1;
            }
            Tok::Ident
        } else if c.is_ascii_digit() || c == b'.' {
            while i < end && (bytes[i].is_ascii_digit() || bytes[i] == b'.') {
                i += 1;
            }
            if i < end && (bytes[i] == b'e' || bytes[i] == b'E') {
                let mut j = i + 1;
                if j < end && (bytes[j] == b'+' || bytes[j] == b'-') {
                    j += 1;
                }
                if j < end && bytes[j].is_ascii_digit() {
                    i = j;
                    while i < end && bytes[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            Tok::Number
        } else if c == b'"' || c == b'\'' {
            i += 1;
            while i < end && bytes[i] != c {
                i += 1;
            }
            if i >= end {
                return Err(error_at(
                    text,
                    at,
                    format!("unterminated string (expected `{}`)", c as char),
                ));
            }
            i += 1;
            Tok::Str
        } else {
            let ch = text[i..].chars().next().unwrap_or('?');
            i += ch.len_utf8();
            Tok::Punct(ch)
        };
        tokens.push(Token {
            kind,
            start: at,
            end: i,
        });
    }
    Ok(tokens)
}

/// The fields each target type has: the pose's six, then the configuration's.
fn fields_of(ty: &str) -> Option<&'static [&'static str]> {
    const POSE: [&str; 6] = ["X", "Y", "Z", "A", "B", "C"];
    const E6POS: [&str; 14] = [
        "X", "Y", "Z", "A", "B", "C", "S", "T", "E1", "E2", "E3", "E4", "E5", "E6",
    ];
    match ty.to_ascii_uppercase().as_str() {
        "FRAME" => Some(&POSE),
        "POS" => Some(&E6POS[..8]),
        "E6POS" => Some(&E6POS),
        _ => None,
    }
}

fn parse(text: &str) -> Result<Parsed> {
    let mut program = Program::default();
    let mut values = Vec::new();
    // FDAT records: name, tool and base numbers.
    let mut motion = Vec::new();
    let mut line_start = 0;
    for line in text.split_inclusive('\n') {
        let start = line_start;
        line_start += line.len();
        // `&ACCESS`, `&REL`… header lines.
        if line.trim_start().starts_with('&') {
            continue;
        }
        let tokens = lex_line(text, start, start + line.len())?;
        if let Some((kind, frame)) = frame_data(text, &tokens)? {
            match kind {
                FrameKind::Tool => program.tools.push(frame),
                FrameKind::Base => program.work_objects.push(frame),
            }
        } else if let Some(record) = motion_data(text, &tokens)? {
            motion.push(record);
        } else if let Some((target, numbers)) = declaration(text, &tokens)? {
            program.targets.push(target);
            values.push(numbers);
        }
    }
    for target in &mut program.targets {
        // Point `XP1` moves with `FP1`; a point not named `X…` has no FDAT of its own.
        let Some(rest) = target
            .name
            .strip_prefix(['X', 'x'])
            .filter(|r| !r.is_empty())
        else {
            continue;
        };
        let fdat = format!("F{rest}");
        if let Some(record) = motion.iter().find(|r| r.name.eq_ignore_ascii_case(&fdat)) {
            target.tool = record.tool.map(|n| frame_name(FrameKind::Tool, n));
            target.work_object = record.base.map(|n| frame_name(FrameKind::Base, n));
        }
    }
    crate::frames::add_predefined(&mut program);
    Ok(Parsed { program, values })
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum FrameKind {
    Tool,
    Base,
}

/// The name a target's tool or base number stands for (0: the identity frames).
fn frame_name(kind: FrameKind, number: u32) -> String {
    match (kind, number) {
        (FrameKind::Tool, 0) => crate::frames::FLANGE.into(),
        (FrameKind::Base, 0) => crate::frames::ROBOT_BASE.into(),
        (FrameKind::Tool, n) => format!("TOOL_DATA[{n}]"),
        (FrameKind::Base, n) => format!("BASE_DATA[{n}]"),
    }
}

/// A line `[$]TOOL_DATA[n]={…}` or `[$]BASE_DATA[n]={…}` (a FRAME value), or `None`.
fn frame_data(text: &str, tokens: &[Token]) -> Result<Option<(FrameKind, ProgramFrame)>> {
    let word = |t: &Token| &text[t.start..t.end];
    let kind = match tokens.first().filter(|t| t.kind == Tok::Ident) {
        Some(t) => match word(t)
            .trim_start_matches('$')
            .to_ascii_uppercase()
            .as_str()
        {
            "TOOL_DATA" => FrameKind::Tool,
            "BASE_DATA" => FrameKind::Base,
            _ => return Ok(None),
        },
        None => return Ok(None),
    };
    let punct = |k: usize, c: char| tokens.get(k).is_some_and(|t| t.kind == Tok::Punct(c));
    let index = tokens.get(2).filter(|t| t.kind == Tok::Number);
    let (Some(index), true, true) = (index, punct(1, '['), punct(3, ']')) else {
        return Ok(None);
    };
    let number: u32 = word(index).parse().map_err(|_| {
        error_at(
            text,
            index.start,
            format!("`{}`: expected a tool or base number 1, 2, …", word(index)),
        )
    })?;
    if !punct(4, '=') {
        // `DECL FRAME TOOL_DATA[16]`-like lines: a declaration, no value.
        return Ok(None);
    }
    let name = frame_name(kind, number);
    let fields = fields_of("FRAME").unwrap_or(&[]);
    let (target, _) = pose_value(text, tokens, 5, fields, "FRAME", &name, tokens[4].end)?;
    Ok(Some((
        kind,
        ProgramFrame {
            name,
            line: target.line,
            pose: target.pose,
        },
    )))
}

/// An `FDAT` record: the tool and base numbers of the point it belongs to.
struct MotionData {
    name: String,
    tool: Option<u32>,
    base: Option<u32>,
}

/// A line `DECL FDAT NAME={…}` with its `TOOL_NO` and `BASE_NO`, or `None`.
fn motion_data(text: &str, tokens: &[Token]) -> Result<Option<MotionData>> {
    let word = |t: &Token| &text[t.start..t.end];
    let is = |k: usize, w: &str| {
        tokens
            .get(k)
            .is_some_and(|t| t.kind == Tok::Ident && word(t).eq_ignore_ascii_case(w))
    };
    let mut i = usize::from(is(0, "DECL"));
    if is(i, "GLOBAL") {
        i += 1;
    }
    if !is(i, "FDAT") {
        return Ok(None);
    }
    let Some(name) = tokens.get(i + 1).filter(|t| t.kind == Tok::Ident) else {
        return Ok(None);
    };
    let number = |field: &str| -> Result<Option<u32>> {
        let Some(k) = (i + 2..tokens.len()).find(|&k| is(k, field)) else {
            return Ok(None);
        };
        match tokens.get(k + 1).filter(|t| t.kind == Tok::Number) {
            Some(t) => word(t).parse().map(Some).map_err(|_| {
                error_at(
                    text,
                    t.start,
                    format!(
                        "FDAT `{}`: `{field}` must be a whole number, found `{}`",
                        word(name),
                        word(t)
                    ),
                )
            }),
            None => Err(error_at(
                text,
                tokens[k].end,
                format!("FDAT `{}`: expected a number after `{field}`", word(name)),
            )),
        }
    };
    Ok(Some(MotionData {
        name: word(name).to_owned(),
        tool: number("TOOL_NO")?,
        base: number("BASE_NO")?,
    }))
}

/// A target declaration on one line, or `None` for any other line.
fn declaration(text: &str, tokens: &[Token]) -> Result<Option<(ProgramTarget, [f64; 6])>> {
    let word = |t: &Token| &text[t.start..t.end];
    let is = |t: Option<&Token>, w: &str| {
        t.is_some_and(|t| t.kind == Tok::Ident && word(t).eq_ignore_ascii_case(w))
    };
    let mut i = 0;
    if is(tokens.first(), "DECL") {
        i += 1;
    }
    if is(tokens.get(i), "GLOBAL") {
        i += 1;
    }
    let Some(ty) = tokens.get(i).filter(|t| t.kind == Tok::Ident) else {
        return Ok(None);
    };
    let Some(fields) = fields_of(word(ty)) else {
        return Ok(None);
    };
    let ty_name = word(ty).to_ascii_uppercase();
    let Some(name) = tokens.get(i + 1).filter(|t| t.kind == Tok::Ident) else {
        // `DECL E6POS` alone, or a type name used otherwise: only a declaration is read.
        if i > 0 {
            let at = tokens.get(i + 1).map_or(ty.end, |t| t.start);
            return Err(error_at(
                text,
                at,
                format!("expected the name of the {ty_name}"),
            ));
        }
        return Ok(None);
    };
    let name_text = word(name).to_owned();
    let expected =
        |at: usize, what: &str| expected_at(text, tokens, at, &ty_name, &name_text, what);
    let mut j = i + 2;
    match tokens.get(j) {
        // A declaration without a value, or an array (its elements are set elsewhere).
        None
        | Some(Token {
            kind: Tok::Punct('['),
            ..
        }) => return Ok(None),
        Some(t) if t.kind == Tok::Punct('=') => j += 1,
        Some(t) => return Err(expected(t.start, "`=`")),
    }
    pose_value(text, tokens, j, fields, &ty_name, &name_text, name.end).map(Some)
}

/// "`TYPE `name`: expected WHAT, found …`" at byte `at`, naming the token found there.
fn expected_at(
    text: &str,
    tokens: &[Token],
    at: usize,
    ty_name: &str,
    name_text: &str,
    what: &str,
) -> robcal_sdk::Error {
    let found = tokens
        .iter()
        .find(|t| t.start >= at)
        .map_or("the end of the line".to_owned(), |t| {
            format!("`{}`", &text[t.start..t.end])
        });
    error_at(
        text,
        at,
        format!("{ty_name} `{name_text}`: expected {what}, found {found}"),
    )
}

/// The `{X …,…}` value starting at token `j` of a `ty_name` called `name_text` (whose name
/// ends at byte `name_end`), as a target and its six pose numbers.
fn pose_value(
    text: &str,
    tokens: &[Token],
    mut j: usize,
    fields: &[&str],
    ty_name: &str,
    name_text: &str,
    name_end: usize,
) -> Result<(ProgramTarget, [f64; 6])> {
    let word = |t: &Token| &text[t.start..t.end];
    let expected = |at: usize, what: &str| expected_at(text, tokens, at, ty_name, name_text, what);
    let open = tokens
        .get(j)
        .filter(|t| t.kind == Tok::Punct('{'))
        .ok_or_else(|| expected(tokens.get(j).map_or(name_end, |t| t.start), "`{`"))?;
    j += 1;

    let mut found: Vec<Option<(f64, (usize, usize))>> = vec![None; fields.len()];
    let mut configuration: Vec<String> = Vec::new();
    let close = loop {
        let Some(field) = tokens.get(j).filter(|t| t.kind == Tok::Ident) else {
            let at = tokens.get(j).map_or(text.len().min(open.end), |t| t.start);
            return Err(expected(
                at,
                &format!("a field name ({})", fields.join(", ")),
            ));
        };
        let field_name = word(field).to_ascii_uppercase();
        let Some(k) = fields.iter().position(|f| *f == field_name) else {
            return Err(error_at(
                text,
                field.start,
                format!(
                    "{ty_name} `{name_text}`: unknown field `{}` (expected {})",
                    word(field),
                    fields.join(", ")
                ),
            ));
        };
        if found[k].is_some() {
            return Err(error_at(
                text,
                field.start,
                format!("{ty_name} `{name_text}`: field `{field_name}` given twice"),
            ));
        }
        j += 1;
        // The value: a signed number for the pose; a number or a bit string for the others.
        let value_start = tokens.get(j).map_or(field.end, |t| t.start);
        let mut sign = 1.0;
        if let Some(t) = tokens.get(j)
            && matches!(t.kind, Tok::Punct('-' | '+'))
        {
            if t.kind == Tok::Punct('-') {
                sign = -1.0;
            }
            j += 1;
        }
        let value = match tokens.get(j) {
            Some(t) if t.kind == Tok::Number => {
                let s = word(t);
                let v = s
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| error_at(text, t.start, format!("`{s}` is not a number")))?;
                j += 1;
                (sign * v, (value_start, t.end))
            }
            Some(t) if t.kind == Tok::Str && k >= 6 && sign > 0.0 => {
                j += 1;
                (f64::NAN, (value_start, t.end))
            }
            _ => {
                return Err(expected(
                    tokens.get(j).map_or(field.end, |t| t.start),
                    &format!("a number for `{field_name}`"),
                ));
            }
        };
        if k >= 6 {
            configuration.push(format!("{field_name} {}", &text[value.1.0..value.1.1]));
        }
        found[k] = Some(value);
        match tokens.get(j) {
            Some(t) if t.kind == Tok::Punct(',') => j += 1,
            Some(t) if t.kind == Tok::Punct('}') => break *t,
            other => {
                return Err(expected(
                    other.map_or(text.len(), |t| t.start),
                    "`,` or `}`",
                ));
            }
        }
    };
    if let Some(extra) = tokens.get(j + 1) {
        return Err(expected(extra.start, "the end of the line after `}`"));
    }
    let mut numbers = [0.0; 6];
    let mut spans = Vec::with_capacity(6);
    for k in 0..6 {
        let Some((value, span)) = found[k] else {
            return Err(error_at(
                text,
                close.start,
                format!("{ty_name} `{name_text}`: missing field `{}`", fields[k]),
            ));
        };
        numbers[k] = value;
        spans.push(span);
    }
    let [x, y, z, a, b, c] = numbers;
    let pose = Isometry3::from_parts(
        Translation3::new(x, y, z),
        rotation_from_fixed_xyz(c.to_radians(), b.to_radians(), a.to_radians()),
    );
    let (line, column) = line_column(text, open.start);
    Ok((
        ProgramTarget {
            name: name_text.to_owned(),
            line,
            column,
            spans,
            pose,
            configuration: configuration.join(","),
            tool: None,
            work_object: None,
        },
        numbers,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{UnitQuaternion, Vector3};

    const DAT: &str = "&ACCESS RVP\nDEFDAT  demo\n;FOLD EXTERNAL DECLARATIONS\nDECL E6AXIS XHOME={A1 0.0,A2 -90.0,A3 90.0,A4 0.0,A5 0.0,A6 0.0}\nDECL E6POS XP1={X 1200.5,Y -35,Z 800.0,A 0.0,B 90.0,C 0.0,S 6,T 27,E1 0.0,E2 0.0,E3 0.0,E4 0.0,E5 0.0,E6 0.0} ; first point\nDECL FDAT FP1={TOOL_NO 1,BASE_NO 0,IPO_FRAME #BASE,POINT2[] \" \"}\n  decl global pos p2 = { x 1000, y 10, z 900, a 45, b 0, c 180, s 'B010', t 'B100010' }\nFRAME F3={X 1,Y 2,Z 3,A 30,B -20,C 10}\nDECL E6POS XARR[10]\nENDDAT\n";

    #[test]
    fn reads_e6pos_pos_and_frame_declarations() {
        let program = Krl.parse(DAT).unwrap();
        let names: Vec<&str> = program.targets.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names, ["XP1", "p2", "F3"]);
        let p1 = &program.targets[0];
        assert_eq!(p1.line, 5);
        assert_eq!(
            p1.configuration,
            "S 6,T 27,E1 0.0,E2 0.0,E3 0.0,E4 0.0,E5 0.0,E6 0.0"
        );
        assert_eq!(&DAT[p1.spans[1].0..p1.spans[1].1], "-35");
        assert_eq!(program.targets[1].configuration, "S 'B010',T 'B100010'");
        // A, B, C = Rz, Ry, Rx: B = 90° turns the tool's z onto the base's −x.
        let z = p1.pose.rotation * Vector3::z();
        assert!((z - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12, "{z}");
        let f3 = program.targets[2].pose.rotation;
        let expected = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 30f64.to_radians())
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -20f64.to_radians())
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 10f64.to_radians());
        assert!(f3.angle_to(&expected) < 1e-12);
    }

    #[test]
    fn fdat_numbers_name_the_tool_and_base_and_config_dat_lines_declare_them() {
        let program = Krl.parse(DAT).unwrap();
        assert_eq!(program.targets[0].tool.as_deref(), Some("TOOL_DATA[1]"));
        assert_eq!(program.targets[0].work_object.as_deref(), Some("wobj0"));
        // `p2` and `F3` have no FDAT: the frames given from outside.
        assert_eq!(program.targets[1].tool, None);
        assert_eq!(program.targets[2].work_object, None);

        let config = "DEFDAT  $CONFIG\nDECL FRAME TOOL_DATA[16]\nTOOL_DATA[3]={X 1,Y 2,Z 150,A 0,B 0,C 0}\n$BASE_DATA[2]={X 10,Y 0,Z 0,A 90,B 0,C 0} ; table\nTOOL_NAME[3,]=\"PROBE\"\nENDDAT\n";
        let declared = Krl.parse(config).unwrap();
        assert!(declared.targets.is_empty());
        assert_eq!(declared.tools.len(), 1);
        assert_eq!(declared.tools[0].name, "TOOL_DATA[3]");
        assert_eq!(declared.tools[0].line, 3);
        assert_eq!(declared.tools[0].pose.translation.vector.z, 150.0);
        assert_eq!(declared.work_objects.len(), 1);
        assert_eq!(declared.work_objects[0].name, "BASE_DATA[2]");
        let x = declared.work_objects[0].pose.rotation * Vector3::x();
        assert!((x - Vector3::y()).norm() < 1e-12, "{x}");

        for (text, expected) in [
            (
                "DECL FDAT FP1={TOOL_NO x1}\n",
                "expected a number after `TOOL_NO`",
            ),
            (
                "DECL FDAT FP1={TOOL_NO 1.5}\n",
                "`TOOL_NO` must be a whole number",
            ),
            (
                "TOOL_DATA[1]={X 1,Y 2}\n",
                "FRAME `TOOL_DATA[1]`: missing field `Z`",
            ),
            ("BASE_DATA[-1]={X 1}\n", ""),
        ] {
            match Krl.parse(text) {
                Err(e) => assert!(e.to_string().contains(expected), "{text}: {e}"),
                // A negative index is no `[n]` the controller has: not a frame line.
                Ok(p) => assert!(expected.is_empty() && p.work_objects.is_empty(), "{text}"),
            }
        }
    }

    #[test]
    fn writes_only_the_number_spans_with_angles_near_the_old_ones() {
        let program = Krl.parse(DAT).unwrap();
        let mut p2 = program.targets[1].pose;
        p2.translation.vector.y += 0.125;
        p2.rotation *= UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.001f64.to_radians());
        let out = Krl.write(DAT, &[(1, p2)]).unwrap();
        let line = out.lines().nth(6).unwrap();
        assert_eq!(
            line,
            "  decl global pos p2 = { x 1000, y 10.125, z 900, a 45, b 0, c 180.001, s 'B010', t 'B100010' }"
        );
        assert_eq!(out.lines().count(), DAT.lines().count());
    }

    #[test]
    fn malformed_declarations_name_line_column_and_what_was_expected() {
        let cases = [
            (
                "DECL E6POS P={X 1,Y 2,Z 3,A 0,B 0}",
                "1:34: E6POS `P`: missing field `C`",
            ),
            (
                "DECL POS P={X 1,Y 2,Z 3,A 0,B 0,C 0,Q 1}",
                "1:37: POS `P`: unknown field `Q` (expected X, Y, Z, A, B, C, S, T)",
            ),
            (
                "\nDECL FRAME F={X 1,Y two,Z 3,A 0,B 0,C 0}",
                "2:21: FRAME `F`: expected a number for `Y`, found `two`",
            ),
            (
                "DECL FRAME F={X 1,Y 2,Z 3,A 0,B 0,C 0",
                "FRAME `F`: expected `,` or `}`, found the end of the line",
            ),
            (
                "DECL FRAME F={X 1,X 2}",
                "1:19: FRAME `F`: field `X` given twice",
            ),
            (
                "DECL FRAME F X 1",
                "1:14: FRAME `F`: expected `=`, found `X`",
            ),
            (
                "DECL FRAME F={X 1,Y 2,Z 3,A 0,B 0,C 0} 7",
                "1:40: FRAME `F`: expected the end of the line after `}`",
            ),
            (
                "DECL E6POS P={X 1,Y 2,Z 3,A 0,B 0,C 0,S 'B01}",
                "1:41: unterminated string",
            ),
        ];
        for (text, expected) in cases {
            let err = Krl.parse(text).unwrap_err().to_string();
            assert!(err.contains(expected), "{text}\n{err}");
        }
    }
}
