//! The P[m][n] table of the paper's Tables 1 and 3.
//!
//! The last `group_by` key makes the boxes (one per value, N columns "after task n" each);
//! the series that share everything else form a row block of N rows "evaluated task m".
//! Blocks are grouped in sections by benchmark (unless the boxes are the benchmarks) and
//! ordered by the other `group_by` keys. The best mean of each (benchmark, m, n) over the
//! table's blocks and boxes is bold (none where all tie). Cells: `-` where m > n, `missing`
//! where no seed has it — including a whole grid point that has not run, where the boxes are
//! a parameter's values. Where the boxes are methods or benchmarks, a block that has no
//! series for a box leaves it blank (arl has no `M`, so no ddqn-er box in its block).

use super::aggregate::{Aggregate, Intervals, Order, SeriesKey, Stat, TidyFrame, cmp_params, cmp_value};
use super::error::list;
use super::input::param_text;
use super::spec::{PnmLayout, PnmTableSpec};
use super::table::{Cell, Row, Table, clear_of, same};
use super::ReportError;
use polars::prelude::*;
use std::cmp::Ordering;
use std::collections::{BTreeSet, HashMap};

/// The value of `key` for a series: its benchmark, its method, or a parameter's text.
fn key_value(s: &SeriesKey, key: &str) -> Option<String> {
    match key {
        "benchmark" => Some(s.benchmark.clone()),
        "method" => Some(s.method.clone()),
        p => s.params.get(p).map(param_text),
    }
}

/// Compares two series by the value of `key` (benchmark/method by rank, params naturally).
fn cmp_key(order: &Order, a: &SeriesKey, b: &SeriesKey, key: &str) -> Ordering {
    match key {
        "benchmark" => order.cmp_benchmark(&a.benchmark, &b.benchmark),
        "method" => order.cmp_method(&a.method, &b.method),
        p => match (a.params.get(p), b.params.get(p)) {
            (Some(x), Some(y)) => cmp_value(x, y),
            (x, y) => x.is_some().cmp(&y.is_some()),
        },
    }
}

/// What a row block shares: the series key with the box key taken out.
fn block_key(s: &SeriesKey, box_key: &str) -> SeriesKey {
    let mut k = s.clone();
    match box_key {
        "benchmark" => k.benchmark.clear(),
        "method" => k.method.clear(),
        p => {
            k.params.remove(p);
        }
    }
    k
}

/// A built P[m][n] table: the table itself and its tidy CSV frame.
pub(crate) struct PnmTable {
    /// Rows and columns as laid out.
    pub table: Table,
    /// One row per series and cell m ≤ n (missing cells with a null mean).
    pub frame: DataFrame,
}

/// Builds the table of `spec` from the aggregate of its selected records.
pub(crate) fn build(
    spec: &PnmTableSpec,
    agg: &Aggregate,
    order: &Order,
    index: usize,
    task_names: &std::collections::BTreeMap<String, Vec<String>>,
) -> Result<PnmTable, ReportError> {
    let kind = "pnm_table";
    // `1 red · heavy` where the benchmark names its tasks, `1` otherwise.
    let task_label = |bench: &str, m: usize| match task_names.get(bench).and_then(|n| n.get(m - 1)) {
        Some(name) => format!("{m} {name}"),
        None => m.to_string(),
    };
    check_group_by(spec, agg, index)?;
    let box_key = spec.group_by.last().map(String::as_str).unwrap_or("method");
    let series: Vec<usize> = (0..agg.series.len())
        .filter(|&s| spec.group_by.iter().all(|k| key_value(&agg.series[s], k).is_some()))
        .collect();
    if series.is_empty() {
        return Err(ReportError::Spec {
            index,
            kind,
            message: format!("no series has all of group_by = [{}]", spec.group_by.join(", ")),
        });
    }
    let expected = series.iter().map(|&s| agg.seeds[s].len()).max().unwrap_or(0).max(agg.expected_seeds);

    let box_values = box_values(agg, order, &series, box_key);
    let box_label = |v: &str| match box_key {
        "benchmark" => order.bench_name(v).to_string(),
        "method" => order.method_name(v).to_string(),
        p => format!("{p}={v}"),
    };

    let blocks = row_blocks(spec, agg, order, &series, box_key);
    let n_max = series.iter().map(|&s| agg.n_tasks[s]).max().unwrap_or(1);
    // rows: the tasks trained, or every task a transfer probe evaluated
    let m_max = n_max.max(agg.eval_rows);

    // Cell contents per (block, box, m, n) before bolding.
    let block_label = |k: &SeriesKey| {
        let p: Vec<String> = k.params.iter().map(|(k, v)| format!("{k}={}", param_text(v))).collect();
        match (box_key == "method", p.is_empty()) {
            (true, true) => "no grid".to_string(),
            (true, false) => p.join(", "),
            (false, _) => order.labels().series(&k.method, &k.params),
        }
    };
    let member = |bi: usize, xi: usize| {
        blocks[bi].1.iter().copied().find(|&s| key_value(&agg.series[s], box_key).as_deref() == Some(&box_values[xi]))
    };
    // The interval of cell (m, n) of series `s` over its seeds, seeded by what it is of.
    let intervals = agg.intervals(spec.interval.as_ref());
    let interval = |s: usize, m: usize, n: usize| intervals.cells.get(&(s, m, n)).copied();
    let value = |s: usize, m: usize, n: usize, stat: &Stat| Cell::Value { stat: *stat, bold: false, of: expected, interval: interval(s, m, n) };
    let cell = |bi: usize, xi: usize, m: usize, n: usize| -> Cell {
        if m > n {
            // a transfer probe's task evaluated before training on it, else not part of
            // the protocol
            return member(bi, xi).and_then(|s| agg.cells.get(&(s, m, n)).map(|stat| value(s, m, n, stat))).unwrap_or(Cell::Dash);
        }
        // A block without a series for this box: a grid point that has not run (Missing)
        // where the boxes are a parameter's values; where they are methods or benchmarks,
        // the block simply has none (Empty), e.g. arl under a method box of ddqn-er (M=…).
        let Some(s) = member(bi, xi) else {
            return if box_key == "method" || box_key == "benchmark" { Cell::Empty } else { Cell::Missing };
        };
        if n > agg.n_tasks[s] {
            return Cell::Empty;
        }
        match agg.cells.get(&(s, m, n)) {
            Some(stat) => value(s, m, n, stat),
            None => Cell::Missing,
        }
    };
    let best = best_means(agg, &series);
    // Bold: the best mean of (benchmark, m, n) over the table's series; where intervals are
    // shown, only if its interval is clear of every other series' (`table::clear_of`).
    let others = |s: usize, m: usize, n: usize| -> Vec<(f64, Option<(f64, f64)>)> {
        series
            .iter()
            .copied()
            .filter(|&o| o != s && agg.series[o].benchmark == agg.series[s].benchmark)
            .filter_map(|o| agg.cells.get(&(o, m, n)).map(|st| (st.mean, interval(o, m, n))))
            .collect()
    };
    let mark = |c: Cell, member: Option<usize>, m: usize, n: usize| match (c, member) {
        (Cell::Value { stat, of, interval, .. }, Some(s)) => {
            let b = agg.series[s].benchmark.clone();
            let best_here = best.get(&(b, m, n)).is_some_and(|&(hi, lo)| !same(hi, lo) && same(stat.mean, hi));
            let bold = best_here && (interval.is_none() || clear_of((stat.mean, interval), &others(s, m, n)));
            Cell::Value { stat, bold, of, interval }
        }
        (c, _) => c,
    };

    let after: Vec<String> = (1..=n_max).map(|n| n.to_string()).collect();
    let mut rows = Vec::new();
    let mut section: Option<String> = None;
    let (columns, groups, label_columns) = match spec.layout {
        PnmLayout::Paper => {
            let mut cols = vec!["series".to_string(), "m".to_string()];
            let mut groups = Vec::new();
            for v in &box_values {
                cols.extend(after.iter().cloned());
                groups.push((box_label(v), n_max));
            }
            (cols, groups, 2)
        }
        PnmLayout::Stacked => {
            let mut cols = vec!["series".to_string(), box_key.to_string(), "m".to_string()];
            cols.extend(after.iter().cloned());
            (cols, vec![("after task n".to_string(), n_max)], 3)
        }
    };
    for (bi, (key, _)) in blocks.iter().enumerate() {
        if box_key != "benchmark" && section.as_deref() != Some(&key.benchmark) {
            section = Some(key.benchmark.clone());
            rows.push(Row::Section(order.bench_name(&key.benchmark).to_string()));
        } else if !rows.is_empty() {
            rows.push(Row::Rule);
        }
        let label = block_label(key);
        match spec.layout {
            PnmLayout::Paper => {
                for m in 1..=m_max {
                    let mut cells = vec![Cell::Text(if m == 1 { label.clone() } else { String::new() }), Cell::Text(task_label(&key.benchmark, m))];
                    for xi in 0..box_values.len() {
                        for n in 1..=n_max {
                            cells.push(mark(cell(bi, xi, m, n), member(bi, xi), m, n));
                        }
                    }
                    rows.push(Row::Cells(cells));
                }
            }
            PnmLayout::Stacked => {
                let present: Vec<(usize, &String)> = box_values
                    .iter()
                    .enumerate()
                    .filter(|&(xi, _)| member(bi, xi).is_some() || !matches!(box_key, "method" | "benchmark"))
                    .collect();
                for (k, &(xi, v)) in present.iter().enumerate() {
                    let first_box = k == 0;
                    if !first_box {
                        rows.push(Row::Rule);
                    }
                    for m in 1..=m_max {
                        let first = m == 1;
                        let mut cells = vec![
                            Cell::Text(if first && first_box { label.clone() } else { String::new() }),
                            Cell::Text(if first { box_label(v) } else { String::new() }),
                            Cell::Text(task_label(&key.benchmark, m)),
                        ];
                        for n in 1..=n_max {
                            cells.push(mark(cell(bi, xi, m, n), member(bi, xi), m, n));
                        }
                        rows.push(Row::Cells(cells));
                    }
                }
            }
        }
    }
    let not_shown = not_shown(spec, agg, order, &series);
    let spread = super::aggregate::table_spread(spec.interval.as_ref(), expected);
    let title = format!("P[m][n]: return on task m (rows) after training task n (columns), one box per {box_key}; {spread}{not_shown}");
    let table = Table { title, columns, groups, label_columns, rows };
    let frame = tidy_frame(agg, &series, expected, spec.interval.is_some().then_some(&intervals))?;
    Ok(PnmTable { table, frame })
}

/// Fails where a `group_by` key is neither `benchmark`, `method` nor a parameter of any series.
fn check_group_by(spec: &PnmTableSpec, agg: &Aggregate, index: usize) -> Result<(), ReportError> {
    let params: BTreeSet<&str> = agg.series.iter().flat_map(|s| s.params.keys().map(String::as_str)).collect();
    for key in &spec.group_by {
        if key != "benchmark" && key != "method" && !params.contains(key.as_str()) {
            let available = list(["benchmark", "method"].into_iter().chain(params.iter().copied()));
            return Err(ReportError::Unknown { index, kind: "pnm_table", what: "parameter", name: key.clone(), available });
        }
    }
    Ok(())
}

/// The boxes' values of `box_key` among `series`, in order.
fn box_values(agg: &Aggregate, order: &Order, series: &[usize], box_key: &str) -> Vec<String> {
    let mut boxes: Vec<usize> = Vec::new(); // a representative series per box value
    for &s in series {
        if !boxes.iter().any(|&b| key_value(&agg.series[b], box_key) == key_value(&agg.series[s], box_key)) {
            boxes.push(s);
        }
    }
    boxes.sort_by(|&a, &b| cmp_key(order, &agg.series[a], &agg.series[b], box_key));
    boxes.iter().map(|&s| key_value(&agg.series[s], box_key).unwrap_or_default()).collect()
}

/// The row blocks of `series` (what they share but the box key, with their members), in
/// order: by benchmark (unless the boxes are benchmarks), the other group_by keys, then
/// everything else.
fn row_blocks(spec: &PnmTableSpec, agg: &Aggregate, order: &Order, series: &[usize], box_key: &str) -> Vec<(SeriesKey, Vec<usize>)> {
    let mut blocks: Vec<(SeriesKey, Vec<usize>)> = Vec::new();
    for &s in series {
        let k = block_key(&agg.series[s], box_key);
        match blocks.iter_mut().find(|(b, _)| *b == k) {
            Some((_, members)) => members.push(s),
            None => blocks.push((k, vec![s])),
        }
    }
    let sort_keys: Vec<&str> = spec.group_by[..spec.group_by.len() - 1].iter().map(String::as_str).collect();
    blocks.sort_by(|(a, _), (b, _)| {
        let mut o = Ordering::Equal;
        if box_key != "benchmark" {
            o = order.cmp_benchmark(&a.benchmark, &b.benchmark);
        }
        for k in &sort_keys {
            o = o.then_with(|| cmp_key(order, a, b, k));
        }
        o.then_with(|| order.cmp_method(&a.method, &b.method)).then_with(|| cmp_params(&a.params, &b.params))
    });
    blocks
}

/// The highest and lowest mean of each (benchmark, m, n) over the cells of `series`.
fn best_means(agg: &Aggregate, series: &[usize]) -> HashMap<(String, usize, usize), (f64, f64)> {
    let mut best: HashMap<(String, usize, usize), (f64, f64)> = HashMap::new();
    for &s in series {
        for ((cs, m, n), stat) in agg.cells.iter().filter(|((cs, _, _), _)| *cs == s) {
            let e = best.entry((agg.series[*cs].benchmark.clone(), *m, *n)).or_insert((f64::NEG_INFINITY, f64::INFINITY));
            e.0 = e.0.max(stat.mean);
            e.1 = e.1.min(stat.mean);
        }
    }
    best
}

/// The title's note on the methods left out for lacking a group_by key (empty where none
/// is), so that no method vanishes silently.
fn not_shown(spec: &PnmTableSpec, agg: &Aggregate, order: &Order, series: &[usize]) -> String {
    let mut left_out: Vec<(String, Vec<&str>)> = Vec::new();
    for s in (0..agg.series.len()).filter(|s| !series.contains(s)) {
        let missing: Vec<&str> = spec.group_by.iter().map(String::as_str).filter(|k| key_value(&agg.series[s], k).is_none()).collect();
        let method = agg.series[s].method.clone();
        if !left_out.iter().any(|(m, _)| *m == method) {
            left_out.push((method, missing));
        }
    }
    if left_out.is_empty() {
        return String::new();
    }
    let parts: Vec<String> = left_out.iter().map(|(m, keys)| format!("{} (no {})", order.method_name(m), keys.join(", "))).collect();
    format!("; not shown, lacking a group_by key: {}", parts.join(", "))
}

/// The tidy CSV frame of the cells of `series`: benchmark, method, one column per parameter,
/// m, n, mean, std, seeds (how many contributed), of (how many a complete cell has).
fn tidy_frame(agg: &Aggregate, series: &[usize], expected: usize, intervals: Option<&Intervals>) -> Result<DataFrame, ReportError> {
    let params: BTreeSet<&str> = series.iter().flat_map(|&s| agg.series[s].params.keys().map(String::as_str)).collect();
    let mut frame = TidyFrame::new(params);
    if intervals.is_some() {
        frame = frame.with_intervals();
    }
    let (mut ms, mut ns) = (Vec::new(), Vec::new());
    for &s in series {
        for n in 1..=agg.n_tasks[s] {
            for m in 1..=n {
                frame.push_with(&agg.series[s], agg.cells.get(&(s, m, n)), intervals.and_then(|i| i.cells.get(&(s, m, n)).copied()));
                ms.push(m as u32);
                ns.push(n as u32);
            }
        }
    }
    frame.finish(vec![Column::new("m".into(), ms), Column::new("n".into(), ns)], expected)
}
