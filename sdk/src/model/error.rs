//! Errors in a robot model file, located by file, line and column.

use std::fmt;
use std::ops::Range;

/// What is wrong with a robot model, and where.
///
/// Displays as `"{file}:{line}:{column}: {message}"` (lines and columns from 1), or
/// `"{file}: {message}"` when the error has no position (line 0).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelError {
    /// The source name given to [`super::RobotModelFile::from_toml`] (usually a file name).
    pub file: String,
    /// Line, from 1; 0 when the error concerns the model as a whole.
    pub line: usize,
    /// Column (in characters), from 1; 0 with `line` 0.
    pub column: usize,
    /// What is wrong, and what was expected.
    pub message: String,
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.file, self.message)
        } else {
            write!(
                f,
                "{}:{}:{}: {}",
                self.file, self.line, self.column, self.message
            )
        }
    }
}

impl std::error::Error for ModelError {}

impl From<ModelError> for crate::Error {
    fn from(e: ModelError) -> Self {
        crate::Error::Config(e.to_string())
    }
}

/// The text being parsed and its name, to turn byte spans into positioned errors.
pub(crate) struct Source<'a> {
    pub text: &'a str,
    pub name: &'a str,
}

impl Source<'_> {
    /// An error at the start of byte range `span`.
    pub fn error(&self, span: Range<usize>, message: impl Into<String>) -> ModelError {
        let start = span.start.min(self.text.len());
        let before = &self.text[..start];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = before[line_start..].chars().count() + 1;
        ModelError {
            file: self.name.to_owned(),
            line,
            column,
            message: message.into(),
        }
    }

    /// An error without a position.
    pub fn whole(&self, message: impl Into<String>) -> ModelError {
        ModelError {
            file: self.name.to_owned(),
            line: 0,
            column: 0,
            message: message.into(),
        }
    }

    /// Converts a TOML syntax or type error, keeping its position.
    pub fn toml(&self, e: &toml::de::Error) -> ModelError {
        let message = e.message().trim_end().to_owned();
        match e.span() {
            Some(span) => self.error(span, message),
            None => self.whole(message),
        }
    }
}
