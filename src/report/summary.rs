//! The summary table of the paper's Table 2: final performance P and forgetting F per
//! benchmark (column groups) and method with its grid point (rows).
//!
//! Bold: per benchmark, the highest P and the lowest F (least forgetting; negative F is
//! backward transfer), unless all values tie. A series a benchmark lacks, or a measure no seed of it has (a run
//! with a missing cell), prints `missing`.

use super::aggregate::{Aggregate, Order, TidyFrame, cmp_params};
use super::spec::SummaryTableSpec;
use super::table::{Cell, Row, Table};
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
    let metrics: Vec<&'static str> =
        spec.metrics.iter().map(|m| if m == "P" { "P" } else { "F" }).collect();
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

    // Best per (benchmark, metric): highest P, lowest F; only where at least two compete.
    let best = |b: &str, metric: &str| -> Option<f64> {
        let values: Vec<f64> = agg
            .series
            .iter()
            .enumerate()
            .filter(|(_, s)| s.benchmark == b)
            .filter_map(|(i, _)| agg.measures.get(&(i, metric)).map(|st| st.mean))
            .collect();
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        if values.len() < 2 || super::table::same(hi, lo) {
            return None;
        }
        Some(if metric == "P" { hi } else { lo })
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
            for metric in &metrics {
                let cell = match find(b, method, params) {
                    None => Cell::Missing,
                    Some(s) => match agg.measures.get(&(s, *metric)) {
                        None => Cell::Missing,
                        Some(stat) => {
                            Cell::Value { stat: *stat, bold: best(b, metric).is_some_and(|v| super::table::same(v, stat.mean)), of: expected }
                        }
                    },
                };
                cells.push(cell);
            }
        }
        rows.push(Row::Cells(cells));
    }
    let title = format!(
        "Final performance P (higher is better) and forgetting F (lower is better) per benchmark; {}",
        super::aggregate::over_seeds(expected)
    );
    let table = Table { title, columns, groups, label_columns: 1, rows };

    // Tidy frame.
    let params: BTreeSet<&str> = agg.series.iter().flat_map(|s| s.params.keys().map(String::as_str)).collect();
    let mut tidy = TidyFrame::new(params);
    let mut metric_col = Vec::new();
    for (i, s) in agg.series.iter().enumerate() {
        for metric in &metrics {
            tidy.push(s, agg.measures.get(&(i, *metric)));
            metric_col.push(metric.to_string());
        }
    }
    let frame = tidy.finish(vec![Column::new("metric".into(), metric_col)], expected)?;
    Ok(SummaryTable { table, frame })
}
