//! Opening a pipeline for a verb: the library session on the cache and report folders, a
//! pipeline file read with its overrides, an engine error turned into a [`Failure`], and where
//! the reports went.

use super::global::{Failure, Global};
use arlpipe::pipeline::{Fingerprints, Graph, Loaded, PipelineError, Registry, Session, WrittenReports};
use std::path::Path;

pub(super) fn fail(e: PipelineError) -> Failure {
    if e.is_usage() { Failure::usage(e) } else { Failure::run(e) }
}

/// The library session on the cache and report folders the flags name.
pub(super) fn session(g: &Global) -> Session {
    Session::new(&g.cache, &g.reports)
}

/// Reads a pipeline, applies the command-line overrides and expands it with `registry`'s runners.
pub(super) fn load(file: &Path, overrides: &[String], registry: &Registry) -> Result<Graph, Failure> {
    Ok(Loaded::read(file, overrides, registry, &Fingerprints::from_env()).map_err(fail)?.graph)
}

/// The help of the overrides a verb takes after its pipeline file.
pub(super) const OVERRIDES_HELP: &str = "Overrides of the pipeline file, `path.to.key=value` with the value read as YAML \
(`methods.arl.params.chi=0.2`, `seeds=[1,2]`), applied before it is checked";

/// Prints where the reports went (`reports: N files in DIR`, `report: PDF`).
pub(super) fn print_reports(w: &WrittenReports, name: &str) {
    let Some(pdf) = w.files.last() else { return };
    println!("reports: {} files in {}", w.files.len(), w.dir.display());
    match &w.replaced_other {
        Some(other) => println!(
            "report: {} (this folder held the report of {other}, which is also named `{name}`: rename one of them to keep both)",
            pdf.display()
        ),
        None => println!("report: {}", pdf.display()),
    }
}
