//! The summary table of the paper's Table 2: final performance P and forgetting F (and, where
//! asked, backward transfer BWT) per benchmark (column groups) and method with its grid point
//! (rows).
//!
//! Bold: per benchmark, the highest P and BWT and the lowest F (least forgetting), unless all
//! values tie; where the entry shows intervals, only a best value whose interval overlaps no
//! other series' interval (a clear best). A series a benchmark lacks, or a measure no seed of
//! it has (a run with a missing cell), prints `missing`.

use super::aggregate::{Aggregate, Order, TidyFrame, cmp_params};
use super::spec::{SummaryTableSpec, known_metrics};
use super::interval::Interval;
use super::table::{Cell, Row, Table, clear_of, same};
use super::ReportError;
use polars::prelude::*;
use std::collections::BTreeSet;

/// A built summary table and its tidy CSV frame.
pub(crate) struct SummaryTable {
    /// Rows and columns as laid out.
    pub table: Table,
    /// One row per series and metric (missing measures with a null mean).
    pub frame: DataFrame,
}

/// Builds the table of `spec` from the aggregate of its selected records.
pub(crate) fn build(spec: &SummaryTableSpec, agg: &Aggregate, order: &Order) -> Result<SummaryTable, ReportError> {
    let metrics = known_metrics(&spec.metrics);
    let mut benchmarks: Vec<&str> = Vec::new();
    for s in &agg.series {
        if !benchmarks.contains(&s.benchmark.as_str()) {
            benchmarks.push(&s.benchmark);
        }
    }
    // Rows: distinct (method, params), in order.
    let mut rows_keys: Vec<(&str, &super::input::Params)> = Vec::new();
    for s in &agg.series {
        if !rows_keys.iter().any(|(m, p)| *m == s.method && *p == &s.params) {
            rows_keys.push((&s.method, &s.params));
        }
    }
    rows_keys.sort_by(|a, b| order.cmp_method(a.0, b.0).then_with(|| cmp_params(a.1, b.1)));
    let expected = agg.expected_seeds;
    let find = |b: &str, m: &str, p: &super::input::Params| {
        agg.series.iter().position(|s| s.benchmark == b && s.method == m && &s.params == p)
    };
    let intervals = agg.intervals(spec.interval.as_ref());
    let interval = |s: usize, metric: &'static str| intervals.measures.get(&(s, metric)).copied();

    // Whether series `s` holds the best value of (benchmark, metric): the highest P and BWT,
    // the lowest F; only where at least two values compete and not all tie; with intervals,
    // only where its interval is clear of every other's.
    let bold = |s: usize, metric: &'static str| -> bool {
        let b = &agg.series[s].benchmark;
        let group: Vec<(usize, f64, Option<Interval>)> = (0..agg.series.len())
            .filter(|&i| &agg.series[i].benchmark == b)
            .filter_map(|i| agg.measures.get(&(i, metric)).map(|st| (i, st.mean, interval(i, metric))))
            .collect();
        let hi = group.iter().map(|g| g.1).fold(f64::NEG_INFINITY, f64::max);
        let lo = group.iter().map(|g| g.1).fold(f64::INFINITY, f64::min);
        if group.len() < 2 || same(hi, lo) {
            return false;
        }
        let best = if super::spec::lower_is_better(metric) { lo } else { hi };
        let Some(&(_, mean, iv)) = group.iter().find(|g| g.0 == s) else { return false };
        let others: Vec<(f64, Option<(f64, f64)>)> = group.iter().filter(|g| g.0 != s).map(|g| (g.1, g.2)).collect();
        same(best, mean) && clear_of((mean, iv), &others)
    };

    let mut columns = vec!["method".to_string()];
    let mut groups = Vec::new();
    for b in &benchmarks {
        columns.extend(metrics.iter().map(|m| m.to_string()));
        groups.push((order.bench_name(b).to_string(), metrics.len()));
    }
    let mut rows = Vec::new();
    for (method, params) in &rows_keys {
        let mut cells = vec![Cell::Text(order.labels().series(method, params))];
        for b in &benchmarks {
            for &metric in &metrics {
                let cell = match find(b, method, params) {
                    None => Cell::Missing,
                    Some(s) => match agg.measures.get(&(s, metric)) {
                        None => Cell::Missing,
                        Some(stat) => Cell::Value { stat: *stat, bold: bold(s, metric), of: expected, interval: interval(s, metric) },
                    },
                };
                cells.push(cell);
            }
        }
        rows.push(Row::Cells(cells));
    }
    let named: Vec<&str> = metrics
        .iter()
        .map(|m| match *m {
            "P" => "final performance P (higher is better)",
            "F" => "forgetting F (lower is better)",
            "INT" => "intransigence INT (lower is better)",
            "BWT" => "backward transfer BWT (higher is better)",
            "FT" => "forward transfer FT against each task alone (Continual World; higher is better)",
            "AUC" => "area under the normalised curves during training AUC (higher is better)",
            _ => "forward transfer FWT (higher is better)",
        })
        .collect();
    let spread = super::aggregate::table_spread(spec.interval.as_ref(), expected);
    let listed = match named.split_last() {
        Some((last, [])) => last.to_string(),
        Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
        None => String::new(),
    };
    let title = format!("{} per benchmark; {spread}", capitalised(&listed));
    let table = Table { title, columns, groups, label_columns: 1, rows };

    // Tidy frame.
    let params: BTreeSet<&str> = agg.series.iter().flat_map(|s| s.params.keys().map(String::as_str)).collect();
    let mut tidy = TidyFrame::new(params);
    if spec.interval.is_some() {
        tidy = tidy.with_intervals();
    }
    let mut metric_col = Vec::new();
    for (i, s) in agg.series.iter().enumerate() {
        for &metric in &metrics {
            tidy.push_with(s, agg.measures.get(&(i, metric)), interval(i, metric));
            metric_col.push(metric.to_string());
        }
    }
    let frame = tidy.finish(vec![Column::new("metric".into(), metric_col)], expected)?;
    Ok(SummaryTable { table, frame })
}

/// `s` with its first letter in upper case.
fn capitalised(s: &str) -> String {
    let mut c = s.chars();
    c.next().map(|f| f.to_uppercase().chain(c).collect()).unwrap_or_default()
}
