//! Errors of report rendering, each naming what was asked for and what exists.

/// What can go wrong while rendering a report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A report entry has an invalid value (checked before anything is rendered).
    #[error("report entry {index} ({kind}): {message}")]
    Spec {
        /// Position of the entry in the pipeline's `reports:` list (0-based).
        index: usize,
        /// The entry's kind.
        kind: &'static str,
        /// What is wrong, naming the parameter, its value and the valid range.
        message: String,
    },
    /// A key of a report entry has an invalid value (checked before anything runs); `key` is
    /// the entry's key that holds it, so the pipeline's error can point at it.
    #[error("report entry {index} ({kind}): {message}")]
    Field {
        /// Position of the entry in the pipeline's `reports:` list (0-based).
        index: usize,
        /// The entry's kind.
        kind: &'static str,
        /// The entry's key (`interval`).
        key: &'static str,
        /// What is wrong, naming the field, its value and the valid range.
        message: String,
    },
    /// A report names something (benchmark, method, parameter, metric, seed) the data lacks.
    #[error("report entry {index} ({kind}) names {what} `{name}`, which the data does not contain; it has: {available}")]
    Unknown {
        /// Position of the entry in the pipeline's `reports:` list (0-based).
        index: usize,
        /// The entry's kind.
        kind: &'static str,
        /// What was named: `benchmark`, `method`, `parameter`, `metric`, `seed`.
        what: &'static str,
        /// The name as written.
        name: String,
        /// What exists, comma-separated (or `nothing`).
        available: String,
    },
    /// The gathered input is inconsistent (a bad task index, a non-finite return, a
    /// duplicate cell, an image of the wrong size).
    #[error("report input: {0}")]
    Input(String),
    /// Two report entries would write the same file.
    #[error("report entries {first} and {second} both write `{name}`: give one of them a `name`")]
    DuplicateName {
        /// The earlier entry.
        first: usize,
        /// The later entry.
        second: usize,
        /// The clashing file stem.
        name: String,
    },
    /// polars failed while aggregating or writing CSV.
    #[error("aggregation: {0}")]
    Polars(#[from] polars::error::PolarsError),
    /// plotters failed while drawing a figure.
    #[error("figure {name}: {message}")]
    Plot {
        /// The figure's file stem.
        name: String,
        /// plotters' message.
        message: String,
    },
    /// The PDF could not be assembled.
    #[error("report.pdf: {0}")]
    Pdf(String),
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
}

impl ReportError {
    /// An I/O error on `path`.
    pub fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        ReportError::Io { path: path.display().to_string(), source }
    }

    /// A plotting error of figure `name`.
    pub(crate) fn plot(name: &str, err: impl std::fmt::Display) -> Self {
        ReportError::Plot { name: name.to_string(), message: err.to_string() }
    }
}

/// `a, b, c`, or `nothing` for an empty list.
pub(crate) fn list<I: IntoIterator<Item = S>, S: std::fmt::Display>(items: I) -> String {
    let v: Vec<String> = items.into_iter().map(|s| s.to_string()).collect();
    if v.is_empty() { "nothing".to_string() } else { v.join(", ") }
}
