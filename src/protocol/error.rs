//! Errors of a continual-RL run, each carrying what failed and where.

use crate::bench::BenchError;
use crate::learn::LearnError;

/// What can go wrong while computing a protocol stage.
#[derive(Debug, thiserror::Error)]
pub enum ProtocolError {
    /// The env rejected a task, an action or a parameter.
    #[error(transparent)]
    Bench(#[from] BenchError),
    /// The agent rejected a parameter, diverged or could not be saved/loaded.
    #[error(transparent)]
    Learn(#[from] LearnError),
    /// A stage's parameters do not fit its kind.
    #[error("stage parameters: {0}")]
    Params(String),
    /// A stage is missing an input it needs.
    #[error("missing input: {0}")]
    MissingInput(String),
    /// A Parquet log could not be written or read.
    #[error("{}: {detail}", path.display())]
    Log {
        /// The file.
        path: std::path::PathBuf,
        /// What went wrong.
        detail: String,
    },
    /// Reading or writing an output file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
}

impl ProtocolError {
    /// An I/O error on `path`.
    pub fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        ProtocolError::Io { path: path.display().to_string(), source }
    }
}
