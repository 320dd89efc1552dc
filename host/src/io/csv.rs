//! Reading CSV input files with one error convention: `file:line:column: message`, where
//! `column` is the 1-based number of the field in the row and the message names the field by
//! its header (`` `y` is `abc`, expected a number (mm)``).
//!
//! Every CSV the host reads (measurements, joints, targets) goes through [`CsvTable`]: headers
//! are trimmed, lines starting with `#` are comments, and rows must have as many fields as the
//! header.

use std::io::Read;
use std::path::Path;

use anyhow::{Context, bail};

/// A CSV file read whole: its header and its data rows with their line numbers.
#[derive(Debug, Clone)]
pub struct CsvTable {
    source: String,
    header: Vec<String>,
    rows: Vec<(u64, csv::StringRecord)>,
    /// Rows that are not CSV records like the header's (wrong field count, bad UTF-8):
    /// `(line, message)`, the message located as `file:line: …`.
    malformed: Vec<(u64, String)>,
}

/// A problem with one field of one row, located as `file:line:column`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldError(pub String);

impl std::fmt::Display for FieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for FieldError {}

impl CsvTable {
    /// Reads `path`; `what` names the kind of file in the open error ("measurement file").
    pub fn read(path: &Path, what: &str) -> anyhow::Result<Self> {
        let bytes = super::limits::read_bounded(path, what)?;
        Self::from_bytes(bytes, &path.display().to_string())
    }

    /// [`CsvTable::read`], failing on the first malformed row.
    pub fn read_well_formed(path: &Path, what: &str) -> anyhow::Result<Self> {
        Self::read(path, what)?.well_formed()
    }

    /// Reads CSV from any reader; `source` names it in errors.
    pub fn from_reader(reader: impl Read, source: &str) -> anyhow::Result<Self> {
        Self::from_bytes(super::limits::read_bounded_from(reader, source)?, source)
    }

    fn from_bytes(bytes: Vec<u8>, source: &str) -> anyhow::Result<Self> {
        // The reader's own line count skips comment lines; count from byte offsets instead.
        let line_starts: Vec<u64> = std::iter::once(0)
            .chain(
                bytes
                    .iter()
                    .enumerate()
                    .filter(|(_, b)| **b == b'\n')
                    .map(|(i, _)| i as u64 + 1),
            )
            .collect();
        // A record's position is where the reader started looking for it, before the comment
        // and blank lines it skipped.
        let skipped = |line: usize| -> bool {
            let start = line_starts[line - 1] as usize;
            let text = &bytes[start..];
            let text = &text[..text.iter().position(|b| *b == b'\n').unwrap_or(text.len())];
            text.first() == Some(&b'#') || text.iter().all(u8::is_ascii_whitespace)
        };
        let line_of = |pos: Option<&csv::Position>| -> u64 {
            let Some(p) = pos else { return 0 };
            let mut line = line_starts.partition_point(|&s| s <= p.byte());
            while line < line_starts.len() && skipped(line) {
                line += 1;
            }
            line as u64
        };
        let mut csv = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(bytes.as_slice());
        let header = csv
            .headers()
            .with_context(|| format!("{source}:1: cannot read the CSV header"))?
            .iter()
            .map(String::from)
            .collect();
        let mut rows = Vec::new();
        let mut malformed = Vec::new();
        // A line of only spaces reads as one empty field: blank, like an empty line.
        let blank = |pos: Option<&csv::Position>| -> bool {
            let Some(p) = pos else { return false };
            let text = &bytes[p.byte() as usize..];
            let text = &text[..text.iter().position(|b| *b == b'\n').unwrap_or(text.len())];
            text.iter().all(u8::is_ascii_whitespace)
        };
        for record in csv.records() {
            match record {
                Ok(record)
                    if record.len() == 1 && record[0].is_empty() && blank(record.position()) => {}
                Ok(record) => rows.push((line_of(record.position()), record)),
                Err(e) => {
                    if let csv::ErrorKind::UnequalLengths { len: 1, pos, .. } = e.kind()
                        && blank(pos.as_ref())
                    {
                        continue;
                    }
                    let line = line_of(e.position());
                    malformed.push((line, record_error(source, line, &e)));
                }
            }
        }
        Ok(CsvTable {
            source: source.to_string(),
            header,
            rows,
            malformed,
        })
    }

    /// The rows that could not be read as records, `(line, message)`; most readers call
    /// [`CsvTable::well_formed`] instead.
    pub fn malformed(&self) -> &[(u64, String)] {
        &self.malformed
    }

    /// Fails with the first malformed row, if any.
    pub fn well_formed(self) -> anyhow::Result<Self> {
        match self.malformed.first() {
            Some((_, message)) => Err(anyhow::anyhow!("{message}")),
            None => Ok(self),
        }
    }

    /// The file's name as used in errors.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The header's column names, in order.
    pub fn header(&self) -> &[String] {
        &self.header
    }

    /// The field index of column `name`, if the header has it.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The field index of column `name`; its absence is an error at line 1 explaining
    /// `expected`.
    pub fn require(&self, name: &str, expected: &str) -> anyhow::Result<usize> {
        match self.column(name) {
            Some(c) => Ok(c),
            None => bail!("{}:1: missing column `{name}` ({expected})", self.source),
        }
    }

    /// An error located at the header's field `column` (0-based).
    pub fn header_error(&self, column: usize, message: &str) -> anyhow::Error {
        anyhow::anyhow!("{}:1:{}: {message}", self.source, column + 1)
    }

    /// The data rows in file order.
    pub fn rows(&self) -> impl ExactSizeIterator<Item = Row<'_>> {
        self.rows.iter().map(|(line, record)| Row {
            table: self,
            line: *line,
            record,
        })
    }

    /// Number of data rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether the file has no data rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
}

/// One data row of a [`CsvTable`].
#[derive(Debug, Clone, Copy)]
pub struct Row<'a> {
    table: &'a CsvTable,
    line: u64,
    record: &'a csv::StringRecord,
}

impl Row<'_> {
    /// The row's line number in the file (1 is the header).
    pub fn line(&self) -> u64 {
        self.line
    }

    /// The text of field `column` (0-based), empty when absent.
    pub fn text(&self, column: usize) -> &str {
        self.record.get(column).unwrap_or("")
    }

    /// Field `column` as a finite number; `unit` (mm, deg) is named in the error.
    pub fn number(&self, column: usize, unit: &str) -> Result<f64, FieldError> {
        let text = self.text(column);
        let name = self
            .table
            .header
            .get(column)
            .map_or("?", std::string::String::as_str);
        let at = format!("{}:{}:{}", self.table.source, self.line, column + 1);
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err(FieldError(format!(
                "{at}: `{name}` is `{text}`, expected a finite number ({unit})"
            ))),
            Err(_) => Err(FieldError(format!(
                "{at}: `{name}` is `{text}`, expected a number ({unit})"
            ))),
        }
    }

    /// [`Row::number`] with a magnitude of at most `max` (in `unit`).
    pub fn number_within(&self, column: usize, unit: &str, max: f64) -> Result<f64, FieldError> {
        let v = self.number(column, unit)?;
        if v.abs() <= max {
            return Ok(v);
        }
        let name = self
            .table
            .header
            .get(column)
            .map_or("?", std::string::String::as_str);
        Err(FieldError(format!(
            "{}:{}:{}: `{name}` is `{}`, expected a number in [-{max}, {max}] ({unit})",
            self.table.source,
            self.line,
            column + 1,
            self.text(column)
        )))
    }

    /// An error about this row as a whole.
    pub fn error(&self, message: &str) -> anyhow::Error {
        anyhow::anyhow!("{}:{}: {message}", self.table.source, self.line)
    }
}

fn record_error(source: &str, line: u64, e: &csv::Error) -> String {
    let reason = match e.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("expected {expected_len} fields like the header, found {len}"),
        _ => e.to_string(),
    };
    if line == 0 {
        format!("{source}: {reason}")
    } else {
        format!("{source}:{line}: {reason}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_located_by_line_and_field_number_and_named_by_header() {
        let t = CsvTable::from_reader("a, b\n# note\n1, x\n2,inf\n".as_bytes(), "f.csv").unwrap();
        assert_eq!(t.header(), ["a", "b"]);
        let rows: Vec<Row<'_>> = t.rows().collect();
        assert_eq!(rows[0].line(), 3);
        assert_eq!(rows[0].number(0, "mm"), Ok(1.0));
        assert_eq!(
            rows[0].number(1, "mm").unwrap_err().0,
            "f.csv:3:2: `b` is `x`, expected a number (mm)"
        );
        assert!(rows[1].number(1, "deg").unwrap_err().0.contains("finite"));
        let err = t.require("c", "needed").unwrap_err().to_string();
        assert_eq!(err, "f.csv:1: missing column `c` (needed)");
    }

    #[test]
    fn blank_lines_crlf_bom_and_quotes_are_accepted() {
        let text = "\u{feff}a,b\r\n1,\"2\"\r\n\r\n  \n \t \n\n";
        let t = CsvTable::from_reader(text.as_bytes(), "f.csv")
            .unwrap()
            .well_formed()
            .unwrap();
        assert_eq!(t.header(), ["a", "b"]);
        assert_eq!(t.len(), 1);
        assert_eq!(t.rows().next().unwrap().number(1, "mm"), Ok(2.0));
    }

    #[test]
    fn short_rows_name_the_line_and_the_field_counts() {
        let t = CsvTable::from_reader("a,b\n1,2\n3\n4,5\n".as_bytes(), "f.csv").unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t.malformed().len(), 1);
        let err = t.well_formed().unwrap_err().to_string();
        assert_eq!(err, "f.csv:3: expected 2 fields like the header, found 1");
    }
}
