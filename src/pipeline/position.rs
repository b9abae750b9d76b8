//! Where something is written in a pipeline file ([`Loc`]), the error of the file at a place
//! ([`spec_err`]), and the YAML reader's own error there ([`yaml_error`]): what the spec, its
//! overrides and its profiles all report with.

use super::PipelineError;
use serde_saphyr::Spanned;

/// A position in the pipeline file (1-based; 0 when unknown).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Loc {
    /// Line.
    pub line: u64,
    /// Column.
    pub column: u64,
}

impl<T> From<&Spanned<T>> for Loc {
    fn from(s: &Spanned<T>) -> Self {
        Loc { line: s.referenced.line(), column: s.referenced.column() }
    }
}

/// The error of pipeline `file` at `at`.
pub(crate) fn spec_err(file: &str, at: Loc, message: impl Into<String>) -> PipelineError {
    PipelineError::Spec { file: file.to_string(), line: at.line, column: at.column, message: message.into() }
}

/// serde-saphyr's plain message ends with " at line L column C"; the location is printed
/// in front instead, so the message stays one line.
fn first_line_without_location(msg: &str) -> String {
    let line = msg.lines().next().unwrap_or("invalid YAML").trim();
    match line.rfind(" at line ") {
        Some(i) => line[..i].to_string(),
        None => line.to_string(),
    }
}

/// The error serde-saphyr gave reading pipeline `file` (`text`), at its place, in the project's
/// words where `yaml_errors` has them.
pub(crate) fn yaml_error(file: &str, text: &str, e: &serde_saphyr::Error) -> PipelineError {
    let at = e.location().map(|l| Loc { line: l.line(), column: l.column() }).unwrap_or_default();
    let msg = super::yaml_errors::describe(e, text, at.line, at.column)
        .unwrap_or_else(|| first_line_without_location(&e.without_snippet().to_string()));
    spec_err(file, at, msg)
}
