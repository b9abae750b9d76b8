//! Renders a pipeline's reports from what its cached stages hold: [`gather`] reads the
//! store into the report data model, `crate::report::render` writes the tables, figures
//! and `report.pdf` into `REPORTS/<pipeline name>/`. Stages that are not cached leave
//! their cells missing; nothing is computed here.

use super::gather::gather;
use super::graph::Graph;
use super::key::Fingerprints;
use super::spec::Pipeline;
use super::store::Store;
use super::PipelineError;
use std::path::{Path, PathBuf};

/// The code components whose fingerprints a report quotes.
pub const REPORTED_COMPONENTS: &[&str] =
    &["src/sim", "src/bench", "src/learn", "src/protocol", "src/pipeline", "src/report"];

/// Where the reports of `pipeline` go under `reports_root`.
pub fn report_dir(pipeline: &Pipeline, reports_root: &Path) -> PathBuf {
    reports_root.join(crate::report::slug(&pipeline.name))
}

/// What the label of a method whose agent does not claim determinism ends with.
pub const NONDETERMINISTIC_MARK: &str = " (non-deterministic)";

/// Renders every report of `pipeline` (none: nothing is written) and returns the paths
/// written, `report.pdf` last.
pub fn render_reports(
    pipeline: &Pipeline,
    graph: &Graph,
    store: &Store,
    fingerprints: &Fingerprints,
    reports_root: &Path,
) -> Result<Vec<PathBuf>, PipelineError> {
    if pipeline.reports.is_empty() {
        return Ok(Vec::new());
    }
    let text = pipeline.source.quoted(&pipeline.file);
    let quoted = REPORTED_COMPONENTS.iter().map(|c| (c.to_string(), fingerprints.get(c))).collect();
    let mut input = gather(graph, store, text, quoted)?;
    input.labels = pipeline.labels.clone();
    // a method whose agent does not claim determinism says so wherever it is named: its
    // numbers may not come back from a re-run of the same keys
    for chain in &graph.chains {
        if chain.trains.iter().any(|&t| graph.stages[t].nondeterministic) {
            let label = input.labels.method(&chain.method).to_string();
            if !label.ends_with(NONDETERMINISTIC_MARK) {
                input.labels.methods.insert(chain.method.clone(), format!("{label}{NONDETERMINISTIC_MARK}"));
            }
        }
    }
    let specs: Vec<crate::report::ReportSpec> = pipeline.reports.iter().map(|r| r.render.clone()).collect();
    Ok(crate::report::render(&specs, &input, &report_dir(pipeline, reports_root))?)
}
