//! ABB RAPID modules: `robtarget`, `tooldata` and `wobjdata` declarations, and the targets of
//! `MoveL`, `MoveJ` and `MoveC` (inline or by name) with the tool and work object they use.

use std::collections::HashMap;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use robcal_sdk::{
    ConfigurationReading, ConfigurationRequest, Error, Program, ProgramFormat, ProgramFrame,
    ProgramTarget, Result, TargetId,
};

use crate::text::{check_replacements, error_at, format_number, number_text, splice};

/// Decimals written for positions (mm) and quaternion components.
const POSITION_DECIMALS: usize = 3;
const QUATERNION_DECIMALS: usize = 9;
/// How far from 1 a quaternion's norm may be before it is refused as not a rotation.
const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// The `rapid` program format (see the crate docs).
#[derive(Debug, Clone, Copy, Default)]
pub struct Rapid;

impl ProgramFormat for Rapid {
    fn extensions(&self) -> Result<Vec<String>> {
        Ok(["mod", "modx", "prg"].map(String::from).to_vec())
    }

    fn parse(&self, text: &str) -> Result<Program> {
        Ok(parse(text)?.program)
    }

    fn configurations(
        &self,
        request: &ConfigurationRequest,
    ) -> Result<Vec<Result<ConfigurationReading>>> {
        crate::configuration::read::<crate::confdata::Confdata>(request)
    }

    fn write(&self, text: &str, replacements: &[(TargetId, Isometry3<f64>)]) -> Result<String> {
        let parsed = parse(text)?;
        check_replacements(replacements.iter().map(|(id, _)| *id), parsed.values.len())?;
        let mut edits = Vec::new();
        let written: HashMap<usize, &Isometry3<f64>> =
            replacements.iter().map(|(id, pose)| (*id, pose)).collect();
        for (id, pose) in replacements {
            let target = &parsed.program.targets[*id];
            let old = &parsed.values[*id];
            if let Some(&base) = parsed.offsets.get(id) {
                edits.extend(offsets(text, &parsed, *id, base, pose, written.get(&base))?);
                continue;
            }
            let p = pose.translation.vector;
            for (k, new) in [p.x, p.y, p.z].into_iter().enumerate() {
                let span = target.spans[k];
                let old_text = &text[span.0..span.1];
                edits.push((span, number_text(old_text, old[k], new, POSITION_DECIMALS)));
            }
            // An orientation the compensation left as it was keeps its bytes, whatever
            // precision and normalisation it was written with.
            if pose.rotation.angle_to(&target.pose.rotation) > 1e-12 {
                let mut q = *pose.rotation.quaternion();
                if q.coords.dot(&target.pose.rotation.quaternion().coords) < 0.0 {
                    q = -q;
                }
                for (k, new) in [q.w, q.i, q.j, q.k].into_iter().enumerate() {
                    edits.push((target.spans[3 + k], format_number(new, QUATERNION_DECIMALS)));
                }
            }
        }
        // An Offs target left as it was keeps its pose when its base moves: its offsets take
        // the base's correction back.
        for (&id, base) in &parsed.offsets {
            if !written.contains_key(&id) && written.contains_key(base) {
                let pose = parsed.program.targets[id].pose;
                edits.extend(offsets(text, &parsed, id, *base, &pose, written.get(base))?);
            }
        }
        splice(text, edits)
    }
}

/// The largest turn (rad) an `Offs` target's new pose may have from its base's orientation:
/// its offsets carry a position only.
const OFFSET_TURN_TOLERANCE: f64 = 1e-6;

/// The edits of the offsets of `Offs` target `id` (base robtarget `base`) for its new pose:
/// the offsets from the base as it is written, `new_base` when it is replaced too, so a target
/// used directly and through `Offs` is corrected once.
fn offsets(
    text: &str,
    parsed: &Parsed,
    id: usize,
    base: usize,
    pose: &Isometry3<f64>,
    new_base: Option<&&Isometry3<f64>>,
) -> Result<Vec<(Span, String)>> {
    let target = &parsed.program.targets[id];
    let base_target = &parsed.program.targets[base];
    let turn = pose.rotation.angle_to(&target.pose.rotation);
    if turn > OFFSET_TURN_TOLERANCE {
        return Err(error_at(
            text,
            target.spans[0].0,
            format!(
                "`{}`: the new pose turns {:.6}° from the base's orientation, which Offs \
                 offsets cannot carry",
                target.name,
                turn.to_degrees()
            ),
        ));
    }
    // The base's position as the controller will read it: its written numbers.
    let mut base_position = [0.0; 3];
    for (k, b) in base_position.iter_mut().enumerate() {
        let old = parsed.values[base][k];
        *b = match new_base {
            Some(p) => {
                let span = base_target.spans[k];
                let new = p.translation.vector[k];
                number_text(&text[span.0..span.1], old, new, POSITION_DECIMALS)
                    .parse()
                    .unwrap_or(new)
            }
            None => old,
        };
    }
    let old = &parsed.values[id];
    Ok((0..3)
        .map(|k| {
            let span = target.spans[k];
            let new = pose.translation.vector[k] - base_position[k];
            (
                span,
                number_text(&text[span.0..span.1], old[k], new, POSITION_DECIMALS),
            )
        })
        .collect())
}

/// A parsed module: the program and each target's numbers as written.
struct Parsed {
    program: Program,
    values: Vec<[f64; 7]>,
    /// `Offs` targets: the target's index and its base robtarget's; the target's numbers are
    /// the offsets (dx, dy, dz).
    offsets: HashMap<usize, usize>,
}

/// An `Offs(p, dx, dy, dz)` move target before `p` is looked up.
struct Offset {
    /// The base robtarget's reference, as [`target_reference`] gives it.
    base: String,
    spans: [Span; 3],
    values: [f64; 3],
    line: usize,
    column: usize,
    tool: String,
    work_object: String,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Tok {
    Ident,
    Number,
    Str,
    Assign,
    Punct(char),
}

#[derive(Debug, Clone, Copy)]
struct Token {
    kind: Tok,
    start: usize,
    end: usize,
}

/// Splits `text` into tokens; comments (`!` to the end of the line) are dropped.
fn lex(text: &str) -> Result<Vec<Token>> {
    let bytes = text.as_bytes();
    let mut tokens = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        let start = i;
        let kind = if c.is_ascii_whitespace() {
            i += 1;
            continue;
        } else if c == b'!' {
            while i < bytes.len() && bytes[i] != b'\n' {
                i += 1;
            }
            continue;
        } else if c.is_ascii_alphabetic() || c == b'_' {
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                i += 1;
            }
            Tok::Ident
        } else if c.is_ascii_digit()
            || (c == b'.' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit))
        {
            while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.') {
                i += 1;
            }
            if i < bytes.len() && (bytes[i] == b'e' || bytes[i] == b'E') {
                let mut j = i + 1;
                if j < bytes.len() && (bytes[j] == b'+' || bytes[j] == b'-') {
                    j += 1;
                }
                if j < bytes.len() && bytes[j].is_ascii_digit() {
                    i = j;
                    while i < bytes.len() && bytes[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            Tok::Number
        } else if c == b'"' {
            i += 1;
            loop {
                match bytes.get(i) {
                    None | Some(b'\n') => {
                        return Err(error_at(text, start, "unterminated string (expected `\"`)"));
                    }
                    // `""` and `\"`-free RAPID strings: a doubled quote stays inside.
                    Some(b'"') if bytes.get(i + 1) == Some(&b'"') => i += 2,
                    Some(b'"') => {
                        i += 1;
                        break;
                    }
                    Some(_) => i += 1,
                }
            }
            Tok::Str
        } else if c == b':' && bytes.get(i + 1) == Some(&b'=') {
            i += 2;
            Tok::Assign
        } else {
            let ch = text[i..].chars().next().unwrap_or('?');
            i += ch.len_utf8();
            Tok::Punct(ch)
        };
        tokens.push(Token {
            kind,
            start,
            end: i,
        });
    }
    Ok(tokens)
}

/// A value of a RAPID aggregate: a list, a number (with its sign), or any other single token.
#[derive(Debug, Clone)]
enum Value {
    List {
        items: Vec<Value>,
        start: usize,
        end: usize,
    },
    Number {
        value: f64,
        start: usize,
        end: usize,
    },
    Other {
        start: usize,
        end: usize,
    },
}

impl Value {
    fn start(&self) -> usize {
        match self {
            Value::List { start, .. }
            | Value::Number { start, .. }
            | Value::Other { start, .. } => *start,
        }
    }

    fn end(&self) -> usize {
        match self {
            Value::List { end, .. } | Value::Number { end, .. } | Value::Other { end, .. } => *end,
        }
    }
}

struct Parser<'a> {
    text: &'a str,
    tokens: Vec<Token>,
    i: usize,
}

impl<'a> Parser<'a> {
    fn peek(&self) -> Option<Token> {
        self.tokens.get(self.i).copied()
    }

    fn token_text(&self, t: Token) -> &'a str {
        &self.text[t.start..t.end]
    }

    fn here(&self) -> usize {
        self.peek().map_or(self.text.len(), |t| t.start)
    }

    fn found(&self) -> String {
        match self.peek() {
            None => "the end of the file".into(),
            Some(t) => format!("`{}`", self.token_text(t)),
        }
    }

    fn expected(&self, what: &str) -> Error {
        error_at(
            self.text,
            self.here(),
            format!("expected {what}, found {}", self.found()),
        )
    }

    fn expect_punct(&mut self, c: char) -> Result<()> {
        if self.peek().is_some_and(|t| t.kind == Tok::Punct(c)) {
            self.i += 1;
            Ok(())
        } else {
            Err(self.expected(&format!("`{c}`")))
        }
    }

    fn value(&mut self) -> Result<Value> {
        let Some(t) = self.peek() else {
            return Err(self.expected("a value"));
        };
        match t.kind {
            Tok::Punct('[') => {
                let open = t;
                self.i += 1;
                let mut items = Vec::new();
                if self.peek().is_some_and(|t| t.kind == Tok::Punct(']')) {
                    return Err(self.expected("a value"));
                }
                loop {
                    items.push(self.value()?);
                    match self.peek() {
                        Some(t) if t.kind == Tok::Punct(',') => self.i += 1,
                        Some(t) if t.kind == Tok::Punct(']') => {
                            self.i += 1;
                            return Ok(Value::List {
                                items,
                                start: open.start,
                                end: t.end,
                            });
                        }
                        _ => return Err(self.expected("`,` or `]`")),
                    }
                }
            }
            Tok::Punct(sign @ ('-' | '+')) => {
                self.i += 1;
                match self.peek() {
                    Some(n) if n.kind == Tok::Number => {
                        self.i += 1;
                        let magnitude = self.number(n)?;
                        let value = if sign == '-' { -magnitude } else { magnitude };
                        Ok(Value::Number {
                            value,
                            start: t.start,
                            end: n.end,
                        })
                    }
                    _ => Err(self.expected("a number after the sign")),
                }
            }
            Tok::Number => {
                self.i += 1;
                Ok(Value::Number {
                    value: self.number(t)?,
                    start: t.start,
                    end: t.end,
                })
            }
            Tok::Ident | Tok::Str => {
                self.i += 1;
                Ok(Value::Other {
                    start: t.start,
                    end: t.end,
                })
            }
            _ => Err(self.expected("a value")),
        }
    }

    fn number(&self, t: Token) -> Result<f64> {
        let s = self.token_text(t);
        s.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| error_at(self.text, t.start, format!("`{s}` is not a number")))
    }

    /// Skips to just after the next `;`.
    fn skip_statement(&mut self) {
        while let Some(t) = self.peek() {
            self.i += 1;
            if t.kind == Tok::Punct(';') {
                break;
            }
        }
    }
}

/// A byte range `[start, end)` of the text.
type Span = (usize, usize);

/// A robtarget value: pose, number spans, numbers and configuration text.
struct TargetValue {
    pose: Isometry3<f64>,
    spans: Vec<(usize, usize)>,
    values: [f64; 7],
    configuration: String,
}

fn numbers<const N: usize>(text: &str, value: &Value, what: &str) -> Result<([f64; N], [Span; N])> {
    let Value::List { items, .. } = value else {
        return Err(error_at(
            text,
            value.start(),
            format!("expected {what} (a list of {N} numbers)"),
        ));
    };
    if items.len() != N {
        return Err(error_at(
            text,
            value.start(),
            format!("expected {what} of {N} numbers, found {}", items.len()),
        ));
    }
    let mut values = [0.0; N];
    let mut spans = [(0, 0); N];
    for (k, item) in items.iter().enumerate() {
        match item {
            Value::Number { value, start, end } => {
                values[k] = *value;
                spans[k] = (*start, *end);
            }
            other => {
                return Err(error_at(
                    text,
                    other.start(),
                    format!("expected a number in {what}"),
                ));
            }
        }
    }
    Ok((values, spans))
}

fn list<'v>(text: &str, value: &'v Value, len: usize, what: &str) -> Result<&'v [Value]> {
    match value {
        Value::List { items, .. } if items.len() == len => Ok(items),
        Value::List { items, .. } => Err(error_at(
            text,
            value.start(),
            format!("expected {what} of {len} items, found {}", items.len()),
        )),
        _ => Err(error_at(
            text,
            value.start(),
            format!("expected {what} (a list of {len} items)"),
        )),
    }
}

/// `[[x, y, z], [q1, q2, q3, q4]]` (a `pose`) from its two items.
fn pose(
    text: &str,
    position: &Value,
    orientation: &Value,
) -> Result<(Isometry3<f64>, [f64; 7], Vec<Span>)> {
    let (p, p_spans) = numbers::<3>(text, position, "the position [x, y, z] (mm)")?;
    let (q, q_spans) = numbers::<4>(text, orientation, "the orientation [q1, q2, q3, q4]")?;
    let quaternion = Quaternion::new(q[0], q[1], q[2], q[3]);
    let norm = quaternion.norm();
    if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(error_at(
            text,
            orientation.start(),
            format!("the orientation quaternion has norm {norm:.6}, expected a unit quaternion"),
        ));
    }
    let pose = Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_quaternion(quaternion),
    );
    let values = [p[0], p[1], p[2], q[0], q[1], q[2], q[3]];
    Ok((pose, values, p_spans.into_iter().chain(q_spans).collect()))
}

fn robtarget(text: &str, value: &Value) -> Result<TargetValue> {
    let what = "a robtarget [[x,y,z],[q1,q2,q3,q4],[cf1,cf4,cf6,cfx],[eax_a,..,eax_f]]";
    let items = list(text, value, 4, what)?;
    let (pose, values, spans) = pose(text, &items[0], &items[1])?;
    list(text, &items[2], 4, "the configuration [cf1, cf4, cf6, cfx]")?;
    list(text, &items[3], 6, "the external axes [eax_a, .., eax_f]")?;
    let configuration = text[items[2].start()..items[3].end()].to_owned();
    Ok(TargetValue {
        pose,
        spans,
        values,
        configuration,
    })
}

/// `tooldata` `[robhold, [[x,y,z],[q]], tload]`: the TCP frame on the flange.
fn tooldata(text: &str, value: &Value) -> Result<Isometry3<f64>> {
    let items = list(text, value, 3, "a tooldata [robhold, tframe, tload]")?;
    let frame = list(text, &items[1], 2, "the tframe [[x,y,z],[q1,q2,q3,q4]]")?;
    Ok(pose(text, &frame[0], &frame[1])?.0)
}

/// `wobjdata` `[robhold, ufprog, ufmec, uframe, oframe]`: the object frame uframe · oframe.
fn wobjdata(text: &str, value: &Value) -> Result<Isometry3<f64>> {
    let items = list(
        text,
        value,
        5,
        "a wobjdata [robhold, ufprog, ufmec, uframe, oframe]",
    )?;
    let user = list(text, &items[3], 2, "the uframe [[x,y,z],[q1,q2,q3,q4]]")?;
    let object = list(text, &items[4], 2, "the oframe [[x,y,z],[q1,q2,q3,q4]]")?;
    Ok(pose(text, &user[0], &user[1])?.0 * pose(text, &object[0], &object[1])?.0)
}

/// A use of a named robtarget by a move: tool, work object, and where.
struct Use {
    tool: String,
    work_object: String,
    offset: usize,
}

fn parse(text: &str) -> Result<Parsed> {
    let mut parser = Parser {
        text,
        tokens: lex(text)?,
        i: 0,
    };
    let mut program = Program::default();
    let mut values = Vec::new();
    // Declared robtargets by lower-case name (RAPID names are case-insensitive): target index.
    let mut declared: HashMap<String, usize> = HashMap::new();
    let mut uses: HashMap<String, Vec<Use>> = HashMap::new();
    let mut pending: Vec<Offset> = Vec::new();

    while let Some(t) = parser.peek() {
        let word = parser.token_text(t);
        if t.kind == Tok::Ident
            && ["CONST", "PERS", "VAR"]
                .iter()
                .any(|w| word.eq_ignore_ascii_case(w))
        {
            declaration(&mut parser, &mut program, &mut values, &mut declared)?;
        } else if t.kind == Tok::Ident
            && ["MoveL", "MoveJ", "MoveC"]
                .iter()
                .any(|w| word.eq_ignore_ascii_case(w))
        {
            instruction(
                &mut parser,
                &mut program,
                &mut values,
                &mut uses,
                &mut pending,
            )?;
        } else {
            parser.i += 1;
        }
    }

    // A named target takes the tool and work object of the moves that use it; one value
    // cannot be compensated for two of them.
    // `p{i}` stands for every element of `p`.
    let mut by_target: HashMap<usize, Vec<&Use>> = HashMap::new();
    for (name, uses) in &uses {
        let indices: Vec<usize> = match name.strip_suffix("{}") {
            Some(array) => {
                let prefix = format!("{array}{{");
                declared
                    .iter()
                    .filter(|(k, _)| k.starts_with(&prefix))
                    .map(|(_, &i)| i)
                    .collect()
            }
            None => declared.get(name).copied().into_iter().collect(),
        };
        for index in indices {
            by_target.entry(index).or_default().extend(uses);
        }
    }
    let mut by_target: Vec<(usize, Vec<&Use>)> = by_target.into_iter().collect();
    // The first conflict in file order is the one reported.
    by_target.sort_by_key(|(index, _)| *index);
    for (index, uses) in &mut by_target {
        let index = *index;
        uses.sort_by_key(|u| u.offset);
        let first = uses[0];
        if let Some(other) = uses.iter().find(|u| {
            !u.tool.eq_ignore_ascii_case(&first.tool)
                || !u.work_object.eq_ignore_ascii_case(&first.work_object)
        }) {
            let target = &program.targets[index];
            let at = |u: &Use| crate::text::line_column(text, u.offset).0;
            return Err(Error::Invalid(format!(
                "{}:{}: robtarget `{}` is used with tool `{}` and work object `{}` (line {}) \
                 and with tool `{}` and work object `{}` (line {}); one value cannot be \
                 compensated for both (declare one robtarget per tool and work object)",
                target.line,
                target.column,
                target.name,
                first.tool,
                first.work_object,
                at(first),
                other.tool,
                other.work_object,
                at(other)
            )));
        }
        let target = &mut program.targets[index];
        target.tool = Some(first.tool.clone());
        target.work_object = Some(first.work_object.clone());
    }

    // An `Offs` of a declared robtarget is a target of its own, whose numbers are the offsets;
    // one of anything else (a routine's parameter) is not read.
    let mut offsets = HashMap::new();
    for offset in pending {
        let Some(&base) = declared.get(&offset.base) else {
            continue;
        };
        let b = &program.targets[base];
        let d = offset.values;
        let target = ProgramTarget {
            name: format!("Offs({})", b.name),
            line: offset.line,
            column: offset.column,
            spans: offset.spans.to_vec(),
            // Offs adds the offsets in the work object's frame, the orientation is p's.
            pose: Translation3::new(d[0], d[1], d[2]) * b.pose,
            configuration: b.configuration.clone(),
            tool: Some(offset.tool),
            work_object: Some(offset.work_object),
        };
        offsets.insert(program.targets.len(), base);
        program.targets.push(target);
        values.push([d[0], d[1], d[2], 0.0, 0.0, 0.0, 0.0]);
    }

    // Targets in file order.
    let mut order: Vec<usize> = (0..program.targets.len()).collect();
    order.sort_by_key(|&i| program.targets[i].spans[0].0);
    let mut new_index = vec![0; order.len()];
    for (new, &old) in order.iter().enumerate() {
        new_index[old] = new;
    }
    let mut targets: Vec<Option<ProgramTarget>> = program.targets.into_iter().map(Some).collect();
    program.targets = order.iter().filter_map(|&i| targets[i].take()).collect();
    let values = order.iter().map(|&i| values[i]).collect();
    let offsets = offsets
        .into_iter()
        .map(|(target, base)| (new_index[target], new_index[base]))
        .collect();
    crate::frames::add_predefined(&mut program);
    Ok(Parsed {
        program,
        values,
        offsets,
    })
}

/// `CONST|PERS|VAR type name [:= value];` — robtarget, tooldata and wobjdata are read, other
/// types skipped.
fn declaration(
    parser: &mut Parser<'_>,
    program: &mut Program,
    values: &mut Vec<[f64; 7]>,
    declared: &mut HashMap<String, usize>,
) -> Result<()> {
    let text = parser.text;
    let storage = parser.i;
    let (Some(ty), Some(name)) = (
        parser.tokens.get(storage + 1).copied(),
        parser.tokens.get(storage + 2).copied(),
    ) else {
        parser.i += 1;
        return Ok(());
    };
    let ty_text = parser.token_text(ty).to_ascii_lowercase();
    let kind = match ty_text.as_str() {
        "robtarget" | "tooldata" | "wobjdata" if ty.kind == Tok::Ident => ty_text,
        // Another type, or a `VAR` parameter of a routine.
        _ => {
            parser.i += 1;
            return Ok(());
        }
    };
    if name.kind != Tok::Ident {
        // `PROC p(VAR robtarget …)`-like use without a name: not a declaration.
        parser.i += 1;
        return Ok(());
    }
    parser.i = storage + 3;
    let name_text = parser.token_text(name).to_owned();
    match parser.peek() {
        Some(t) if t.kind == Tok::Punct('{') => {
            if kind == "robtarget" {
                return robtarget_array(parser, program, values, declared, name_text);
            }
            parser.skip_statement();
            return Ok(());
        }
        Some(t) if t.kind == Tok::Punct(';') => {
            parser.i += 1;
            return Ok(());
        }
        // A routine parameter (`VAR robtarget p)` or `, …`).
        Some(t) if t.kind != Tok::Assign => {
            return Ok(());
        }
        None => return Err(parser.expected("`:=` or `;`")),
        Some(_) => parser.i += 1,
    }
    let value_start = parser.here();
    let value = parser.value()?;
    parser.expect_punct(';')?;
    let context = |e: Error| match e {
        Error::Invalid(m) => Error::Invalid(format!("{m} (in {kind} `{name_text}`)")),
        other => other,
    };
    let (line, column) = crate::text::line_column(text, value_start);
    match kind.as_str() {
        "robtarget" => {
            let target = robtarget(text, &value).map_err(context)?;
            declared.insert(name_text.to_ascii_lowercase(), program.targets.len());
            program.targets.push(ProgramTarget {
                name: name_text,
                line,
                column,
                spans: target.spans,
                pose: target.pose,
                configuration: target.configuration,
                tool: None,
                work_object: None,
            });
            values.push(target.values);
        }
        "tooldata" => program.tools.push(ProgramFrame {
            pose: tooldata(text, &value).map_err(context)?,
            name: name_text,
            line,
        }),
        _ => program.work_objects.push(ProgramFrame {
            pose: wobjdata(text, &value).map_err(context)?,
            name: name_text,
            line,
        }),
    }
    Ok(())
}

/// `robtarget name{n} [:= [robtarget, …]];` after the name: each element is a target named
/// `name{k}` (k from 1, as RAPID indexes), declared as `name{k}`.
fn robtarget_array(
    parser: &mut Parser<'_>,
    program: &mut Program,
    values: &mut Vec<[f64; 7]>,
    declared: &mut HashMap<String, usize>,
    name: String,
) -> Result<()> {
    let text = parser.text;
    parser.expect_punct('{')?;
    let size = match parser.peek() {
        Some(t) if t.kind == Tok::Number => {
            parser.i += 1;
            parser
                .token_text(t)
                .parse::<usize>()
                .ok()
                .filter(|&n| n > 0)
                .ok_or_else(|| {
                    error_at(
                        text,
                        t.start,
                        format!(
                            "robtarget array `{name}`: expected its size, a whole number above 0"
                        ),
                    )
                })?
        }
        _ => {
            return Err(parser.expected(&format!(
                "the size of robtarget array `{name}` (a number; arrays of more than one \
                 dimension are not read)"
            )));
        }
    };
    if parser.peek().is_some_and(|t| t.kind == Tok::Punct(',')) {
        return Err(parser.expected(&format!(
            "`}}`: robtarget array `{name}` has more than one dimension, which is not read"
        )));
    }
    parser.expect_punct('}')?;
    match parser.peek() {
        Some(t) if t.kind == Tok::Punct(';') => {
            parser.i += 1;
            return Ok(());
        }
        Some(t) if t.kind == Tok::Assign => parser.i += 1,
        _ => return Err(parser.expected("`:=` or `;`")),
    }
    let value = parser.value()?;
    parser.expect_punct(';')?;
    let elements = match &value {
        Value::List { items, .. } if items.len() == size => items,
        Value::List { items, .. } => {
            return Err(error_at(
                text,
                value.start(),
                format!(
                    "robtarget array `{name}{{{size}}}` has {} elements, expected {size}",
                    items.len()
                ),
            ));
        }
        _ => {
            return Err(error_at(
                text,
                value.start(),
                format!("expected the {size} robtargets of array `{name}` in `[…]`"),
            ));
        }
    };
    for (k, element) in elements.iter().enumerate() {
        let element_name = format!("{name}{{{}}}", k + 1);
        let target = robtarget(text, element).map_err(|e| match e {
            Error::Invalid(m) => Error::Invalid(format!("{m} (in robtarget `{element_name}`)")),
            other => other,
        })?;
        let (line, column) = crate::text::line_column(text, element.start());
        declared.insert(element_name.to_ascii_lowercase(), program.targets.len());
        program.targets.push(ProgramTarget {
            name: element_name,
            line,
            column,
            spans: target.spans,
            pose: target.pose,
            configuration: target.configuration,
            tool: None,
            work_object: None,
        });
        values.push(target.values);
    }
    Ok(())
}

/// The name a move's target argument (tokens `a..b`) refers to: `p` or `p{3}` (lower case),
/// or `p{}` for an element chosen at run time (`p{i}`), which stands for every element.
fn target_reference(parser: &Parser<'_>, a: usize, b: usize) -> Option<String> {
    let tokens = &parser.tokens;
    let first = tokens[a];
    if first.kind != Tok::Ident {
        return None;
    }
    let name = parser.token_text(first).to_ascii_lowercase();
    // Where the reference ends: before `b` or an optional argument (`\ID:=…`).
    let ends = |at: usize| at == b || tokens.get(at).is_some_and(|t| t.kind == Tok::Punct('\\'));
    if ends(a + 1) {
        return Some(name);
    }
    if tokens[a + 1].kind != Tok::Punct('{') {
        return None;
    }
    let close = (a + 2..b).find(|&i| tokens[i].kind == Tok::Punct('}'))?;
    if !ends(close + 1) {
        return None;
    }
    let index = &tokens[a + 2..close];
    match index {
        [t] if t.kind == Tok::Number => {
            let k: usize = parser.token_text(*t).parse().ok()?;
            Some(format!("{name}{{{k}}}"))
        }
        _ => Some(format!("{name}{{}}")),
    }
}

/// `Offs(p, dx, dy, dz)` in tokens `a..b` with a named `p` (or `p{k}`) and number offsets
/// (mm): `p`'s reference and each offset with its span.
fn offs(parser: &mut Parser<'_>, a: usize, b: usize) -> Option<(String, [(f64, Span); 3])> {
    let tokens = &parser.tokens;
    if tokens.get(a + 1)?.kind != Tok::Punct('(') {
        return None;
    }
    // The argument pieces up to the matching `)`.
    let mut pieces = Vec::new();
    let mut depth = 0i32;
    let mut start = a + 2;
    let mut close = None;
    for (i, token) in tokens.iter().enumerate().take(b).skip(a + 1) {
        match token.kind {
            Tok::Punct('(' | '[' | '{') => depth += 1,
            Tok::Punct(')' | ']' | '}') => {
                depth -= 1;
                if depth == 0 {
                    pieces.push((start, i));
                    close = Some(i);
                    break;
                }
            }
            Tok::Punct(',') if depth == 1 => {
                pieces.push((start, i));
                start = i + 1;
            }
            _ => {}
        }
    }
    let close = close?;
    if close + 1 != b && tokens[close + 1].kind != Tok::Punct('\\') {
        return None;
    }
    let [base, dx, dy, dz] = pieces[..] else {
        return None;
    };
    let reference = target_reference(parser, base.0, base.1).filter(|r| !r.ends_with("{}"))?;
    let saved = parser.i;
    let mut numbers = [(0.0, (0, 0)); 3];
    for (k, (from, to)) in [dx, dy, dz].into_iter().enumerate() {
        parser.i = from;
        let value = parser.value();
        let consumed = parser.i;
        match value {
            Ok(Value::Number { value, start, end }) if consumed == to => {
                numbers[k] = (value, (start, end));
            }
            _ => {
                parser.i = saved;
                return None;
            }
        }
    }
    parser.i = saved;
    Some((reference, numbers))
}

/// `MoveL|MoveJ ToPoint, Speed, Zone, Tool [\WObj:=…];` and `MoveC CirPoint, ToPoint, …`.
fn instruction(
    parser: &mut Parser<'_>,
    program: &mut Program,
    values: &mut Vec<[f64; 7]>,
    uses: &mut HashMap<String, Vec<Use>>,
    offsets: &mut Vec<Offset>,
) -> Result<()> {
    let text = parser.text;
    let head_at = parser.i;
    let head = parser.tokens[head_at];
    let name = parser.token_text(head).to_owned();
    let circular = name.eq_ignore_ascii_case("MoveC");
    parser.i += 1;

    // Split the arguments at top-level commas, up to the `;`.
    let mut pieces: Vec<(usize, usize)> = Vec::new();
    let mut piece_start = parser.i;
    let mut depth = 0i32;
    loop {
        let Some(t) = parser.peek() else {
            return Err(error_at(
                text,
                head.start,
                format!("`{name}` is not ended by `;`"),
            ));
        };
        match t.kind {
            Tok::Punct('[' | '(' | '{') => depth += 1,
            Tok::Punct(']' | ')' | '}') => depth -= 1,
            Tok::Punct(',') if depth == 0 => {
                pieces.push((piece_start, parser.i));
                piece_start = parser.i + 1;
            }
            Tok::Punct(';') if depth <= 0 => {
                pieces.push((piece_start, parser.i));
                break;
            }
            _ => {}
        }
        parser.i += 1;
    }
    let end = parser.i;
    parser.i += 1;

    // Optional arguments (`\Conc`, `\ID:=…`) stand alone; `v100 \T:=5` keeps its positional part.
    let positional: Vec<(usize, usize)> = pieces
        .into_iter()
        .filter(|&(a, b)| a < b && parser.tokens[a].kind != Tok::Punct('\\'))
        .collect();
    let target_count = if circular { 2 } else { 1 };
    let tool_index = target_count + 2;
    let Some(&(tool_at, _)) = positional.get(tool_index) else {
        return Err(error_at(
            text,
            head.start,
            format!(
                "`{name}`: expected {} then speed, zone and tool, found {} arguments",
                if circular {
                    "CirPoint, ToPoint"
                } else {
                    "ToPoint"
                },
                positional.len()
            ),
        ));
    };
    let tool_token = parser.tokens[tool_at];
    if tool_token.kind != Tok::Ident {
        return Err(error_at(
            text,
            tool_token.start,
            format!("`{name}`: expected the tool's name"),
        ));
    }
    let tool = parser.token_text(tool_token).to_owned();
    let mut work_object = crate::frames::ROBOT_BASE.to_owned();
    let body = &parser.tokens[head_at..end];
    for w in body.windows(4) {
        if w[0].kind == Tok::Punct('\\')
            && parser.token_text(w[1]).eq_ignore_ascii_case("WObj")
            && w[2].kind == Tok::Assign
            && w[3].kind == Tok::Ident
        {
            work_object = parser.token_text(w[3]).to_owned();
        }
    }

    for &(a, b) in &positional[..target_count] {
        let first = parser.tokens[a];
        match first.kind {
            Tok::Punct('[') => {
                let saved = parser.i;
                parser.i = a;
                let value = parser.value()?;
                let after = parser.i;
                parser.i = saved;
                if after < b && parser.tokens[after].kind != Tok::Punct('\\') {
                    let t = parser.tokens[after];
                    return Err(error_at(
                        text,
                        t.start,
                        format!("`{name}`: expected `,` after the target"),
                    ));
                }
                let target = robtarget(text, &value).map_err(|e| match e {
                    Error::Invalid(m) => Error::Invalid(format!("{m} (in `{name}`)")),
                    other => other,
                })?;
                let (line, column) = crate::text::line_column(text, first.start);
                program.targets.push(ProgramTarget {
                    name: name.clone(),
                    line,
                    column,
                    spans: target.spans,
                    pose: target.pose,
                    configuration: target.configuration,
                    tool: Some(tool.clone()),
                    work_object: Some(work_object.clone()),
                });
                values.push(target.values);
            }
            // A named robtarget or array element (alone, or with its optional `\ID`-like
            // arguments).
            Tok::Ident if let Some(reference) = target_reference(parser, a, b) => {
                uses.entry(reference).or_default().push(Use {
                    tool: tool.clone(),
                    work_object: work_object.clone(),
                    offset: first.start,
                });
            }
            Tok::Ident if parser.token_text(first).eq_ignore_ascii_case("Offs") => {
                if let Some((base, numbers)) = offs(parser, a, b) {
                    let (line, column) = crate::text::line_column(text, first.start);
                    offsets.push(Offset {
                        base,
                        spans: numbers.map(|(_, span)| span),
                        values: numbers.map(|(value, _)| value),
                        line,
                        column,
                        tool: tool.clone(),
                        work_object: work_object.clone(),
                    });
                }
            }
            // Another expression (`RelTool(…)`, an `Offs` of variables): not a target.
            _ => {}
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODULE: &str = "MODULE M\n  ! a comment with MoveL p1, v1, z1, tool0;\n  PERS tooldata tGun:=[TRUE,[[0,0,200],[1,0,0,0]],[1,[0,0,1],[1,0,0,0],0,0,0]];\n  TASK PERS wobjdata wTable := [FALSE, TRUE, \"\", [[100, 0, 0], [1, 0, 0, 0]], [[0, 50, 0], [0.70710678, 0, 0, 0.70710678]]];\n  CONST robtarget p10:=[[1000,-20.5,1200],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];\n  VAR num n := 3;\n  PROC main()\n    MoveJ p10, v1000, z50, tGun\\WObj:=wTable;\n    MoveL [[900, 0, 1100], [0, 0.7071068, 0.7071068, 0], [0, -1, 0, 1], [9E+09, 9E+09, 9E+09, 9E+09, 9E+09, 9E+09]], v100 \\T:=3, fine, tool0;\n    MoveL Offs(p10, 0, 0, 50), v100, fine, tGun\\WObj:=wTable;\n  ENDPROC\nENDMODULE\n";

    #[test]
    fn reads_declared_and_inline_targets_with_their_frames() {
        let program = Rapid.parse(MODULE).unwrap();
        assert_eq!(program.targets.len(), 3);
        let p10 = &program.targets[0];
        assert_eq!(p10.name, "p10");
        assert_eq!(p10.line, 5);
        assert_eq!(p10.tool.as_deref(), Some("tGun"));
        assert_eq!(p10.work_object.as_deref(), Some("wTable"));
        assert_eq!(p10.pose.translation.vector.y, -20.5);
        assert_eq!(&MODULE[p10.spans[1].0..p10.spans[1].1], "-20.5");
        assert_eq!(p10.configuration, "[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]");
        let inline = &program.targets[1];
        assert_eq!(inline.name, "MoveL");
        assert_eq!(inline.line, 9);
        assert_eq!(inline.tool.as_deref(), Some("tool0"));
        assert_eq!(inline.work_object.as_deref(), Some("wobj0"));
        // Offs(p10, 0, 0, 50): p10 50 mm up in wTable, its numbers the offsets.
        let offs = &program.targets[2];
        assert_eq!(offs.name, "Offs(p10)");
        assert_eq!((offs.line, offs.column), (10, 11));
        assert_eq!(offs.spans.len(), 3);
        assert_eq!(&MODULE[offs.spans[2].0..offs.spans[2].1], "50");
        assert_eq!(offs.pose.translation.vector.z, 1250.0);
        assert_eq!(offs.pose.rotation, p10.pose.rotation);
        assert_eq!(offs.configuration, p10.configuration);
        assert_eq!(offs.tool.as_deref(), Some("tGun"));
        assert_eq!(offs.work_object.as_deref(), Some("wTable"));
        assert_eq!(program.tools[0].pose.translation.vector.z, 200.0);
        let w = program.work_objects[0].pose;
        assert!((w.translation.vector - nalgebra::Vector3::new(50.0, 0.0, 0.0)).norm() > 1.0);
        // uframe · oframe: the object's 50 mm in y is turned 90° about z by nothing (uframe has
        // no rotation), so it lands at (100, 50, 0).
        assert!((w.translation.vector - nalgebra::Vector3::new(100.0, 50.0, 0.0)).norm() < 1e-9);
    }

    #[test]
    fn writes_only_the_number_spans() {
        let program = Rapid.parse(MODULE).unwrap();
        let mut moved = program.targets[0].pose;
        moved.translation.vector.x += 0.25;
        let out = Rapid.write(MODULE, &[(0, moved)]).unwrap();
        // Offs(p10, …) is not replaced, so it keeps its pose: its offset takes p10's change back.
        let expected = MODULE.replacen("[[1000,", "[[1000.25,", 1).replacen(
            "Offs(p10, 0,",
            "Offs(p10, -0.25,",
            1,
        );
        assert_eq!(out, expected);
        let again = Rapid.parse(&out).unwrap();
        assert_eq!(again.targets[0].pose.translation.vector.x, 1000.25);
        // A new orientation is written with the quaternion's sign kept.
        let turned = Isometry3::from_parts(
            program.targets[1].pose.translation,
            program.targets[1].pose.rotation * UnitQuaternion::from_euler_angles(0.0, 0.0, 0.01),
        );
        let out = Rapid.write(MODULE, &[(1, turned)]).unwrap();
        let back = Rapid.parse(&out).unwrap().targets[1].pose;
        assert!(back.rotation.angle_to(&turned.rotation) < 1e-8);
    }

    #[test]
    fn malformed_targets_name_line_column_and_what_was_expected() {
        let cases = [
            (
                "CONST robtarget p:=[[1,2],[1,0,0,0],[0,0,0,0],[0,0,0,0,0,0]];",
                "1:21: expected the position [x, y, z] (mm) of 3 numbers, found 2 (in robtarget `p`)",
            ),
            (
                "CONST robtarget p:=[[1,2,x],[1,0,0,0],[0,0,0,0],[0,0,0,0,0,0]];",
                "1:26: expected a number in the position",
            ),
            (
                "CONST robtarget p:=[[1,2,3],[2,0,0,0],[0,0,0,0],[0,0,0,0,0,0]];",
                "1:29: the orientation quaternion has norm 2.000000",
            ),
            (
                "CONST robtarget p:=[[1,2,3],[1,0,0,0],[0,0,0,0]];",
                "1:20: expected a robtarget",
            ),
            (
                "CONST robtarget p:=[[1,2,3],[1,0,0,0],[0,0,0,0],[0,0,0,0,0,0]]",
                "expected `;`, found the end of the file",
            ),
            (
                "\n  MoveL [[1,2,3],[1,0,0,0],[0,0,0,0],[0,0,0,0,0,0]], v100, fine;",
                "2:3: `MoveL`: expected ToPoint then speed, zone and tool, found 3 arguments",
            ),
            (
                "CONST robtarget p{2}:=[[[1,2,3],[1,0,0,0],[0,0,0,0],[0,0,0,0,0,0]]];",
                "1:23: robtarget array `p{2}` has 1 elements, expected 2",
            ),
            (
                "CONST robtarget p{2,2}:=[];",
                "1:20: expected `}`: robtarget array `p` has more than one dimension",
            ),
            (
                "CONST robtarget p{0}:=[];",
                "1:19: robtarget array `p`: expected its size",
            ),
            (
                "CONST robtarget p{2}:=[[[1,2,3],[1,0,0,0],[0,0,0,0],[0,0,0,0,0,0]],[[1,2],[1,0,0,0],[0,0,0,0],[0,0,0,0,0,0]]];",
                "1:69: expected the position [x, y, z] (mm) of 3 numbers, found 2 (in robtarget `p{2}`)",
            ),
            (
                "CONST robtarget p{2}:=[[[1,2,3],[1,0,0,0],[0,0,0,0],[0,0,0,0,0,0]],[[1,2,3],[1,0,0,0],[0,0,0,0],[0,0,0,0,0,0]]];\nMoveL p{2}, v1, z1, t1;\nFOR i FROM 1 TO 2 DO\n  MoveL p{i}, v1, z1, t2;\nENDFOR",
                "1:68: robtarget `p{2}` is used with tool `t1` and work object `wobj0` (line 2) and with tool `t2`",
            ),
            ("VAR string s := \"open", "1:17: unterminated string"),
            (
                "CONST robtarget p:=[[1,2,3],[1,0,0,0],[0,0,0,0],[0,0,0,0,0,0]];\nMoveL p, v1, z1, t1;\nMoveL p, v1, z1, t2;",
                "1:20: robtarget `p` is used with tool `t1` and work object `wobj0` (line 2) and with tool `t2`",
            ),
        ];
        for (text, expected) in cases {
            let err = Rapid.parse(text).unwrap_err().to_string();
            assert!(err.contains(expected), "{text}\n{err}");
        }
    }

    const ARRAY: &str = "MODULE A\n  PERS robtarget path{3} := [\n    [[1000, 0, 1200], [0, 0, 1, 0], [0, 0, 0, 0], [9E9, 9E9, 9E9, 9E9, 9E9, 9E9]],\n    [[1010,10,1190],[0,0,1,0],[0,0,-1,0],[9E9,9E9,9E9,9E9,9E9,9E9]], ! second\n    [[1020, 20, 1180], [0, 0, 1, 0], [0, 0, 0, 1], [9E9, 9E9, 9E9, 9E9, 9E9, 9E9]]];\n  VAR robtarget spare{2};\n  PROC main()\n    MoveL path{1}, v100, fine, tGun\\WObj:=wTable;\n    FOR i FROM 2 TO 3 DO\n      MoveL path{i}, v100, z10, tGun\\WObj:=wTable;\n    ENDFOR\n  ENDPROC\nENDMODULE\n";

    #[test]
    fn array_elements_are_targets_named_by_index_with_the_frames_of_their_moves() {
        let program = Rapid.parse(ARRAY).unwrap();
        let names: Vec<&str> = program.targets.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names, ["path{1}", "path{2}", "path{3}"]);
        let lines: Vec<usize> = program.targets.iter().map(|t| t.line).collect();
        assert_eq!(lines, [3, 4, 5]);
        assert_eq!(
            program.targets[1].configuration,
            "[0,0,-1,0],[9E9,9E9,9E9,9E9,9E9,9E9]"
        );
        assert_eq!(program.targets[2].pose.translation.vector.z, 1180.0);
        for t in &program.targets {
            assert_eq!(t.tool.as_deref(), Some("tGun"));
            assert_eq!(t.work_object.as_deref(), Some("wTable"));
        }

        let mut moved = program.targets[1].pose;
        moved.translation.vector.y -= 0.5;
        let out = Rapid.write(ARRAY, &[(1, moved)]).unwrap();
        assert_eq!(out, ARRAY.replacen("[[1010,10,", "[[1010,9.5,", 1));
        assert_eq!(Rapid.parse(&out).unwrap().targets[1].pose, moved);
    }

    #[test]
    fn offs_offsets_are_written_from_the_base_as_it_is_written() {
        let program = Rapid.parse(MODULE).unwrap();
        let (p10, offs) = (program.targets[0].pose, program.targets[2].pose);
        let shifted =
            |pose: Isometry3<f64>, d: [f64; 3]| Translation3::new(d[0], d[1], d[2]) * pose;
        // Left as it is while p10 moves: the offsets take p10's correction back.
        let out = Rapid
            .write(MODULE, &[(0, shifted(p10, [0.25, 0.0, -1.0]))])
            .unwrap();
        let expected = MODULE
            .replacen("[[1000,-20.5,1200]", "[[1000.25,-20.5,1199]", 1)
            .replacen("Offs(p10, 0, 0, 50)", "Offs(p10, -0.25, 0, 51)", 1);
        assert_eq!(out, expected);
        // Alone: the offsets take the whole correction.
        let out = Rapid
            .write(MODULE, &[(2, shifted(offs, [0.2, -0.1, 0.0]))])
            .unwrap();
        assert_eq!(
            out,
            MODULE.replacen("Offs(p10, 0, 0, 50)", "Offs(p10, 0.2, -0.1, 50)", 1)
        );
        // With p10 corrected too, the offsets take what is left once p10's new numbers are
        // written (rounded to 3 decimals), so the Offs target is not corrected twice.
        let out = Rapid
            .write(
                MODULE,
                &[
                    (0, shifted(p10, [0.25, 0.0, 0.12345])),
                    (2, shifted(offs, [0.2, -0.1, 0.0])),
                ],
            )
            .unwrap();
        let expected = MODULE
            .replacen("[[1000,-20.5,1200]", "[[1000.25,-20.5,1200.123]", 1)
            .replacen("Offs(p10, 0, 0, 50)", "Offs(p10, -0.05, -0.1, 49.877)", 1);
        assert_eq!(out, expected);
        let back = Rapid.parse(&out).unwrap().targets[2].pose;
        let want = shifted(offs, [0.2, -0.1, 0.0]).translation.vector;
        assert!((back.translation.vector - want).norm() < 1e-9);
        // A turn cannot be written into offsets.
        let turned = Isometry3::from_parts(
            offs.translation,
            offs.rotation * UnitQuaternion::from_euler_angles(0.0, 0.0, 1e-3),
        );
        let err = Rapid.write(MODULE, &[(2, turned)]).unwrap_err().to_string();
        assert!(
            err.contains("10:21: `Offs(p10)`: the new pose turns 0.057296°"),
            "{err}"
        );
    }

    #[test]
    fn offs_of_what_is_not_a_declared_robtarget_is_not_a_target() {
        let text = "PROC f(robtarget p)\n  MoveL Offs(p, 0, 0, 10), v100, fine, tool0;\n  MoveL Offs(p10, 0, n, 10), v100, fine, tool0;\nENDPROC\nCONST robtarget p10:=[[1,2,3],[1,0,0,0],[0,0,0,0],[0,0,0,0,0,0]];";
        let program = Rapid.parse(text).unwrap();
        let names: Vec<&str> = program.targets.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names, ["p10"]);
    }

    #[test]
    fn bad_replacements_are_refused() {
        assert!(Rapid.write(MODULE, &[(3, Isometry3::identity())]).is_err());
        let twice = [(0, Isometry3::identity()), (0, Isometry3::identity())];
        assert!(Rapid.write(MODULE, &twice).is_err());
    }
}
