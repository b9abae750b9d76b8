//! From eval records to statistics over seeds.
//!
//! Each run (benchmark, method, params, seed) gets its own [`PerformanceMatrix`], from which
//! its final performance P and forgetting F follow; cells and measures are then aggregated
//! over the seeds of each series with polars (mean, sample std, n). A cell no seed has stays
//! missing — never zero — and a measure of a run with a missing cell it needs is missing for
//! that run, so it counts in no mean.
//!
//! The number of tasks N of a run is its `tasks` grid value where it has one, else the
//! largest trained task of any record of its benchmark: a run that stopped early shows its
//! later cells as missing rather than posing as a shorter run.

use super::error::list;
use super::interval::{Interval, IntervalSpec};
use super::spec::METRICS;
use super::input::{DeclaredSeries, EvalRecord, Labels, Params, series_label};
use super::ReportError;
use crate::protocol::PerformanceMatrix;
use polars::prelude::*;
use std::cmp::Ordering;
use std::collections::{BTreeMap, HashMap};

/// Mean, sample standard deviation and count of a value over seeds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Stat {
    /// Mean over the seeds that have the value.
    pub mean: f64,
    /// Sample standard deviation (ddof 1); `None` for a single seed.
    pub std: Option<f64>,
    /// How many seeds have the value.
    pub n: usize,
}

/// What a value with a spread stands for, for captions: `mean ± std over n = 3 seeds`, or
/// `one seed` (no ± where there is nothing to spread).
pub(crate) fn over_seeds(n: usize) -> String {
    match n {
        0 | 1 => "one seed".to_string(),
        n => format!("mean ± std over n = {n} seeds"),
    }
}

/// What a table's values stand for, for captions: the interval an entry asks for and what
/// bold means with it, else [`over_seeds`].
pub(crate) fn table_spread(interval: Option<&IntervalSpec>, n: usize) -> String {
    match interval {
        Some(iv) => format!("{}; bold: the best, where its interval overlaps no other's", iv.caption()),
        None => over_seeds(n),
    }
}

/// What a mean stands for, for captions of figures without a spread: `mean over n = 3
/// seeds`, or `one seed`.
pub(crate) fn over_seeds_mean(n: usize) -> String {
    match n {
        0 | 1 => "one seed".to_string(),
        n => format!("mean over n = {n} seeds"),
    }
}

/// The number of distinct seeds of `seeds`.
pub(crate) fn distinct_seeds(seeds: impl IntoIterator<Item = u64>) -> usize {
    seeds.into_iter().collect::<std::collections::BTreeSet<u64>>().len()
}

/// One measure of one run computed outside its matrix P[m][n] (`FT`, `AUC`: from the curves
/// during training, `transfer.rs`), handed to [`aggregate`] beside the eval records.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RunMeasure {
    /// Benchmark name.
    pub benchmark: String,
    /// The method's name in the pipeline.
    pub method: String,
    /// The grid values of the series.
    pub params: Params,
    /// The run's seed.
    pub seed: u64,
    /// A name of [`METRICS`].
    pub metric: &'static str,
    /// Its value.
    pub value: f64,
}

/// One point of the grid: what tells series apart.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SeriesKey {
    /// Benchmark name.
    pub benchmark: String,
    /// Method name.
    pub method: String,
    /// Grid values.
    pub params: Params,
}

impl SeriesKey {
    /// `method (M=5000)`.
    pub fn label(&self) -> String {
        series_label(&self.method, &self.params)
    }
}

/// Orders JSON values naturally: numbers by value, strings by text, the rest by their JSON.
pub(crate) fn cmp_value(a: &serde_json::Value, b: &serde_json::Value) -> Ordering {
    use serde_json::Value::*;
    match (a, b) {
        (Number(x), Number(y)) => {
            let (x, y) = (x.as_f64().unwrap_or(f64::NAN), y.as_f64().unwrap_or(f64::NAN));
            x.total_cmp(&y)
        }
        (String(x), String(y)) => x.cmp(y),
        _ => a.to_string().cmp(&b.to_string()),
    }
}

/// Orders parameter maps key by key with [`cmp_value`].
pub(crate) fn cmp_params(a: &Params, b: &Params) -> Ordering {
    let mut ia = a.iter();
    let mut ib = b.iter();
    loop {
        match (ia.next(), ib.next()) {
            (None, None) => return Ordering::Equal,
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some((ka, va)), Some((kb, vb))) => {
                let o = ka.cmp(kb).then_with(|| cmp_value(va, vb));
                if o != Ordering::Equal {
                    return o;
                }
            }
        }
    }
}

/// How series are shown: first-appearance ranks of benchmarks and methods, so tables follow
/// the pipeline's order, and their display names (the pipeline's `label:`s).
#[derive(Debug, Default, Clone)]
pub(crate) struct Order {
    benchmarks: Vec<String>,
    methods: Vec<String>,
    labels: Labels,
}

impl Order {
    /// Ranks from the order names first appear in.
    pub fn new<'a>(pairs: impl IntoIterator<Item = (&'a str, &'a str)>) -> Self {
        let mut o = Order::default();
        for (b, m) in pairs {
            if !o.benchmarks.iter().any(|x| x == b) {
                o.benchmarks.push(b.to_string());
            }
            if !o.methods.iter().any(|x| x == m) {
                o.methods.push(m.to_string());
            }
        }
        o
    }

    /// The same order, showing names by `labels`.
    pub fn with_labels(mut self, labels: &Labels) -> Self {
        self.labels = labels.clone();
        self
    }

    /// The display names.
    pub fn labels(&self) -> &Labels {
        &self.labels
    }

    /// The display name of benchmark `name`.
    pub fn bench_name<'a>(&'a self, name: &'a str) -> &'a str {
        self.labels.benchmark(name)
    }

    /// The display name of method `name`.
    pub fn method_name<'a>(&'a self, name: &'a str) -> &'a str {
        self.labels.method(name)
    }

    /// The display label of a series: `ARL (ours)`, `DDQN+ER (M=5000)`.
    pub fn label(&self, key: &SeriesKey) -> String {
        self.labels.series(&key.method, &key.params)
    }

    /// Benchmarks in order.
    pub fn benchmarks(&self) -> &[String] {
        &self.benchmarks
    }

    fn rank(list: &[String], name: &str) -> usize {
        list.iter().position(|x| x == name).unwrap_or(usize::MAX)
    }

    /// Compares two series: benchmark rank, method rank, then params.
    pub fn cmp(&self, a: &SeriesKey, b: &SeriesKey) -> Ordering {
        Self::rank(&self.benchmarks, &a.benchmark)
            .cmp(&Self::rank(&self.benchmarks, &b.benchmark))
            .then_with(|| a.benchmark.cmp(&b.benchmark))
            .then_with(|| Self::rank(&self.methods, &a.method).cmp(&Self::rank(&self.methods, &b.method)))
            .then_with(|| a.method.cmp(&b.method))
            .then_with(|| cmp_params(&a.params, &b.params))
    }

    /// The distinct series of `items` (benchmark, method, grid values), each once, in this
    /// order: the lines of a figure and their legend.
    pub fn series<'a>(&self, items: impl IntoIterator<Item = (&'a str, &'a str, &'a Params)>) -> Vec<SeriesKey> {
        let mut series: Vec<SeriesKey> = Vec::new();
        for (benchmark, method, params) in items {
            if !series.iter().any(|k| k.benchmark == benchmark && k.method == method && &k.params == params) {
                series.push(SeriesKey { benchmark: benchmark.to_string(), method: method.to_string(), params: params.clone() });
            }
        }
        series.sort_by(|a, b| self.cmp(a, b));
        series
    }

    /// Compares two method names by rank.
    pub fn cmp_method(&self, a: &str, b: &str) -> Ordering {
        Self::rank(&self.methods, a).cmp(&Self::rank(&self.methods, b)).then_with(|| a.cmp(b))
    }

    /// Compares two benchmark names by rank.
    pub fn cmp_benchmark(&self, a: &str, b: &str) -> Ordering {
        Self::rank(&self.benchmarks, a).cmp(&Self::rank(&self.benchmarks, b)).then_with(|| a.cmp(b))
    }
}

/// The values over seeds behind an [`Aggregate`]'s statistics, each list in seed order.
#[derive(Debug, Clone, Default)]
pub(crate) struct Values {
    /// Per (series, m, n), as [`Aggregate::cells`].
    pub cells: HashMap<(usize, usize, usize), Vec<f64>>,
    /// Per (series, metric), as [`Aggregate::measures`]: (seed, value) of each run that has it.
    pub measures: HashMap<(usize, &'static str), Vec<(u64, f64)>>,
}

/// The intervals over seeds of an [`Aggregate`]'s cells and measures, each computed once
/// ([`Aggregate::intervals`]); absent where a value has fewer than two seeds.
#[derive(Debug, Clone, Default)]
pub(crate) struct Intervals {
    /// Per (series, m, n).
    pub cells: HashMap<(usize, usize, usize), Interval>,
    /// Per (series, metric).
    pub measures: HashMap<(usize, &'static str), Interval>,
}

/// Eval records aggregated over seeds, per series.
#[derive(Debug, Clone)]
pub(crate) struct Aggregate {
    /// The series, in report order.
    pub series: Vec<SeriesKey>,
    /// Seeds of each series (sorted).
    pub seeds: Vec<Vec<u64>>,
    /// N of each series.
    pub n_tasks: Vec<usize>,
    /// Per (series, m, n), 1-based: the cell's statistics; absent where no seed has it.
    /// Cells with m > n come from a transfer probe (`eval_tasks: all`): a task evaluated
    /// before it was trained; no measure uses them.
    pub cells: HashMap<(usize, usize, usize), Stat>,
    /// The highest task m evaluated in any series (N, or more in a transfer probe).
    pub eval_rows: usize,
    /// Per (series, metric of [`METRICS`]): the measure's statistics over the runs that have it.
    pub measures: HashMap<(usize, &'static str), Stat>,
    /// The seeds' values behind each cell and each measure, in seed order (for intervals).
    pub values: Values,
    /// How many seeds a complete cell averages: the pipeline's seeds, or where the input does
    /// not say, the most any series has.
    pub expected_seeds: usize,
}

/// Every series of `declared` and `evals`, each once, in report order.
fn series_in_order(evals: &[&EvalRecord], declared: &[&DeclaredSeries], order: &Order) -> Vec<SeriesKey> {
    let mut series: Vec<SeriesKey> = Vec::new();
    let keys = declared
        .iter()
        .map(|d| SeriesKey { benchmark: d.benchmark.clone(), method: d.method.clone(), params: d.params.clone() })
        .chain(evals.iter().map(|r| SeriesKey { benchmark: r.benchmark.clone(), method: r.method.clone(), params: r.params.clone() }));
    for key in keys {
        if !series.contains(&key) {
            series.push(key);
        }
    }
    series.sort_by(|a, b| order.cmp(a, b));
    series
}

/// Fails on a record of task 0 or of a return that is not finite, naming its run.
fn check_records(evals: &[&EvalRecord]) -> Result<(), ReportError> {
    for r in evals {
        // m > n: a transfer probe (`eval_tasks: all`) evaluated a task not trained yet; n = 0:
        // the initial agent (`eval_initial`)
        if r.eval_task == 0 {
            return Err(ReportError::Input(format!(
                "{} {} seed {} (run {}): evaluated task m = {} after task n = {}: need m ≥ 1",
                r.benchmark, series_label(&r.method, &r.params), r.seed, r.run_id, r.eval_task, r.trained_task
            )));
        }
        if !r.mean_return.is_finite() {
            return Err(ReportError::Input(format!(
                "{} {} seed {} (run {}): mean return of P[{}][{}] is {}",
                r.benchmark, series_label(&r.method, &r.params), r.seed, r.run_id, r.eval_task, r.trained_task, r.mean_return
            )));
        }
    }
    Ok(())
}

/// N of each series: what its declaration or its `tasks` grid value says, else the highest task
/// trained on its benchmark (at least 1).
fn tasks_of_series(series: &[SeriesKey], evals: &[&EvalRecord], declared: &[&DeclaredSeries]) -> Vec<usize> {
    let mut n_bench: BTreeMap<&str, usize> = BTreeMap::new();
    for r in evals {
        let e = n_bench.entry(r.benchmark.as_str()).or_insert(0);
        *e = (*e).max(r.trained_task);
    }
    series
        .iter()
        .map(|s| {
            let from_decl = declared
                .iter()
                .find(|d| d.benchmark == s.benchmark && d.method == s.method && d.params == s.params)
                .map(|d| d.tasks);
            let from_grid = s.params.get("tasks").and_then(|v| v.as_u64()).map(|t| t as usize);
            let seen = n_bench.get(s.benchmark.as_str()).copied().unwrap_or(0);
            from_decl.or(from_grid).unwrap_or(seen).max(1)
        })
        .collect()
}

/// Checks the records and aggregates them; `order` decides the order of the series.
/// `declared_seeds` is the number of seeds the pipeline runs (0: unknown).
/// Every `declared` series is part of the result, with missing cells where no record has
/// them.
pub(crate) fn aggregate(
    evals: &[&EvalRecord],
    declared: &[&DeclaredSeries],
    run_measures: &[&RunMeasure],
    order: &Order,
    declared_seeds: usize,
) -> Result<Aggregate, ReportError> {
    let series = series_in_order(evals, declared, order);
    let index_of = |r: &EvalRecord| {
        series.iter().position(|s| s.benchmark == r.benchmark && s.method == r.method && s.params == r.params)
    };

    check_records(evals)?;
    let n_tasks = tasks_of_series(&series, evals, declared);

    // One matrix per run.
    // Per (series, seed): the run's matrix and the run id behind each (m, n), for messages.
    type Run<'a> = (PerformanceMatrix, HashMap<(usize, usize), &'a str>);
    let mut runs: BTreeMap<(usize, u64), Run> = BTreeMap::new();
    // (series, seed, m, n, value) of the cells with m > n
    let mut unseen: Vec<(usize, u64, usize, usize, f64)> = Vec::new();
    // (series, seed, m) → a reference run's return on task m (task m trained alone)
    let mut alone: HashMap<(usize, u64, usize), f64> = HashMap::new();
    for r in evals {
        let s = index_of(r).ok_or_else(|| ReportError::Input("series lookup failed".into()))?;
        if r.reference {
            alone.insert((s, r.seed, r.eval_task), r.mean_return);
            continue;
        }
        let n = n_tasks[s];
        if r.trained_task > n {
            return Err(ReportError::Input(format!(
                "{} {} seed {} (run {}): trained task n = {} but the grid says tasks = {n}",
                r.benchmark, series[s].label(), r.seed, r.run_id, r.trained_task
            )));
        }
        let (matrix, ids) = runs.entry((s, r.seed)).or_insert_with(|| (PerformanceMatrix::new(n), HashMap::new()));
        if let Some(prev) = ids.insert((r.eval_task, r.trained_task), r.run_id.as_str()) {
            return Err(ReportError::Input(format!(
                "{} {} seed {}: P[{}][{}] is given twice (runs {prev} and {})",
                r.benchmark, series[s].label(), r.seed, r.eval_task, r.trained_task, r.run_id
            )));
        }
        if r.eval_task > r.trained_task {
            unseen.push((s, r.seed, r.eval_task, r.trained_task, r.mean_return));
        } else {
            matrix.set(r.eval_task - 1, r.trained_task - 1, r.mean_return);
        }
    }

    // (series, seed) → the measures computed outside the matrix (FT, AUC), in METRICS order
    let mut outside_matrix: HashMap<(usize, u64), Vec<(u32, f64)>> = HashMap::new();
    for r in run_measures {
        let Some(s) = series.iter().position(|s| s.benchmark == r.benchmark && s.method == r.method && s.params == r.params) else { continue };
        let Some(code) = METRICS.iter().position(|m| *m == r.metric) else { continue };
        outside_matrix.entry((s, r.seed)).or_default().push((code as u32, r.value));
    }
    for v in outside_matrix.values_mut() {
        v.sort_by_key(|p| p.0);
    }
    let mut seeds = vec![Vec::new(); series.len()];
    // Long tables: one row per present cell, one per present measure.
    let (mut c_series, mut c_m, mut c_n, mut c_v) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut m_series, mut m_metric, mut m_v) = (Vec::new(), Vec::new(), Vec::new());
    let mut values = Values::default();
    for (&(s, seed), (matrix, _)) in &runs {
        seeds[s].push(seed);
        let n = matrix.n_tasks();
        for k in 0..n {
            for m in 0..=k {
                if let Some(v) = matrix.get(m, k) {
                    values.cells.entry((s, m + 1, k + 1)).or_default().push(v);
                    c_series.push(s as u32);
                    c_m.push(m as u32 + 1);
                    c_n.push(k as u32 + 1);
                    c_v.push(v);
                }
            }
        }
        for &(us, _, m, n, v) in unseen.iter().filter(|u| u.0 == s && u.1 == seed) {
            values.cells.entry((us, m, n)).or_default().push(v);
            c_series.push(us as u32);
            c_m.push(m as u32);
            c_n.push(n as u32);
            c_v.push(v);
        }
        // FWT (GEM): 1/(N−1) Σ_{m≥2} (P[m][m−1] − b_m), from the cells outside the triangle
        // (task m before it is trained, and b_m = P[m][0] of the initial agent).
        let outside: HashMap<(usize, usize), f64> =
            unseen.iter().filter(|u| u.0 == s && u.1 == seed).map(|&(_, _, m, n, v)| ((m, n), v)).collect();
        let fwt = (n >= 2)
            .then(|| (2..=n).map(|m| Some(outside.get(&(m, m - 1))? - outside.get(&(m, 0))?)).sum::<Option<f64>>())
            .flatten()
            .map(|sum| sum / (n - 1) as f64);
        // INT (Chaudhry et al. 2018): 1/(N−1) Σ_{m≥2} (P_alone[m] − P[m][m]), how much less
        // well the sequence lets task m be learnt than training it alone from the init (task 1
        // alone is the run's own first task, so its term is 0 and left out).
        let int = (n >= 2)
            .then(|| (2..=n).map(|m| Some(alone.get(&(s, seed, m))? - matrix.get(m - 1, m - 1)?)).sum::<Option<f64>>())
            .flatten()
            .map(|sum| sum / (n - 1) as f64);
        let of_matrix = [(0u32, matrix.final_performance()), (1, matrix.forgetting()), (2, matrix.backward_transfer()), (3, fwt), (4, int)];
        let outside = outside_matrix.get(&(s, seed)).into_iter().flatten().map(|&(code, v)| (code, Some(v)));
        for (code, value) in of_matrix.into_iter().chain(outside) {
            if let Some(v) = value {
                values.measures.entry((s, METRICS[code as usize])).or_default().push((seed, v));
                m_series.push(s as u32);
                m_metric.push(code);
                m_v.push(v);
            }
        }
    }

    let cell_df = df!("series" => c_series, "m" => c_m, "n" => c_n, "value" => c_v)?;
    let mut cells = HashMap::new();
    for (keys, stat) in group_stats(&cell_df, &["series", "m", "n"])? {
        cells.insert((keys[0] as usize, keys[1] as usize, keys[2] as usize), stat);
    }
    let measure_df = df!("series" => m_series, "metric" => m_metric, "value" => m_v)?;
    let mut measures = HashMap::new();
    for (keys, stat) in group_stats(&measure_df, &["series", "metric"])? {
        measures.insert((keys[0] as usize, METRICS[keys[1] as usize]), stat);
    }
    let expected_seeds = seeds.iter().map(Vec::len).max().unwrap_or(0).max(declared_seeds);
    let eval_rows = cells.keys().map(|&(_, m, _)| m).chain(n_tasks.iter().copied()).max().unwrap_or(1);
    Ok(Aggregate { series, seeds, n_tasks, cells, measures, values, eval_rows, expected_seeds })
}

impl Aggregate {
    /// The intervals of every cell and measure that `interval` asks for (none without it),
    /// each seeded by what it is of: the benchmark, the series and the cell (`P[m][n]`) or
    /// metric, so a value has one interval in every entry that shows it.
    pub fn intervals(&self, interval: Option<&IntervalSpec>) -> Intervals {
        let Some(iv) = interval else { return Intervals::default() };
        let of = |s: usize, what: &str| format!("{}\n{}\n{what}", self.series[s].benchmark, self.series[s].label());
        let cells = self
            .values
            .cells
            .iter()
            .filter_map(|(&(s, m, n), v)| Some(((s, m, n), iv.of(v, &of(s, &format!("P[{m}][{n}]")))?)))
            .collect();
        let measures = self
            .values
            .measures
            .iter()
            .filter_map(|(&(s, metric), v)| {
                let v: Vec<f64> = v.iter().map(|(_, x)| *x).collect();
                Some(((s, metric), iv.of(&v, &of(s, metric))?))
            })
            .collect();
        Intervals { cells, measures }
    }
}

/// Mean, std (ddof 1) and count of `value` per group of the u32 columns `by`.
///
/// The eager aggregations of polars are marked deprecated in favour of its lazy API; lazy
/// costs minutes of build time and a cloud stack (README, "Dependencies"), and these three are all a
/// report needs.
#[allow(deprecated)]
pub(crate) fn group_stats(df: &DataFrame, by: &[&str]) -> Result<Vec<(Vec<u32>, Stat)>, ReportError> {
    if df.height() == 0 {
        return Ok(Vec::new());
    }
    let groups = df.group_by_stable(by.iter().copied())?;
    let groups = groups.select(["value"]);
    let mean = groups.mean()?;
    let std = groups.std(1)?;
    let count = groups.count()?;
    let mean_col = mean.column("value_mean")?.f64()?;
    let std_col = std.column("value_agg_std")?.f64()?;
    let count_col = count.column("value_count")?.cast(&DataType::UInt64)?;
    let count_col = count_col.u64()?;
    let key_cols: Vec<&UInt32Chunked> =
        by.iter().map(|k| mean.column(k).and_then(|c| c.u32())).collect::<Result<_, _>>()?;
    let mut out = Vec::with_capacity(mean.height());
    for i in 0..mean.height() {
        let keys: Option<Vec<u32>> = key_cols.iter().map(|c| c.get(i)).collect();
        let (Some(keys), Some(m), Some(n)) = (keys, mean_col.get(i), count_col.get(i)) else {
            return Err(ReportError::Input(format!("aggregation over {} lost a group key", by.join(", "))));
        };
        let n = n as usize;
        let std = if n > 1 { std_col.get(i) } else { None };
        out.push((keys, Stat { mean: m, std, n }));
    }
    Ok(out)
}

/// Records that belong to a benchmark and a method.
pub(crate) trait Named {
    /// (benchmark, method).
    fn names(&self) -> (&str, &str);
}

impl Named for EvalRecord {
    fn names(&self) -> (&str, &str) {
        (&self.benchmark, &self.method)
    }
}

impl Named for super::input::TrainEpisode {
    fn names(&self) -> (&str, &str) {
        (&self.benchmark, &self.method)
    }
}

impl Named for super::input::DeclaredSeries {
    fn names(&self) -> (&str, &str) {
        (&self.benchmark, &self.method)
    }
}

impl Named for super::input::CurveRecord {
    fn names(&self) -> (&str, &str) {
        (&self.benchmark, &self.method)
    }
}

impl Named for super::input::TaskCost {
    fn names(&self) -> (&str, &str) {
        (&self.benchmark, &self.method)
    }
}

impl Named for super::input::ImageGrid {
    fn names(&self) -> (&str, &str) {
        (&self.benchmark, &self.method)
    }
}

/// Keeps the records of the named benchmarks and methods (all where a list is empty);
/// a name neither a record nor the `declared` grid has is an error listing the names that
/// exist.
pub(crate) fn select<'a, T: Named>(
    items: &'a [T],
    declared: &[super::input::DeclaredSeries],
    benchmarks: &[String],
    methods: &[String],
    index: usize,
    kind: &'static str,
) -> Result<Vec<&'a T>, ReportError> {
    let order = Order::new(declared.iter().map(Named::names).chain(items.iter().map(Named::names)));
    for b in benchmarks {
        if !order.benchmarks.contains(b) {
            return Err(ReportError::Unknown { index, kind, what: "benchmark", name: b.clone(), available: list(&order.benchmarks) });
        }
    }
    for m in methods {
        if !order.methods.contains(m) {
            return Err(ReportError::Unknown { index, kind, what: "method", name: m.clone(), available: list(&order.methods) });
        }
    }
    Ok(items
        .iter()
        .filter(|r| {
            let (b, m) = r.names();
            (benchmarks.is_empty() || benchmarks.iter().any(|x| x == b))
                && (methods.is_empty() || methods.iter().any(|x| x == m))
        })
        .collect())
}

/// A column of floats with nulls.
type Nullable = Vec<Option<f64>>;

/// The tidy CSV frames of the tables (one row per cell): `benchmark`, `method` and one column
/// per grid parameter first, then the table's own columns, then `mean`, `std`, `lower` and `upper` where the table shows intervals, `seeds` (how
/// many seeds contributed) and `of` (how many a complete cell has).
pub(crate) struct TidyFrame<'a> {
    params: Vec<&'a str>,
    benchmark: Vec<String>,
    method: Vec<String>,
    param_cols: Vec<Vec<Option<String>>>,
    mean: Vec<Option<f64>>,
    std: Vec<Option<f64>>,
    /// The intervals' bounds, where the table shows intervals (`lower`, `upper` columns).
    bounds: Option<(Nullable, Nullable)>,
    seeds: Vec<u32>,
}

impl<'a> TidyFrame<'a> {
    /// An empty frame with one column per name of `params`, in their order.
    pub fn new(params: impl IntoIterator<Item = &'a str>) -> Self {
        let params: Vec<&str> = params.into_iter().collect();
        let param_cols = vec![Vec::new(); params.len()];
        TidyFrame { params, benchmark: Vec::new(), method: Vec::new(), param_cols, mean: Vec::new(), std: Vec::new(), bounds: None, seeds: Vec::new() }
    }

    /// The same frame with `lower` and `upper` columns, for a table that shows intervals.
    pub fn with_intervals(mut self) -> Self {
        self.bounds = Some((Vec::new(), Vec::new()));
        self
    }

    /// [`TidyFrame::push`], with the row's interval (`None`: none, for one seed or a missing
    /// value); ignored by a frame without intervals.
    pub fn push_with(&mut self, key: &SeriesKey, stat: Option<&Stat>, interval: Option<(f64, f64)>) {
        self.push(key, stat);
        if let Some((lower, upper)) = self.bounds.as_mut() {
            lower.push(interval.map(|i| i.0));
            upper.push(interval.map(|i| i.1));
        }
    }

    /// Adds the shared columns of one row: the series and its statistic (`None`: missing).
    pub fn push(&mut self, key: &SeriesKey, stat: Option<&Stat>) {
        self.benchmark.push(key.benchmark.clone());
        self.method.push(key.method.clone());
        for (col, p) in self.param_cols.iter_mut().zip(&self.params) {
            col.push(key.params.get(*p).map(super::input::param_text));
        }
        self.mean.push(stat.map(|s| s.mean));
        self.std.push(stat.and_then(|s| s.std));
        self.seeds.push(stat.map_or(0, |s| s.n as u32));
    }

    /// The frame, with the table's own columns `own` (one value per row pushed) in the middle.
    pub fn finish(self, own: Vec<Column>, expected: usize) -> Result<DataFrame, ReportError> {
        let height = self.benchmark.len();
        let mut cols = vec![Column::new("benchmark".into(), self.benchmark), Column::new("method".into(), self.method)];
        for (col, p) in self.param_cols.into_iter().zip(&self.params) {
            cols.push(Column::new((*p).into(), col));
        }
        cols.extend(own);
        cols.push(Column::new("mean".into(), self.mean));
        cols.push(Column::new("std".into(), self.std));
        if let Some((lower, upper)) = self.bounds {
            cols.push(Column::new("lower".into(), lower));
            cols.push(Column::new("upper".into(), upper));
        }
        cols.push(Column::new("seeds".into(), self.seeds));
        cols.push(Column::new("of".into(), vec![expected as u32; height]));
        Ok(DataFrame::new(height, cols)?)
    }
}
