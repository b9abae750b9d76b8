//! Several pipelines side by side (`arlpipe compare A.yaml B.yaml …`): the P/F summary table
//! of each, read from the cache, as one table whose rows are `pipeline/method`. Nothing is
//! computed: a stage that is not cached leaves its cells `missing`, as in a report.
//!
//! Each pipeline is gathered as its report would be, its series renamed after the pipeline,
//! and the union rendered by the report code's summary table (`compare.md`, `.csv`, `.tex`
//! and a `report.pdf` holding it).
//!
//! For two pipelines, [`differences`] also says how sure the comparison is: for each series
//! both ran (same benchmark, method name and grid values) and each measure, the difference
//! of the second's mean from the first's with a t-interval of the per-seed differences over
//! the seeds both ran (paired: seed s of one against seed s of the other), and whether that
//! interval holds 0 (`inside the noise`).

use super::gather::gather;
use super::key::Fingerprints;
use super::reports::REPORTED_COMPONENTS;
use super::run::Loaded;
use super::store::Store;
use super::PipelineError;
use crate::report::{METRICS, ReportInput, ReportSpec, SummaryTableSpec, RunMeasures, measures_by_run, t_interval};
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

/// The report data of `pipelines` as one, from each one's own (`each`, [`each_input`]): every
/// evaluation and declared series of each, its method named `LABEL/method` ([`labels`]), the
/// seeds of all.
pub fn compare_input(pipelines: &[Loaded], each: &[ReportInput]) -> ReportInput {
    let names = labels(pipelines);
    let fingerprints = each.first().map(|e| e.fingerprints.clone()).unwrap_or_default();
    let mut all = ReportInput { pipeline_name: format!("compare: {}", names.join(", ")), fingerprints, ..Default::default() };
    for (one, label) in each.iter().cloned().zip(&names) {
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
    all
}

/// Renders the comparison into `out_dir` (replacing what was there) and returns the files,
/// `report.pdf` last; `compare.md` holds the table as printed.
pub fn render_compare(input: &ReportInput, out_dir: &Path) -> Result<Vec<PathBuf>, PipelineError> {
    let spec = ReportSpec::SummaryTable(SummaryTableSpec { name: Some(COMPARE_STEM.into()), ..Default::default() });
    Ok(crate::report::render(&[spec], input, out_dir)?)
}

/// One measure of one series that two pipelines both ran: the means over each's seeds, and
/// the paired difference (second − first) with its interval over the seeds both ran.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    /// The benchmark.
    pub benchmark: String,
    /// The series: method name and grid values (`ddqn-er (M=1000)`).
    pub series: String,
    /// `P`, `F` or `BWT`.
    pub metric: &'static str,
    /// The first pipeline's mean over its seeds that have the measure.
    pub first: f64,
    /// The second pipeline's.
    pub second: f64,
    /// Mean over the common seeds of (second − first).
    pub delta: f64,
    /// Its t-interval at the level asked for (`None` with fewer than two common seeds).
    pub interval: Option<(f64, f64)>,
    /// How many seeds both have.
    pub seeds: usize,
}

impl Difference {
    /// `the same on every seed` where every paired difference is 0, `inside the noise` where
    /// the interval holds 0, else which way it points.
    pub fn reading(&self) -> &'static str {
        match self.interval {
            None => "too few common seeds to tell",
            Some((lo, hi)) if lo == 0.0 && hi == 0.0 => "the same on every seed",
            Some((lo, hi)) if lo <= 0.0 && 0.0 <= hi => "inside the noise",
            Some((lo, _)) if lo > 0.0 => "second higher",
            Some(_) => "second lower",
        }
    }
}

/// The paired differences of `second` from `first` for every series and measure both have,
/// with t-intervals at `level` (in benchmark and series order, metrics as [`METRICS`]); the
/// measures are the reports' own ([`measures_by_run`]).
pub fn differences(first: &ReportInput, second: &ReportInput, level: f64) -> Result<Vec<Difference>, PipelineError> {
    let (a, b) = (measures_by_run(first)?, measures_by_run(second)?);
    let mut out = Vec::new();
    for ((bench, series), runs_a) in &a {
        let Some(runs_b) = b.get(&(bench.clone(), series.clone())) else { continue };
        for metric in METRICS {
            let mean = |runs: &RunMeasures| {
                let v: Vec<f64> = runs.values().filter_map(|m| m.get(metric).copied()).collect();
                (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
            };
            let (Some(ma), Some(mb)) = (mean(runs_a), mean(runs_b)) else { continue };
            let deltas: Vec<f64> = runs_a
                .iter()
                .filter_map(|(seed, m)| Some(runs_b.get(seed)?.get(metric)? - m.get(metric)?))
                .collect();
            if deltas.is_empty() {
                continue;
            }
            let delta = deltas.iter().sum::<f64>() / deltas.len() as f64;
            let interval = (deltas.len() >= 2).then(|| t_interval(&deltas, level));
            out.push(Difference { benchmark: bench.clone(), series: series.clone(), metric, first: ma, second: mb, delta, interval, seeds: deltas.len() });
        }
    }
    Ok(out)
}

/// The differences as a Markdown table, headed by what was compared and at which level.
pub fn differences_markdown(first: &str, second: &str, level: f64, diffs: &[Difference]) -> String {
    let mut s = format!(
        "**{second} − {first}: paired differences over the seeds both ran, with {:.0} % t-intervals; `inside the noise` where the interval holds 0**\n\n",
        level * 100.0
    );
    s.push_str(&format!("| benchmark | series | metric | {first} | {second} | difference | seeds | reading |\n|:--|:--|:--|--:|--:|--:|--:|:--|\n"));
    for d in diffs {
        let iv = d.interval.map_or(String::new(), |(lo, hi)| format!(" [{lo:.2}, {hi:.2}]"));
        s.push_str(&format!(
            "| {} | {} | {} | {:.2} | {:.2} | {:+.2}{iv} | {} | {} |\n",
            d.benchmark,
            d.series.replace('|', "\\|"),
            d.metric,
            d.first,
            d.second,
            d.delta,
            d.seeds,
            d.reading()
        ));
    }
    s
}

/// Each pipeline's own report data, as its report gathers it (for [`differences`]).
pub fn each_input(pipelines: &[Loaded], store: &Store, fingerprints: &Fingerprints) -> Result<Vec<ReportInput>, PipelineError> {
    let quoted: Vec<(String, String)> = REPORTED_COMPONENTS.iter().map(|c| (c.to_string(), fingerprints.get(c))).collect();
    pipelines.iter().map(|l| gather(&l.graph, store, l.pipeline.source.quoted(&l.pipeline.file), quoted.clone())).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::EvalRecord;

    /// Two-task runs of one series, P[m][n] from `cells` (m, n, value) per seed.
    fn input(seeds: &[(u64, [f64; 3])]) -> ReportInput {
        let mut evals = Vec::new();
        for (seed, [p11, p12, p22]) in seeds {
            for (m, n, v) in [(1, 1, *p11), (1, 2, *p12), (2, 2, *p22)] {
                evals.push(EvalRecord {
                    benchmark: "po".into(),
                    method: "arl".into(),
                    params: Default::default(),
                    seed: *seed,
                    trained_task: n,
                    eval_task: m,
                    mean_return: v,
                    episodes: 3,
                    run_id: format!("{seed}{m}{n}"),
                    reference: false,
                });
            }
        }
        ReportInput { evals, ..Default::default() }
    }

    #[test]
    fn differences_are_paired_by_seed_with_a_t_interval_and_say_when_they_are_noise() {
        // P = (P[1][2] + P[2][2]) / 2: first 5, 6, 7 over seeds 1-3; second 1 higher on every
        // seed but seed 3 (3 higher): deltas 1, 1, 3.
        let first = input(&[(1, [6.0, 4.0, 6.0]), (2, [7.0, 5.0, 7.0]), (3, [8.0, 6.0, 8.0])]);
        let second = input(&[(1, [7.0, 5.0, 7.0]), (2, [8.0, 6.0, 8.0]), (3, [11.0, 9.0, 11.0])]);
        let d = differences(&first, &second, 0.95).unwrap();
        let p = d.iter().find(|x| x.metric == "P").unwrap();
        assert_eq!((p.first, p.second, p.seeds), (6.0, 7.0 + 2.0 / 3.0, 3));
        assert!((p.delta - 5.0 / 3.0).abs() < 1e-12);
        let (lo, hi) = p.interval.unwrap();
        // deltas 1, 1, 3: s = 1.1547, t(0.975, 2) = 4.3027, half = 2.8684
        assert!((lo - (5.0 / 3.0 - 2.8684)).abs() < 1e-3 && (hi - (5.0 / 3.0 + 2.8684)).abs() < 1e-3, "{lo} {hi}");
        assert_eq!(p.reading(), "inside the noise");
        // F = P[1][1] − P[1][2] = 2 on every run of both: a difference of 0, exactly.
        let f = d.iter().find(|x| x.metric == "F").unwrap();
        assert_eq!((f.delta, f.interval), (0.0, Some((0.0, 0.0))));
        assert_eq!(f.reading(), "the same on every seed");
        // A clear shift: the second 10 higher on each seed.
        let far = input(&[(1, [16.0, 14.0, 16.0]), (2, [17.0, 15.0, 17.0]), (3, [18.1, 16.0, 18.0])]);
        assert_eq!(differences(&first, &far, 0.95).unwrap().iter().find(|x| x.metric == "P").unwrap().reading(), "second higher");
        // Seeds only one of them ran do not pair.
        let other_seeds = input(&[(7, [1.0, 1.0, 1.0])]);
        let d = differences(&first, &other_seeds, 0.95).unwrap();
        assert!(d.is_empty(), "{d:?}");
        assert!(differences_markdown("a", "b", 0.95, &differences(&first, &second, 0.95).unwrap()).contains("| po | arl | P | 6.00 | 7.67 | +1.67 ["));
    }
}
