//! `arlpipe report`: re-render a pipeline's reports from the cache, running nothing.

use super::pipeline::{fail, print_reports, session};
use super::{Failure, Global};
use arlpipe::pipeline::Presence;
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
    let session = session(global);
    let loaded = session.load(&args.file).map_err(fail)?;
    let (pipeline, graph) = (&loaded.pipeline, &loaded.graph);
    if pipeline.reports.is_empty() {
        return Err(Failure::usage(anyhow::anyhow!("{}: the pipeline has no `reports:` entries", args.file.display())));
    }
    let store = session.open_read();
    if !graph.stages.iter().any(|s| store.presence(&s.key) == Presence::Present) {
        return Err(Failure::run(anyhow::anyhow!(
            "nothing of pipeline `{}` is computed yet in {}: run it first (`arlpipe run {}`); no report was written",
            graph.name,
            global.cache.display(),
            args.file.display()
        )));
    }
    let written = session.write_reports(&loaded, &store).map_err(fail)?;
    print_reports(&written, &pipeline.name);
    Ok(())
}
