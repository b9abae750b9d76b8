//! Paired differences within one pipeline (`differences`): every series' measures minus a
//! reference series' (`against: {method: ddqn-er, params: {M: 50000}}`), seed by seed, with
//! a t-interval over the seeds both have and a reading: `inside the noise` where the interval
//! holds 0. A claim such as "ARL's P is within 2.0 of the large buffer's" is then a statement
//! about an interval, not about two means. Seed s of both series is one run each on the same
//! benchmark parameters (their babbling, where shared, is the same cached stage), so the
//! pairing removes what the seed does to both; `arlpipe compare` pairs two pipelines the same
//! way.

use super::aggregate::{Aggregate, Order, RunMeasure, aggregate};
use super::input::{DeclaredSeries, EvalRecord, ReportInput};
use super::transfer::transfer;
use std::collections::BTreeMap;
use super::interval::t_interval;
use super::spec::{SeriesRef, known_metrics};
use super::table::{Cell, Row, Table};
use super::ReportError;
use polars::prelude::*;

/// One difference: `series − reference` for one measure on one benchmark.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Paired {
    pub benchmark: String,
    pub series: String,
    pub metric: &'static str,
    /// The series' mean over the seeds both have.
    pub mean: f64,
    /// The reference's mean over those seeds.
    pub reference: f64,
    /// Mean of the paired differences.
    pub delta: f64,
    /// Their t-interval (two seeds or more).
    pub interval: Option<(f64, f64)>,
    pub seeds: usize,
}

impl Paired {
    /// What the interval says.
    pub fn reading(&self) -> &'static str {
        match self.interval {
            None => "too few seeds to tell",
            Some((lo, hi)) if lo == 0.0 && hi == 0.0 => "the same on every seed",
            Some((lo, hi)) if lo <= 0.0 && 0.0 <= hi => "inside the noise",
            Some((lo, _)) if lo > 0.0 => "higher",
            Some(_) => "lower",
        }
    }
}

/// The paired differences of every series of `agg` from `against`, per benchmark where the
/// reference ran, for `metrics`, with t-intervals at `level`; the notes name the benchmarks
/// without the reference.
pub(crate) fn paired(agg: &Aggregate, against: &SeriesRef, metrics: &[&'static str], level: f64, order: &Order) -> (Vec<Paired>, Vec<String>) {
    let (mut out, mut notes) = (Vec::new(), Vec::new());
    for bench in order.benchmarks() {
        let in_bench: Vec<usize> = (0..agg.series.len()).filter(|&s| &agg.series[s].benchmark == bench).collect();
        if in_bench.is_empty() {
            continue;
        }
        let Some(r) = in_bench.iter().copied().find(|&s| agg.series[s].method == against.method && agg.series[s].params == against.params) else {
            notes.push(format!("{bench}: the reference {} has no series there", super::input::series_label(&against.method, &against.params)));
            continue;
        };
        for &s in in_bench.iter().filter(|&&s| s != r) {
            for &metric in metrics {
                let (Some(a), Some(b)) = (agg.values.measures.get(&(s, metric)), agg.values.measures.get(&(r, metric))) else { continue };
                let pairs: Vec<(f64, f64)> = a.iter().filter_map(|&(seed, x)| b.iter().find(|p| p.0 == seed).map(|p| (x, p.1))).collect();
                if pairs.is_empty() {
                    continue;
                }
                let n = pairs.len() as f64;
                let deltas: Vec<f64> = pairs.iter().map(|(x, y)| x - y).collect();
                out.push(Paired {
                    benchmark: bench.clone(),
                    series: order.label(&agg.series[s]),
                    metric,
                    mean: pairs.iter().map(|p| p.0).sum::<f64>() / n,
                    reference: pairs.iter().map(|p| p.1).sum::<f64>() / n,
                    delta: deltas.iter().sum::<f64>() / n,
                    interval: (deltas.len() >= 2).then(|| t_interval(&deltas, level)),
                    seeds: pairs.len(),
                });
            }
        }
    }
    (out, notes)
}

/// The table and tidy frame of `diffs` against `against` at `level`.
pub(crate) fn build(diffs: &[Paired], against: &SeriesRef, level: f64, order: &Order) -> Result<(Table, DataFrame), ReportError> {
    let reference = order.labels().series(&against.method, &against.params);
    let columns: Vec<String> = ["benchmark", "series", "metric", "mean", "reference", "difference", "seeds", "reading"].iter().map(|s| s.to_string()).collect();
    let rows = diffs
        .iter()
        .map(|d| {
            let iv = d.interval.map_or(String::new(), |(lo, hi)| format!(" [{lo:.2}, {hi:.2}]"));
            Row::Cells(vec![
                Cell::Text(order.bench_name(&d.benchmark).to_string()),
                Cell::Text(d.series.clone()),
                Cell::Text(d.metric.to_string()),
                Cell::Text(format!("{:.2}", d.mean)),
                Cell::Text(format!("{:.2}", d.reference)),
                Cell::Text(format!("{:+.2}{iv}", d.delta)),
                Cell::Text(d.seeds.to_string()),
                Cell::Text(d.reading().to_string()),
            ])
        })
        .collect();
    let pct = format!("{:.1}", level * 100.0);
    let title = format!(
        "Each series minus {reference}, paired seed by seed: mean difference [{} % t-interval over the seeds both ran]; `inside the noise` where the interval holds 0",
        pct.trim_end_matches(".0")
    );
    let table = Table { title, columns, groups: Vec::new(), label_columns: 3, rows };
    let frame = df!(
        "benchmark" => diffs.iter().map(|d| d.benchmark.clone()).collect::<Vec<_>>(),
        "series" => diffs.iter().map(|d| d.series.clone()).collect::<Vec<_>>(),
        "metric" => diffs.iter().map(|d| d.metric.to_string()).collect::<Vec<_>>(),
        "mean" => diffs.iter().map(|d| d.mean).collect::<Vec<_>>(),
        "reference" => diffs.iter().map(|d| d.reference).collect::<Vec<_>>(),
        "difference" => diffs.iter().map(|d| d.delta).collect::<Vec<_>>(),
        "lower" => diffs.iter().map(|d| d.interval.map(|i| i.0)).collect::<Vec<_>>(),
        "upper" => diffs.iter().map(|d| d.interval.map(|i| i.1)).collect::<Vec<_>>(),
        "seeds" => diffs.iter().map(|d| d.seeds as u32).collect::<Vec<_>>(),
        "reading" => diffs.iter().map(|d| d.reading().to_string()).collect::<Vec<_>>(),
    )?;
    Ok((table, frame))
}

/// The metrics a `differences` entry names, known ones only (its check rejects the rest).
pub(crate) fn metrics_of(names: &[String]) -> Vec<&'static str> {
    known_metrics(names)
}

/// Per seed, the measures (`P`, `F`, `BWT`, `FWT`, `INT`, `FT`, `AUC`) that one run has.
pub type RunMeasures = BTreeMap<u64, BTreeMap<&'static str, f64>>;

/// Per series (benchmark and `series_label`) and seed, the measures that run has (those of
/// its matrix, and FT and AUC where it has curves), computed as every report computes them:
/// what `arlpipe compare` pairs seed by seed.
pub fn measures_by_run(input: &ReportInput) -> Result<BTreeMap<(String, String), RunMeasures>, ReportError> {
    let evals: Vec<&EvalRecord> = input.evals.iter().collect();
    let declared: Vec<&DeclaredSeries> = input.declared.iter().collect();
    let order = Order::new(evals.iter().map(|r| (r.benchmark.as_str(), r.method.as_str())));
    let transfer = transfer(&input.curve_points, &input.reference_scores, &input.declared);
    let measures: Vec<&RunMeasure> = transfer.measures.iter().collect();
    let agg = aggregate(&evals, &declared, &measures, &order, input.seeds.len())?;
    let mut out: BTreeMap<(String, String), RunMeasures> = BTreeMap::new();
    for (&(s, metric), runs) in &agg.values.measures {
        let key = (agg.series[s].benchmark.clone(), agg.series[s].label());
        for &(seed, v) in runs {
            out.entry(key.clone()).or_default().entry(seed).or_default().insert(metric, v);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::{EvalRecord, Params};

    fn record(method: &str, m: serde_json::Value, seed: u64, n: usize, task: usize, ret: f64) -> EvalRecord {
        let params: Params = m.as_object().map(|o| o.clone().into_iter().collect()).unwrap_or_default();
        EvalRecord { benchmark: "po".into(), method: method.into(), params, seed, trained_task: n, eval_task: task, mean_return: ret, episodes: 1, run_id: String::new(), reference: false }
    }

    #[test]
    fn differences_pair_seeds_and_read_their_t_interval() {
        use serde_json::json;
        // two tasks: P = mean of P[1][2], P[2][2]; F = P[1][1] − P[1][2]
        let mut evals = Vec::new();
        for (seed, (a, b)) in [(1u64, (10.0, 12.0)), (2, (11.0, 12.5)), (3, (12.0, 14.5))] {
            // series `a` (no grid) and the reference `r` (M=5): P[1][1], P[1][2], P[2][2]
            evals.extend([record("a", json!({}), seed, 1, 1, a), record("a", json!({}), seed, 2, 1, a), record("a", json!({}), seed, 2, 2, a)]);
            evals.extend([record("r", json!({"M": 5}), seed, 1, 1, b + 1.0), record("r", json!({"M": 5}), seed, 2, 1, b), record("r", json!({"M": 5}), seed, 2, 2, b)]);
        }
        let picked: Vec<&EvalRecord> = evals.iter().collect();
        let order = Order::new([("po", "a"), ("po", "r")]);
        let agg = crate::report::aggregate::aggregate(&picked, &[], &[], &order, 3).unwrap();
        let against = SeriesRef { method: "r".into(), params: [("M".to_string(), json!(5))].into_iter().collect() };
        let (diffs, notes) = paired(&agg, &against, &["P", "F"], 0.95, &order);
        assert!(notes.is_empty(), "{notes:?}");
        let p = diffs.iter().find(|d| d.metric == "P").unwrap();
        // a − r per seed: −2, −1.5, −2.5; mean −2, sd 0.5, t(0.975, 2) = 4.303
        assert!((p.delta + 2.0).abs() < 1e-9 && p.seeds == 3, "{p:?}");
        let (lo, hi) = p.interval.unwrap();
        let half = 4.302652729911275 * 0.5 / 3f64.sqrt();
        assert!((lo - (-2.0 - half)).abs() < 1e-6 && (hi - (-2.0 + half)).abs() < 1e-6, "{lo} {hi}");
        assert_eq!(p.reading(), "lower");
        // F: a forgets 0 every seed, r forgets 1 every seed: −1 on every seed, no spread
        let f = diffs.iter().find(|d| d.metric == "F").unwrap();
        assert_eq!((f.delta, f.interval), (-1.0, Some((-1.0, -1.0))));
        assert_eq!(f.reading(), "lower");
        // a reference that is not there is a note, not a row
        let (diffs, notes) = paired(&agg, &SeriesRef { method: "r".into(), params: Params::new() }, &["P"], 0.95, &order);
        assert!(diffs.is_empty() && notes[0].contains("po"), "{notes:?}");
    }
}
