//! Reports: the paper's tables (P[m][n], P and F) and figures, rendered from a plain data
//! model the pipeline engine gathers from its store.
//!
//! `report` never reads the cache (design.md: data flows one way): the engine fills a
//! [`ReportInput`] with eval records, training episodes and image grids and calls
//! [`render`] with the pipeline's `reports:` entries ([`ReportSpec`]). Every entry writes its
//! files into one output directory, and `report.pdf` collects them all together with the
//! pipeline file, the code fingerprints and the run ids.
//!
//! | entry | files |
//! |---|---|
//! | `pnm_table` | `pnm-<key>.md`, `.csv`, `.tex` (Tables 1 and 3) |
//! | `summary_table` | `summary.md`, `.csv`, `.tex` (Table 2) |
//! | `curves` | `curves-<benchmark>.png`, `.svg` |
//! | `heatmaps` | `heatmap-<benchmark>.png`, `.svg` |
//! | `centroids` | `centroids-<benchmark>-<series>-seed<s>.png`, `.svg` (Fig. 6) |
//! | `top_td` | `top-td-<benchmark>-<series>-seed<s>.png`, `.svg` (Fig. 7) |
//! | `differences` | `differences.md`, `.csv`, `.tex` (paired against one series) |
//! | `task_curves` | `task-curves-<benchmark>.png`, `.svg`, `task-curves.csv` (`eval_every`) |
//! | `aggregate_scores` | `aggregate-scores.md`, `.csv`, `.tex` (normalised mean and IQM) |
//! | `performance_profile` | `profile-<benchmark>.png`, `.svg`, `profile.csv` |
//!
//! Means and stds are over seeds (aggregated with polars); missing cells print as
//! `missing`, never as 0. An entry whose data is absent altogether (say, centroids of a
//! pipeline without ARL, or a grid whose runs have not finished) is skipped with a note in
//! the PDF; an entry that *names* a benchmark, method, parameter, metric or seed the data
//! lacks is an error listing what exists.

mod ablation;
mod aggregate;
mod costs;
mod differences;
mod task_costs;
mod task_curves;
mod curves;
mod error;
mod figure;
mod formula;
mod heatmap;
mod images;
mod input;
mod interval;
mod normalised;
mod pdf;
mod pnm;
mod spec;
mod summary;
mod table;
mod transfer;

/// The report code (every file of this folder, the bundled fonts) and the crates that
/// shape the rendered bytes.
pub const COMPONENT: crate::fingerprint::Component = crate::fingerprint::Component {
    name: "report",
    sources: &[
        "src/report/mod.rs",
        "src/report/ablation.rs",
        "src/report/aggregate.rs",
        "src/report/costs.rs",
        "src/report/differences.rs",
        "src/report/task_costs.rs",
        "src/report/task_curves.rs",
        "src/report/curves.rs",
        "src/report/error.rs",
        "src/report/figure.rs",
        "src/report/formula.rs",
        "src/report/heatmap.rs",
        "src/report/images.rs",
        "src/report/input.rs",
        "src/report/interval.rs",
        "src/report/normalised.rs",
        "src/report/pdf.rs",
        "src/report/pnm.rs",
        "src/report/spec.rs",
        "src/report/summary.rs",
        "src/report/table.rs",
        "src/report/transfer.rs",
        "src/report/fonts/DejaVuSans.ttf",
        "src/report/fonts/DejaVuSansMono.ttf",
        "src/report/fonts/DejaVuSans-Bold.ttf",
    ],
    crates: &["polars", "plotters", "krilla", "krilla-svg", "usvg", "resvg", "png", "ab_glyph"],
};

pub use differences::{RunMeasures, measures_by_run};
pub use error::ReportError;
pub use interval::{IntervalMethod, IntervalSpec, t_interval};
pub use input::{CurveRecord, DeclaredSeries, EvalRecord, ImageGrid, Labels, Params, ReferenceScore, ReportInput, StageCost, TaskCost, TrainEpisode, param_text, series_label};
pub use spec::{slug, SeriesRef, AblationPlotSpec, CurvesSpec, DifferencesSpec, HeatmapsSpec, ImagesSpec, METRICS, NormalisedSpec, PnmLayout, PnmTableSpec, REPORT_KINDS, ReportSpec, SummaryTableSpec, TaskCostsSpec, TaskCurvesSpec};

use aggregate::{Order, select};
use error::list;
use pdf::Part;
use polars::prelude::{CsvWriter, DataFrame, SerWriter};
use std::path::{Path, PathBuf};

/// Renders every entry of `specs` from `input` into `out_dir`, plus `report.pdf`, and returns
/// the paths written (the PDF last).
///
/// The directory is replaced as a whole: everything is written into a temporary sibling
/// first and renamed into place at the end, so a failed render leaves the previous report
/// untouched and a reader never sees half of a new one.
pub fn render(specs: &[ReportSpec], input: &ReportInput, out_dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    // Everything that can be checked without data, before anything is written.
    let mut names: Vec<(String, usize)> = Vec::new();
    for (i, s) in specs.iter().enumerate() {
        s.check(i)?;
        let name = s.name();
        if let Some((_, first)) = names.iter().find(|(n, _)| *n == name) {
            return Err(ReportError::DuplicateName { first: *first, second: i, name });
        }
        names.push((name, i));
    }

    let parent = match out_dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(|e| ReportError::io(&parent, e))?;
    let leaf = out_dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_else(|| "report".into());
    let tmp = parent.join(format!(".{leaf}.tmp-{}", std::process::id()));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(|e| ReportError::io(&tmp, e))?;
    }
    std::fs::create_dir(&tmp).map_err(|e| ReportError::io(&tmp, e))?;
    let result = render_into(specs, input, &tmp).and_then(|files| {
        publish(&tmp, out_dir, &parent, &leaf)?;
        Ok(files.into_iter().map(|f| out_dir.join(f)).collect())
    });
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result
}

/// Renames `tmp` to `out_dir`, moving an existing report aside first and removing it after.
fn publish(tmp: &Path, out_dir: &Path, parent: &Path, leaf: &str) -> Result<(), ReportError> {
    if out_dir.exists() {
        let old = parent.join(format!(".{leaf}.old-{}", std::process::id()));
        if old.exists() {
            std::fs::remove_dir_all(&old).map_err(|e| ReportError::io(&old, e))?;
        }
        std::fs::rename(out_dir, &old).map_err(|e| ReportError::io(out_dir, e))?;
        std::fs::rename(tmp, out_dir).map_err(|e| ReportError::io(out_dir, e))?;
        std::fs::remove_dir_all(&old).map_err(|e| ReportError::io(&old, e))?;
    } else {
        std::fs::rename(tmp, out_dir).map_err(|e| ReportError::io(out_dir, e))?;
    }
    Ok(())
}

/// Writes the files of a table (`.md`, `.csv`, `.tex`) and returns their names.
fn write_table(dir: &Path, stem: &str, table: &table::Table, frame: &mut DataFrame) -> Result<Vec<String>, ReportError> {
    let md = format!("{stem}.md");
    let tex = format!("{stem}.tex");
    let csv = format!("{stem}.csv");
    let write = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| ReportError::io(&p, e))
    };
    write(&md, table.to_markdown())?;
    write(&tex, table.to_latex())?;
    let p = dir.join(&csv);
    let mut file = std::fs::File::create(&p).map_err(|e| ReportError::io(&p, e))?;
    CsvWriter::new(&mut file).include_header(true).finish(frame)?;
    Ok(vec![md, csv, tex])
}

/// What of the declared grid has not been computed, as one sentence (`None`: nothing is
/// missing, or the input declares nothing).
fn missing_note(input: &ReportInput) -> Option<String> {
    let seeds = input.seeds.len().max(1);
    let expected: usize = input.declared.iter().map(|d| d.tasks * (d.tasks + 1) / 2 * seeds).sum();
    let have = input
        .evals
        .iter()
        .filter(|r| !r.reference && input.declared.iter().any(|d| d.benchmark == r.benchmark && d.method == r.method && d.params == r.params))
        .count();
    (expected > have).then(|| {
        format!(
            "{} of the {expected} evaluation cells of the declared grid are not computed yet (their stages have not run): they print `missing`, and a mean over fewer seeds than declared is marked (n=k)",
            expected - have
        )
    })
}

/// Renders into `dir` and returns the file names written, `report.pdf` last.
fn render_into(specs: &[ReportSpec], input: &ReportInput, dir: &Path) -> Result<Vec<String>, ReportError> {
    let order = Order::new(
        input
            .declared
            .iter()
            .map(|d| (d.benchmark.as_str(), d.method.as_str()))
            .chain(input.evals.iter().map(|r| (r.benchmark.as_str(), r.method.as_str())))
            .chain(input.train_episodes.iter().map(|e| (e.benchmark.as_str(), e.method.as_str())))
            .chain(input.centroids.iter().chain(&input.top_td).map(|g| (g.benchmark.as_str(), g.method.as_str()))),
    )
    .with_labels(&input.labels);
    let mut out = Rendered::default();
    if let Some(note) = missing_note(input) {
        out.notes.push(note);
    }
    for (index, spec) in specs.iter().enumerate() {
        render_entry(index, spec, input, &order, dir, &mut out)?;
    }
    write_pdf(input, &order, dir, out)
}

/// What the entries of a report rendered so far: the files written, the tables and figures
/// the PDF will hold, and the notes on entries that had nothing to show.
#[derive(Default)]
struct Rendered {
    files: Vec<String>,
    tables: Vec<table::Table>,
    figures: Vec<figure::Written>,
    notes: Vec<String>,
}

impl Rendered {
    /// A table written as `name`'s Markdown, CSV and LaTeX files, and kept for the PDF.
    fn table(&mut self, dir: &Path, name: &str, table: table::Table, frame: &mut DataFrame) -> Result<(), ReportError> {
        self.files.extend(write_table(dir, name, &table, frame)?);
        self.tables.push(table);
        Ok(())
    }

    /// Figures already written (PNG, SVG, PDF), kept for the PDF.
    fn figures(&mut self, written: Vec<figure::Written>) {
        for w in written {
            self.files.extend(w.paths.iter().filter_map(|p| p.file_name()).map(|n| n.to_string_lossy().to_string()));
            self.figures.push(w);
        }
    }
}

/// Renders entry `index` of the report (`spec`) from `input` into `dir`.
fn render_entry(index: usize, spec: &ReportSpec, input: &ReportInput, order: &Order, dir: &Path, out: &mut Rendered) -> Result<(), ReportError> {
    let kind = spec.kind();
    let name = spec.name();
    let skipped = |what: &str| format!("entry {index} ({kind}): the data has no {what}; nothing rendered");
    // FT and AUC come from the curves, not the matrix: only where the entry shows them
    let transfer = if spec.metrics().iter().any(|m| m == "FT" || m == "AUC") {
        transfer::transfer(&input.curve_points, &input.reference_scores, &input.declared)
    } else {
        transfer::Transfer::default()
    };
    out.notes.extend(transfer.notes.iter().map(|n| format!("entry {index} ({kind}): {n}")));
    // The statistics over seeds of the evaluations a table entry selects, with its declared
    // (possibly not yet run) series; None where it selects nothing.
    let table_aggregate = |benchmarks: &[String], methods: &[String]| -> Result<Option<aggregate::Aggregate>, ReportError> {
        let evals = select(&input.evals, &input.declared, benchmarks, methods, index, kind)?;
        let declared = select(&input.declared, &input.declared, benchmarks, methods, index, kind)?;
        if evals.is_empty() && declared.is_empty() {
            return Ok(None);
        }
        let picked = |list: &[String], name: &str| list.is_empty() || list.iter().any(|x| x == name);
        let measures: Vec<&aggregate::RunMeasure> =
            transfer.measures.iter().filter(|r| picked(benchmarks, &r.benchmark) && picked(methods, &r.method)).collect();
        Ok(Some(aggregate::aggregate(&evals, &declared, &measures, order, input.seeds.len())?))
    };
    match spec {
        ReportSpec::PnmTable(s) => {
            let Some(agg) = table_aggregate(&s.benchmarks, &s.methods)? else {
                out.notes.push(skipped("evaluations"));
                return Ok(());
            };
            let mut built = pnm::build(s, &agg, order, index, &input.task_names)?;
            out.table(dir, &name, built.table, &mut built.frame)?;
        }
        ReportSpec::SummaryTable(s) => {
            let Some(agg) = table_aggregate(&s.benchmarks, &s.methods)? else {
                out.notes.push(skipped("evaluations"));
                return Ok(());
            };
            let mut built = summary::build(s, &agg, order)?;
            out.table(dir, &name, built.table, &mut built.frame)?;
        }
        ReportSpec::Differences(s) => {
            // the reference is in the selection whatever `methods` says
            let mut methods = s.methods.clone();
            if !methods.is_empty() && !methods.contains(&s.against.method) {
                methods.push(s.against.method.clone());
            }
            let Some(agg) = table_aggregate(&s.benchmarks, &methods)? else {
                out.notes.push(skipped("evaluations"));
                return Ok(());
            };
            let (diffs, notes) = differences::paired(&agg, &s.against, &differences::metrics_of(&s.metrics), s.level, order);
            out.notes.extend(notes.into_iter().map(|n| format!("entry {index} ({kind}): {n}")));
            if diffs.is_empty() {
                out.notes.push(skipped("series to pair with the reference"));
                return Ok(());
            }
            let (table, mut frame) = differences::build(&diffs, &s.against, s.level, order)?;
            out.table(dir, &name, table, &mut frame)?;
        }
        ReportSpec::AblationPlot(s) => {
            let Some(agg) = table_aggregate(&s.benchmarks, &s.methods)? else {
                out.notes.push(skipped("evaluations"));
                return Ok(());
            };
            let (written, mut frame) = ablation::render(&agg, &s.axes, &spec::known_metrics(&s.metrics), s.interval.as_ref(), order, dir, &name)?;
            let p = dir.join(format!("{name}.csv"));
            let mut file = std::fs::File::create(&p).map_err(|e| ReportError::io(&p, e))?;
            CsvWriter::new(&mut file).include_header(true).finish(&mut frame)?;
            out.files.push(format!("{name}.csv"));
            out.figures(written);
        }
        ReportSpec::AggregateScores(s) | ReportSpec::PerformanceProfile(s) => {
            let evals = select(&input.evals, &input.declared, &s.benchmarks, &s.methods, index, kind)?;
            let scores = normalised::scores(&evals, &input.reference_scores, order);
            out.notes.extend(scores.notes.iter().map(|n| format!("entry {index} ({kind}): {n}")));
            if scores.series.is_empty() {
                out.notes.push(skipped("normalised final scores (evaluations after the last task and reference scores)"));
                return Ok(());
            }
            if let ReportSpec::AggregateScores(_) = spec {
                let mut built = normalised::table(&scores, &s.interval, order, &name)?;
                out.table(dir, &name, built.table, &mut built.frame)?;
            } else {
                let (written, mut frame) = normalised::profile(&scores, &s.interval, order, dir, &name)?;
                let p = dir.join(format!("{name}.csv"));
                let mut file = std::fs::File::create(&p).map_err(|e| ReportError::io(&p, e))?;
                CsvWriter::new(&mut file).include_header(true).finish(&mut frame)?;
                out.files.push(format!("{name}.csv"));
                out.figures(written);
            }
        }
        ReportSpec::Heatmaps(s) => {
            let evals = select(&input.evals, &input.declared, &s.benchmarks, &s.methods, index, kind)?;
            if evals.is_empty() {
                out.notes.push(skipped("evaluations"));
                return Ok(());
            }
            let agg = aggregate::aggregate(&evals, &[], &[], order, input.seeds.len())?;
            out.figures(heatmap::render(&agg, order, &input.task_names, dir, &name)?);
        }
        ReportSpec::Curves(s) => {
            let eps = select(&input.train_episodes, &input.declared, &s.benchmarks, &s.methods, index, kind)?;
            if eps.is_empty() {
                out.notes.push(skipped("training episodes"));
                return Ok(());
            }
            out.figures(curves::render(&eps, s.bins, order, dir, &name)?);
        }
        ReportSpec::TaskCurves(s) => {
            let mut points = select(&input.curve_points, &input.declared, &s.benchmarks, &s.methods, index, kind)?;
            // a reference run's curve is of one task alone, no point of the sequence
            points.retain(|p| !p.reference);
            if points.is_empty() {
                out.notes.push(skipped("evaluations during training (`defaults.eval_every`)"));
                return Ok(());
            }
            let (written, mut frame) = task_curves::render(&points, s.interval.as_ref(), order, &input.task_names, dir, &name)?;
            let p = dir.join(format!("{name}.csv"));
            let mut file = std::fs::File::create(&p).map_err(|e| ReportError::io(&p, e))?;
            CsvWriter::new(&mut file).include_header(true).finish(&mut frame)?;
            out.files.push(format!("{name}.csv"));
            out.figures(written);
        }
        ReportSpec::TaskCosts(s) => {
            let points = select(&input.task_costs, &input.declared, &s.benchmarks, &s.methods, index, kind)?;
            if points.is_empty() {
                out.notes.push(skipped("train stage costs"));
                return Ok(());
            }
            let (written, mut frame) = task_costs::render(&points, order, dir, &name)?;
            let p = dir.join(format!("{name}.csv"));
            let mut file = std::fs::File::create(&p).map_err(|e| ReportError::io(&p, e))?;
            CsvWriter::new(&mut file).include_header(true).finish(&mut frame)?;
            out.files.push(format!("{name}.csv"));
            out.figures(written);
        }
        ReportSpec::Centroids(s) | ReportSpec::TopTd(s) => {
            let (source, what) = match spec {
                ReportSpec::Centroids(_) => (&input.centroids, "GMM centroids"),
                _ => (&input.top_td, "highest-|TD| samples"),
            };
            let grids = select(source, &input.declared, &s.benchmarks, &s.methods, index, kind)?;
            let mut seeds: Vec<u64> = grids.iter().map(|g| g.seed).collect();
            seeds.sort_unstable();
            seeds.dedup();
            if let Some(missing) = s.seeds.iter().find(|x| !seeds.contains(x)) {
                return Err(ReportError::Unknown { index, kind, what: "seed", name: missing.to_string(), available: list(&seeds) });
            }
            let grids: Vec<&ImageGrid> = grids.into_iter().filter(|g| s.seeds.is_empty() || s.seeds.contains(&g.seed)).collect();
            if grids.is_empty() {
                out.notes.push(skipped(what));
                return Ok(());
            }
            out.figures(images::render(&grids, s, what, order, dir, &name)?);
        }
    }
    Ok(())
}

/// Writes the costs table and `report.pdf` (tables, figures, the costs, then what the numbers
/// rest on) into `dir`; returns every file the report wrote, the PDF last.
fn write_pdf(input: &ReportInput, order: &Order, dir: &Path, mut out: Rendered) -> Result<Vec<String>, ReportError> {
    // What the stages took: the last table, written as `costs.*` beside the others.
    let costs = if input.stage_costs.is_empty() {
        None
    } else {
        let mut built = costs::build(&input.stage_costs)?;
        out.files.extend(write_table(dir, "costs", &built.table, &mut built.frame)?);
        Some(built.table)
    };
    let mut parts: Vec<Part> = out.tables.iter().map(Part::Table).collect();
    parts.extend(out.figures.iter().map(Part::Figure));
    parts.extend(costs.iter().map(Part::Table));
    parts.push(Part::Text {
        title: format!("Pipeline file: {}", input.pipeline_name),
        lines: input.pipeline_text.lines().map(str::to_string).collect(),
    });
    let width = input.fingerprints.iter().map(|(c, _)| c.chars().count()).max().unwrap_or(0);
    parts.push(Part::Text {
        title: "Code fingerprints (blake3 of the sources each component runs)".into(),
        lines: input.fingerprints.iter().map(|(c, h)| format!("{c:<width$}  {h}")).collect(),
    });
    parts.push(Part::Text { title: "Runs behind the numbers (eval stage ids)".into(), lines: run_lines(input, order) });
    let front = pdf::FrontMatter { provenance: provenance(input), seeds: input.seeds.len() };
    let pdf = pdf::assemble(&input.pipeline_name, &front, &out.notes, &parts)?;
    let p = dir.join("report.pdf");
    std::fs::write(&p, pdf).map_err(|e| ReportError::io(&p, e))?;
    out.files.push("report.pdf".into());
    Ok(out.files)
}

/// The commit the rendering binary was built from (`build.rs`; `unknown` outside git).
pub const RENDERER_COMMIT: &str = env!("ARLPIPE_COMMIT");

/// The first page's lines on where the report comes from. The date is when the newest
/// stage behind it finished, from the stages' manifests, never the time of rendering: the
/// same cache and binary render the same bytes.
fn provenance(input: &ReportInput) -> Vec<String> {
    let mut lines = vec![format!("Rendered by arlpipe {} (commit {RENDERER_COMMIT}).", env!("CARGO_PKG_VERSION"))];
    lines.push(match input.computed_until_unix_ms {
        Some(ms) => format!("Results as of {}: when the newest stage behind this report finished (its manifest); not the time of rendering.", utc_minute(ms)),
        None => "No stage behind this report is computed yet.".to_string(),
    });
    if !input.stage_versions.is_empty() {
        lines.push(format!("Stages computed by arlpipe {}.", input.stage_versions.join(", ")));
    }
    lines
}

/// `YYYY-MM-DD HH:MM UTC` of milliseconds since the Unix epoch (proleptic Gregorian; the
/// days-to-date conversion is Howard Hinnant's `civil_from_days`).
pub(crate) fn utc_minute(ms: u64) -> String {
    let secs = ms / 1000;
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02} {:02}:{:02} UTC", rem / 3600, rem % 3600 / 60)
}

/// One line per eval record, in report order: benchmark, series, seed, m, n, run id.
fn run_lines(input: &ReportInput, order: &Order) -> Vec<String> {
    let mut recs: Vec<&EvalRecord> = input.evals.iter().collect();
    recs.sort_by(|a, b| {
        let ka = aggregate::SeriesKey { benchmark: a.benchmark.clone(), method: a.method.clone(), params: a.params.clone() };
        let kb = aggregate::SeriesKey { benchmark: b.benchmark.clone(), method: b.method.clone(), params: b.params.clone() };
        order
            .cmp(&ka, &kb)
            .then(a.seed.cmp(&b.seed))
            .then(a.trained_task.cmp(&b.trained_task))
            .then(a.eval_task.cmp(&b.eval_task))
    });
    let labels: Vec<String> = recs.iter().map(|r| format!("{} {}", r.benchmark, series_label(&r.method, &r.params))).collect();
    let width = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    let mut lines = vec![format!("{:<width$}  seed  P[m][n]  run id", "series")];
    for (r, label) in recs.iter().zip(&labels) {
        let cell = if r.reference { format!("alone[{}]", r.eval_task) } else { format!("P[{}][{}]", r.eval_task, r.trained_task) };
        lines.push(format!("{label:<width$}  {:>4}  {cell}  {}", r.seed, r.run_id));
    }
    if recs.is_empty() {
        lines.push("(no evaluations)".into());
    }
    lines
}

#[cfg(test)]
mod tests {
    #[test]
    fn dates_are_utc_minutes_of_the_gregorian_calendar() {
        assert_eq!(super::utc_minute(0), "1970-01-01 00:00 UTC");
        assert_eq!(super::utc_minute(951_782_400_000), "2000-02-29 00:00 UTC"); // a leap day
        assert_eq!(super::utc_minute(1_797_501_600_000 + 59_999), "2026-12-17 10:00 UTC");
    }
}
