//! What every verb shares: where it finds the cache and writes reports ([`Global`], from its
//! flags, the top-level flags and the environment) and how it fails ([`Failure`], with the
//! exit code design.md fixes: 1 a run failed, 2 usage or input error).

use std::path::PathBuf;

/// Where a verb finds the cache and writes reports, resolved from its own flags, the
/// top-level flags (`arlpipe --cache DIR VERB`), the environment, then the defaults.
#[derive(Debug)]
pub struct Global {
    /// Cache directory (stage outputs, manifests, leases).
    pub cache: PathBuf,
    /// Report output directory.
    pub reports: PathBuf,
}

/// The cache and report flags of the verbs that use them (not `sim`, not `list`, whose
/// `--help` would otherwise list flags that do nothing there).
#[derive(Debug, Default, clap::Args)]
pub struct Places {
    /// Cache directory (stage outputs, manifests, leases) [env: ARLPIPE_CACHE] [default: cache]
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Report output directory [env: ARLPIPE_REPORTS] [default: reports]
    #[arg(long)]
    pub reports: Option<PathBuf>,
}

/// Why a verb failed, which fixes the exit code.
#[derive(Debug)]
pub enum Failure {
    /// Bad arguments or input files (exit 2).
    Usage(anyhow::Error),
    /// The work itself failed (exit 1).
    Run(anyhow::Error),
}

impl Failure {
    /// A usage error from anything displayable.
    pub fn usage(e: impl Into<anyhow::Error>) -> Self {
        Failure::Usage(e.into())
    }
    /// A run failure from anything displayable.
    pub fn run(e: impl Into<anyhow::Error>) -> Self {
        Failure::Run(e.into())
    }
}
