//! `arlpipe report`: re-render a pipeline's reports from the cache.

use super::{Failure, Global};
use std::path::PathBuf;

/// Arguments of `arlpipe report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// The pipeline file.
    pub file: PathBuf,
}

/// Runs `arlpipe report`.
pub fn report(_global: &Global, _args: ReportArgs) -> Result<(), Failure> {
    Err(Failure::usage(anyhow::anyhow!("`arlpipe report` is not built yet (issue 5)")))
}
