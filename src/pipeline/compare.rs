//! Several pipelines side by side (`arlpipe compare A.yaml B.yaml …`): the P/F summary table
//! of each, read from the cache, as one table whose rows are `pipeline/method`. Nothing is
//! computed: a stage that is not cached leaves its cells `missing`, as in a report.
//!
//! Each pipeline is gathered as its report would be, its series renamed after the pipeline,
//! and the union rendered by the report code's summary table (`compare.md`, `.csv`, `.tex`
//! and a `report.pdf` holding it).

use super::gather::gather;
use super::key::Fingerprints;
use super::reports::REPORTED_COMPONENTS;
use super::run::Loaded;
use super::store::Store;
use super::PipelineError;
use crate::report::{ReportInput, ReportSpec, SummaryTableSpec};
use std::path::{Path, PathBuf};

/// The file stem of the comparison's table.
pub const COMPARE_STEM: &str = "compare";

/// The name each pipeline's rows carry: its `name:`, or, where two share one, the file
/// (`name (file)`).
pub fn labels(pipelines: &[Loaded]) -> Vec<String> {
    pipelines
        .iter()
        .map(|l| {
            let name = &l.pipeline.name;
            if pipelines.iter().filter(|o| &o.pipeline.name == name).count() > 1 {
                format!("{name} ({})", l.pipeline.file)
            } else {
                name.clone()
            }
        })
        .collect()
}

/// The report data of `pipelines` as one: every evaluation and declared series of each,
/// its method named `LABEL/method` ([`labels`]), the seeds of all.
pub fn compare_input(pipelines: &[Loaded], store: &Store, fingerprints: &Fingerprints) -> Result<ReportInput, PipelineError> {
    let quoted: Vec<(String, String)> = REPORTED_COMPONENTS.iter().map(|c| (c.to_string(), fingerprints.get(c))).collect();
    let names = labels(pipelines);
    let mut all = ReportInput { pipeline_name: format!("compare: {}", names.join(", ")), fingerprints: quoted.clone(), ..Default::default() };
    for (l, label) in pipelines.iter().zip(&names) {
        let one = gather(&l.graph, store, l.pipeline.source.quoted(&l.pipeline.file), quoted.clone())?;
        let renamed = |method: &str| format!("{label}/{method}");
        all.evals.extend(one.evals.into_iter().map(|mut r| {
            r.method = renamed(&r.method);
            r
        }));
        all.declared.extend(one.declared.into_iter().map(|mut d| {
            d.method = renamed(&d.method);
            d
        }));
        for s in one.seeds {
            if !all.seeds.contains(&s) {
                all.seeds.push(s);
            }
        }
        for (b, names) in one.task_names {
            all.task_names.entry(b).or_insert(names);
        }
        all.pipeline_text.push_str(&format!("# ---- {label}\n{}\n", one.pipeline_text));
    }
    all.seeds.sort_unstable();
    Ok(all)
}

/// Renders the comparison into `out_dir` (replacing what was there) and returns the files,
/// `report.pdf` last; `compare.md` holds the table as printed.
pub fn render_compare(input: &ReportInput, out_dir: &Path) -> Result<Vec<PathBuf>, PipelineError> {
    let spec = ReportSpec::SummaryTable(SummaryTableSpec { name: Some(COMPARE_STEM.into()), ..Default::default() });
    Ok(crate::report::render(&[spec], input, out_dir)?)
}
