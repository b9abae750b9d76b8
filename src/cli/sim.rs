//! `arlpipe sim`: run episodes of one benchmark task and write what the robot sees.

use super::{Failure, Global};

/// Arguments of `arlpipe sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// Benchmark: lf, po or rp.
    #[arg(long)]
    pub benchmark: String,
}

/// Runs `arlpipe sim`.
pub fn sim(_global: &Global, _args: SimArgs) -> Result<(), Failure> {
    Err(Failure::usage(anyhow::anyhow!("`arlpipe sim` is not built yet (issue 2)")))
}
