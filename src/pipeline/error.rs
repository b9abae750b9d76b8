//! Errors of the pipeline engine, each carrying the context a user needs to fix it: the file,
//! line and column of a bad spec value, the path of a cache file, the run id of a failed stage.

use crate::protocol::StageError;
use std::path::PathBuf;

/// What can go wrong while reading a pipeline, planning it or running its stages.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// A pipeline file that cannot be read.
    #[error("cannot read pipeline {path}: {cause}")]
    ReadSpec {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        cause: std::io::Error,
    },
    /// A bad value in a pipeline file (syntax, unknown key, wrong type, out of range).
    #[error("{file}:{line}:{column}: {message}")]
    Spec {
        /// The pipeline file as the user named it.
        file: String,
        /// 1-based line (0 when unknown).
        line: u64,
        /// 1-based column (0 when unknown).
        column: u64,
        /// What is wrong and, for enums, the valid choices.
        message: String,
    },
    /// The cache directory cannot be created or written.
    #[error("cache directory {path} is not usable: {cause}")]
    CacheUnusable {
        /// The cache root.
        path: PathBuf,
        /// The I/O error.
        cause: std::io::Error,
    },
    /// A file operation on the cache failed (full disk, permissions, …).
    #[error("cannot {op} {path}: {cause}")]
    Io {
        /// What was being done ("write", "rename", …).
        op: &'static str,
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        cause: std::io::Error,
    },
    /// A cached stage's output could not be read into a report.
    #[error("cannot read stage output {path}: {cause}")]
    Output {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        cause: String,
    },
    /// A report could not be rendered (a name the data lacks, a failed write, …).
    #[error("report: {0}")]
    Report(#[from] crate::report::ReportError),
    /// A stage's computation failed; it was not cached.
    #[error("stage {run_id} failed: {cause}")]
    StageFailed {
        /// The failed stage's run id.
        run_id: String,
        /// The runner's error.
        cause: StageError,
    },
    /// A stage pattern (`--force`, `why`, `show`, `worker`) that names no stage, or several
    /// where one is needed.
    #[error("{0}")]
    NoSuchStage(String),
    /// Slurm refused or is missing (`--executor slurm`).
    #[error(transparent)]
    Slurm(#[from] super::exec::slurm::SlurmError),
    /// Options of a run that do not go together (`--force` with `--executor slurm`, …).
    #[error("{0}")]
    Options(String),
    /// Stages of a run failed or did not run (the others are cached).
    #[error("{}", stages_failed(*failed, *skipped, first.as_deref()))]
    StagesFailed {
        /// Stages that failed.
        failed: usize,
        /// Stages that did not run (an input failed, or the run stopped at the first failure).
        skipped: usize,
        /// The first failure, `run id: message`.
        first: Option<String>,
    },
    /// A stage's inputs are not in the cache (e.g. `arlpipe worker` run out of order).
    #[error("stage {run_id} cannot run: its input {input} is not cached")]
    InputMissing {
        /// The stage that cannot run.
        run_id: String,
        /// The run id of the missing input.
        input: String,
    },
}

fn stages_failed(failed: usize, skipped: usize, first: Option<&str>) -> String {
    match first {
        Some(first) if failed > 0 => format!("{failed} stage(s) failed, {skipped} not run; first: {first}"),
        _ => format!("{skipped} stages did not run"),
    }
}

impl PipelineError {
    /// True for errors in what the user gave (exit code 2); false for failures of the work
    /// itself (exit code 1).
    pub fn is_usage(&self) -> bool {
        matches!(
            self,
            PipelineError::ReadSpec { .. }
                | PipelineError::Spec { .. }
                | PipelineError::CacheUnusable { .. }
                | PipelineError::NoSuchStage(_)
                | PipelineError::Options(_)
                | PipelineError::Slurm(
                    super::exec::slurm::SlurmError::NotInstalled { .. } | super::exec::slurm::SlurmError::NoSuchPartition { .. }
                )
        ) || matches!(
            self,
            PipelineError::Report(
                crate::report::ReportError::Spec { .. }
                    | crate::report::ReportError::Unknown { .. }
                    | crate::report::ReportError::DuplicateName { .. }
            )
        )
    }

    /// An I/O error on `path` while doing `op`.
    pub fn io(op: &'static str, path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        PipelineError::Io { op, path: path.into(), cause: source }
    }
}
