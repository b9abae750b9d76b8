//! `arlpipe report`: re-render a pipeline's reports from the cache, running nothing.

use super::pipeline::{load_pipeline, write_reports};
use super::{Failure, Global};
use arlpipe::pipeline::{Presence, Store, default_registry};
use std::path::PathBuf;

/// Arguments of `arlpipe report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    #[command(flatten)]
    pub places: super::Places,
    /// The pipeline file.
    pub file: PathBuf,
}

/// Runs `arlpipe report`: stages that are not cached show as missing cells.
pub fn report(global: &Global, args: ReportArgs) -> Result<(), Failure> {
    let (pipeline, graph) = load_pipeline(&args.file, &default_registry())?;
    if pipeline.reports.is_empty() {
        return Err(Failure::usage(anyhow::anyhow!("{}: the pipeline has no `reports:` entries", args.file.display())));
    }
    let store = Store::read_only(&global.cache);
    if !graph.stages.iter().any(|s| store.presence(&s.key) == Presence::Present) {
        return Err(Failure::run(anyhow::anyhow!(
            "nothing of pipeline `{}` is computed yet in {}: run it first (`arlpipe run {}`); no report was written",
            graph.name,
            global.cache.display(),
            args.file.display()
        )));
    }
    write_reports(global, &pipeline, &graph, &store)
}
