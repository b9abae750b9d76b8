//! The pipeline verbs: `run`, `plan`, `why`, `show`, `gc`, `worker`, `status`.

use super::{Failure, Global};
use std::path::PathBuf;

/// Arguments of `arlpipe run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The pipeline file.
    pub file: PathBuf,
}
/// Arguments of `arlpipe plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// The pipeline file.
    pub file: PathBuf,
}
/// Arguments of `arlpipe why`.
#[derive(Debug, clap::Args)]
pub struct WhyArgs {
    /// The stage (key prefix or run id).
    pub stage: String,
}
/// Arguments of `arlpipe show`.
#[derive(Debug, clap::Args)]
pub struct ShowArgs {
    /// The stage (key prefix or run id).
    pub stage: String,
}
/// Arguments of `arlpipe gc`.
#[derive(Debug, clap::Args)]
pub struct GcArgs {
    /// Pipelines whose stages are kept.
    pub files: Vec<PathBuf>,
}
/// Arguments of `arlpipe worker`.
#[derive(Debug, clap::Args)]
pub struct WorkerArgs {
    /// The stage key to run.
    #[arg(long)]
    pub stage: String,
}
/// Arguments of `arlpipe status`.
#[derive(Debug, clap::Args)]
pub struct StatusArgs {
    /// The pipeline file.
    pub file: PathBuf,
}

fn not_built(verb: &str) -> Result<(), Failure> {
    Err(Failure::usage(anyhow::anyhow!("`arlpipe {verb}` is not built yet (issue 4)")))
}

/// Runs `arlpipe run`.
pub fn run(_g: &Global, _a: RunArgs) -> Result<(), Failure> {
    not_built("run")
}
/// Runs `arlpipe plan`.
pub fn plan(_g: &Global, _a: PlanArgs) -> Result<(), Failure> {
    not_built("plan")
}
/// Runs `arlpipe why`.
pub fn why(_g: &Global, _a: WhyArgs) -> Result<(), Failure> {
    not_built("why")
}
/// Runs `arlpipe show`.
pub fn show(_g: &Global, _a: ShowArgs) -> Result<(), Failure> {
    not_built("show")
}
/// Runs `arlpipe gc`.
pub fn gc(_g: &Global, _a: GcArgs) -> Result<(), Failure> {
    not_built("gc")
}
/// Runs `arlpipe worker`.
pub fn worker(_g: &Global, _a: WorkerArgs) -> Result<(), Failure> {
    not_built("worker")
}
/// Runs `arlpipe status`.
pub fn status(_g: &Global, _a: StatusArgs) -> Result<(), Failure> {
    not_built("status")
}
