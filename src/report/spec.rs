//! The `reports:` entries of a pipeline file: which tables and figures to render.
//!
//! ```yaml
//! reports:
//!   - {kind: pnm_table, group_by: [benchmark, chi], layout: paper}
//!   - {kind: summary_table, metrics: [P, F]}
//!   - {kind: curves}
//!   - {kind: heatmaps}
//!   - {kind: centroids}
//!   - {kind: top_td}
//!   - {kind: task_costs}
//! ```
//!
//! Every entry may restrict itself to some `benchmarks` and `methods` (empty: all) and may
//! set the file `name` its outputs are written under. Names of benchmarks, methods,
//! parameters and metrics are checked against the data at render time: a name the data lacks
//! is an error that lists what exists.

use super::ReportError;
use super::interval::IntervalSpec;

/// One entry of a pipeline's `reports:` list.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ReportSpec {
    /// The paper's Table 1 / Table 3 layout: P[m][n] per benchmark, one box per value.
    PnmTable(PnmTableSpec),
    /// The paper's Table 2 layout: P and F per benchmark and method.
    SummaryTable(SummaryTableSpec),
    /// Learning curves: training return over env steps, a band over seeds, task boundaries.
    Curves(CurvesSpec),
    /// P[m][n] heat maps, one panel per method and grid point.
    Heatmaps(HeatmapsSpec),
    /// GMM centroids as image grids (paper Fig. 6).
    Centroids(ImagesSpec),
    /// The highest-|TD| samples of a wake phase as image grids (paper Fig. 7).
    TopTd(ImagesSpec),
    /// Time and memory per task against the task index, one line per method (the scale
    /// check of the paper's claim that ARL needs constant time and memory per task).
    TaskCosts(TaskCostsSpec),
    /// P and F (with intervals) against each grid axis, one panel per axis and metric, one
    /// figure per benchmark: Table 3 as a figure.
    AblationPlot(AblationPlotSpec),
    /// Final returns normalised per task (random policy 0, scripted controller 1): their mean
    /// and interquartile mean over tasks × seeds, with stratified-bootstrap intervals.
    AggregateScores(NormalisedSpec),
    /// The fraction of runs (task × seed) whose normalised final return exceeds τ, against τ,
    /// one line per method with a stratified-bootstrap band (rliable's performance profile).
    PerformanceProfile(NormalisedSpec),
    /// Every series' measures minus a reference series', paired seed by seed, with
    /// t-intervals and a reading (`inside the noise`).
    Differences(DifferencesSpec),
    /// Each task's greedy return over the whole sequence (`defaults.eval_every`), one panel
    /// per method, task boundaries dashed, bands over seeds.
    TaskCurves(TaskCurvesSpec),
}

/// Task curves (`task_curves`), one figure per benchmark.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskCurvesSpec {
    /// File stem prefix (default `task-curves`; the benchmark is appended).
    pub name: Option<String>,
    /// Bands: this interval over seeds (as for `summary_table`); none: ± one std.
    pub interval: Option<IntervalSpec>,
    /// Benchmarks to include (empty: all).
    pub benchmarks: Vec<String>,
    /// Methods to include (empty: all).
    pub methods: Vec<String>,
}

/// The series every other is compared against (`against:` of `differences`).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeriesRef {
    /// Its method's name in the pipeline.
    pub method: String,
    /// Its grid values (empty for a method without a grid).
    #[serde(default)]
    pub params: super::input::Params,
}

/// Paired differences against one series (`differences`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DifferencesSpec {
    /// File stem (default `differences`).
    pub name: Option<String>,
    /// The reference series: `{method: ddqn-er, params: {M: 50000}}`.
    pub against: SeriesRef,
    /// Among `P`, `F`, `BWT`, `FWT`; default `[P, F]`.
    pub metrics: Vec<String>,
    /// Coverage of the t-intervals, in (0, 1); default 0.95.
    pub level: f64,
    /// Benchmarks to include (empty: all).
    pub benchmarks: Vec<String>,
    /// Methods to include besides the reference's (empty: all).
    pub methods: Vec<String>,
}

impl Default for DifferencesSpec {
    fn default() -> Self {
        DifferencesSpec {
            name: None,
            against: Default::default(),
            metrics: vec!["P".into(), "F".into()],
            level: 0.95,
            benchmarks: Vec::new(),
            methods: Vec::new(),
        }
    }
}

/// Normalised final scores (`aggregate_scores`, `performance_profile`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NormalisedSpec {
    /// File stem (default `aggregate-scores`, or `profile` with the benchmark appended).
    pub name: Option<String>,
    /// The intervals: a stratified bootstrap (seeds resampled within each task), `method:
    /// bootstrap` only; default level 0.95 and 4000 resamples.
    pub interval: IntervalSpec,
    /// Benchmarks to include (empty: all).
    pub benchmarks: Vec<String>,
    /// Methods to include (empty: all).
    pub methods: Vec<String>,
}

impl Default for NormalisedSpec {
    fn default() -> Self {
        NormalisedSpec {
            name: None,
            interval: IntervalSpec { method: super::interval::IntervalMethod::Bootstrap, ..IntervalSpec::default() },
            benchmarks: Vec::new(),
            methods: Vec::new(),
        }
    }
}

/// Measures against grid axes (`ablation_plot`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AblationPlotSpec {
    /// File stem prefix (default `ablation`; the benchmark is appended).
    pub name: Option<String>,
    /// The grid parameters to draw against, one column of panels each (empty: every grid
    /// parameter of the selected series).
    pub axes: Vec<String>,
    /// One row of panels each, among `P`, `F`, `BWT` and `FWT`; default `[P, F]`.
    pub metrics: Vec<String>,
    /// Error bars: this interval over seeds (as for `summary_table`); none: ± one std.
    pub interval: Option<IntervalSpec>,
    /// Benchmarks to include (empty: all).
    pub benchmarks: Vec<String>,
    /// Methods to include (empty: all).
    pub methods: Vec<String>,
}

impl Default for AblationPlotSpec {
    fn default() -> Self {
        AblationPlotSpec { name: None, axes: Vec::new(), metrics: vec!["P".into(), "F".into()], interval: None, benchmarks: Vec::new(), methods: Vec::new() }
    }
}

/// Time per train stage and the agent's memory after it, one figure per benchmark.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskCostsSpec {
    /// File stem prefix (default `task-costs`; the benchmark is appended).
    pub name: Option<String>,
    /// Benchmarks to include (empty: all).
    pub benchmarks: Vec<String>,
    /// Methods to include (empty: all).
    pub methods: Vec<String>,
}

/// How the boxes of a P[m][n] table are arranged.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PnmLayout {
    /// The paper's: boxes side by side, N columns each.
    #[default]
    Paper,
    /// One box below the other (for many boxes): N columns in all.
    Stacked,
}

/// A P[m][n] table (paper Tables 1 and 3).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PnmTableSpec {
    /// File stem of the outputs (default `pnm-<last group_by key>`).
    pub name: Option<String>,
    /// Keys among `benchmark`, `method` and the grid's parameter names. The last key makes
    /// the boxes (one per value); rows are grouped by the others, then by everything else
    /// that tells series apart. Records lacking a named parameter are left out of the table.
    pub group_by: Vec<String>,
    /// Boxes side by side (`paper`) or stacked (`stacked`).
    pub layout: PnmLayout,
    /// Benchmarks to include (empty: all).
    pub benchmarks: Vec<String>,
    /// Methods to include, by their pipeline names (empty: all).
    pub methods: Vec<String>,
    /// An interval over seeds for every cell (as for `summary_table`); none by default.
    pub interval: Option<IntervalSpec>,
}

impl Default for PnmTableSpec {
    fn default() -> Self {
        PnmTableSpec {
            name: None,
            group_by: vec!["benchmark".into(), "method".into()],
            layout: PnmLayout::Paper,
            benchmarks: Vec::new(),
            methods: Vec::new(),
            interval: None,
        }
    }
}

/// Every report kind a pipeline may name, as written in YAML.
pub const REPORT_KINDS: [&str; 12] = [
    "pnm_table",
    "summary_table",
    "curves",
    "heatmaps",
    "centroids",
    "top_td",
    "task_costs",
    "ablation_plot",
    "aggregate_scores",
    "performance_profile",
    "differences",
    "task_curves",
];

/// The metrics a summary table can show (`INT`: intransigence against reference runs; `FT`
/// and `AUC`: Continual World's forward transfer and the area under the normalised curves).
pub const METRICS: [&str; 7] = ["P", "F", "BWT", "FWT", "INT", "FT", "AUC"];

/// Whether a lower value of `metric` is the better one (forgetting, intransigence).
pub(crate) fn lower_is_better(metric: &str) -> bool {
    matches!(metric, "F" | "INT")
}

/// `metrics` as the names of [`METRICS`] (the checked ones: an entry's metrics are checked
/// before anything renders).
pub(crate) fn known_metrics(metrics: &[String]) -> Vec<&'static str> {
    metrics.iter().filter_map(|m| METRICS.iter().copied().find(|x| x == m)).collect()
}

/// A table of final performance P and forgetting F (paper Table 2).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SummaryTableSpec {
    /// File stem of the outputs (default `summary`).
    pub name: Option<String>,
    /// Columns per benchmark, among `P` (final performance), `F` (forgetting), `BWT`
    /// (backward transfer), `FWT` (forward transfer; it needs `defaults.eval_initial: true`
    /// and `eval_tasks: all`), `INT` (intransigence), `FT` and `AUC` (Continual World's
    /// forward transfer and area under the curve; they need `defaults.eval_every`); default
    /// `[P, F]`, the paper's Table 2.
    pub metrics: Vec<String>,
    /// An interval over seeds for every value (`{method: t | bootstrap, level: 0.95,
    /// resamples: 4000}`); none by default (mean ± std).
    pub interval: Option<IntervalSpec>,
    /// Benchmarks to include (empty: all).
    pub benchmarks: Vec<String>,
    /// Methods to include (empty: all).
    pub methods: Vec<String>,
}

impl Default for SummaryTableSpec {
    fn default() -> Self {
        SummaryTableSpec {
            name: None,
            metrics: vec!["P".into(), "F".into()],
            interval: None,
            benchmarks: Vec::new(),
            methods: Vec::new(),
        }
    }
}

/// Learning curves, one figure per benchmark.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CurvesSpec {
    /// File stem prefix (default `curves`; the benchmark is appended).
    pub name: Option<String>,
    /// Number of step bins the episodes are averaged in (2 ..= 10000).
    pub bins: usize,
    /// Benchmarks to include (empty: all).
    pub benchmarks: Vec<String>,
    /// Methods to include (empty: all).
    pub methods: Vec<String>,
}

impl Default for CurvesSpec {
    fn default() -> Self {
        CurvesSpec { name: None, bins: 50, benchmarks: Vec::new(), methods: Vec::new() }
    }
}

/// P[m][n] heat maps, one figure per benchmark.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HeatmapsSpec {
    /// File stem prefix (default `heatmap`; the benchmark is appended).
    pub name: Option<String>,
    /// Benchmarks to include (empty: all).
    pub benchmarks: Vec<String>,
    /// Methods to include (empty: all).
    pub methods: Vec<String>,
}

/// Image grids (centroids or top-|TD| samples), one figure per run.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImagesSpec {
    /// File stem prefix (default `centroids` / `top-td`; benchmark, series and seed appended).
    pub name: Option<String>,
    /// At most this many images per grid, the first ones (0: all).
    pub max_images: usize,
    /// Images per row of a grid (0: as square as possible).
    pub columns: usize,
    /// Seeds to include (empty: all).
    pub seeds: Vec<u64>,
    /// Benchmarks to include (empty: all).
    pub benchmarks: Vec<String>,
    /// Methods to include (empty: all).
    pub methods: Vec<String>,
}

impl ReportSpec {
    /// The entry's kind as written in YAML.
    pub fn kind(&self) -> &'static str {
        match self {
            ReportSpec::PnmTable(_) => "pnm_table",
            ReportSpec::SummaryTable(_) => "summary_table",
            ReportSpec::Curves(_) => "curves",
            ReportSpec::Heatmaps(_) => "heatmaps",
            ReportSpec::Centroids(_) => "centroids",
            ReportSpec::TopTd(_) => "top_td",
            ReportSpec::TaskCosts(_) => "task_costs",
            ReportSpec::AblationPlot(_) => "ablation_plot",
            ReportSpec::AggregateScores(_) => "aggregate_scores",
            ReportSpec::PerformanceProfile(_) => "performance_profile",
            ReportSpec::Differences(_) => "differences",
            ReportSpec::TaskCurves(_) => "task_curves",
        }
    }

    /// Whether the entry normalises by reference scores (the pipeline then runs `score`
    /// stages of the random policy and the scripted controller).
    pub fn needs_reference_scores(&self) -> bool {
        self.resamples_within_tasks() || self.metrics().iter().any(|m| m == "FT" || m == "AUC")
    }

    /// Whether the entry's intervals resample the seeds within each task (normalised scores
    /// and profiles: two seeds at least).
    pub fn resamples_within_tasks(&self) -> bool {
        matches!(self, ReportSpec::AggregateScores(_) | ReportSpec::PerformanceProfile(_))
    }

    /// Whether the entry reads the evaluations during training (`defaults.eval_every`): the
    /// task curves, and the areas under them (`AUC`, `FT`).
    pub fn needs_curves(&self) -> bool {
        matches!(self, ReportSpec::TaskCurves(_)) || self.metrics().iter().any(|m| m == "FT" || m == "AUC")
    }

    /// Whether the entry compares tasks with reference runs of each task alone: `INT`, and
    /// `FT` (whose runs also evaluate during their training).
    pub fn needs_reference_runs(&self) -> bool {
        self.metrics().iter().any(|m| m == "INT" || m == "FT")
    }

    /// The measures the entry shows (`metrics:` of a summary table or an ablation plot; none
    /// for the other kinds).
    pub fn metrics(&self) -> &[String] {
        match self {
            ReportSpec::SummaryTable(s) => &s.metrics,
            ReportSpec::AblationPlot(s) => &s.metrics,
            ReportSpec::Differences(s) => &s.metrics,
            _ => &[],
        }
    }

    /// The interval over seeds the entry shows, where it has one.
    pub fn interval(&self) -> Option<&IntervalSpec> {
        match self {
            ReportSpec::PnmTable(s) => s.interval.as_ref(),
            ReportSpec::SummaryTable(s) => s.interval.as_ref(),
            ReportSpec::AblationPlot(s) => s.interval.as_ref(),
            ReportSpec::AggregateScores(s) | ReportSpec::PerformanceProfile(s) => Some(&s.interval),
            ReportSpec::TaskCurves(s) => s.interval.as_ref(),
            _ => None,
        }
    }

    /// The file stem (or stem prefix) the entry writes under.
    pub fn name(&self) -> String {
        let (name, default) = match self {
            ReportSpec::PnmTable(s) => {
                (&s.name, format!("pnm-{}", s.group_by.last().map(String::as_str).unwrap_or("method")))
            }
            ReportSpec::SummaryTable(s) => (&s.name, "summary".to_string()),
            ReportSpec::Curves(s) => (&s.name, "curves".to_string()),
            ReportSpec::Heatmaps(s) => (&s.name, "heatmap".to_string()),
            ReportSpec::Centroids(s) => (&s.name, "centroids".to_string()),
            ReportSpec::TopTd(s) => (&s.name, "top-td".to_string()),
            ReportSpec::TaskCosts(s) => (&s.name, "task-costs".to_string()),
            ReportSpec::AblationPlot(s) => (&s.name, "ablation".to_string()),
            ReportSpec::AggregateScores(s) => (&s.name, "aggregate-scores".to_string()),
            ReportSpec::PerformanceProfile(s) => (&s.name, "profile".to_string()),
            ReportSpec::Differences(s) => (&s.name, "differences".to_string()),
            ReportSpec::TaskCurves(s) => (&s.name, "task-curves".to_string()),
        };
        name.clone().unwrap_or_else(|| slug(&default))
    }

    /// Checks the names an entry uses against a pipeline's grid before anything runs
    /// (`render` checks them again against the data): benchmarks, methods and the
    /// parameters named in `group_by` must be among `benchmarks`, `methods` and `params`.
    pub fn check_names(
        &self,
        index: usize,
        benchmarks: &[String],
        methods: &[String],
        params: &[String],
    ) -> Result<(), ReportError> {
        let kind = self.kind();
        let (bs, ms) = match self {
            ReportSpec::PnmTable(s) => (&s.benchmarks, &s.methods),
            ReportSpec::SummaryTable(s) => (&s.benchmarks, &s.methods),
            ReportSpec::Curves(s) => (&s.benchmarks, &s.methods),
            ReportSpec::Heatmaps(s) => (&s.benchmarks, &s.methods),
            ReportSpec::Centroids(s) | ReportSpec::TopTd(s) => (&s.benchmarks, &s.methods),
            ReportSpec::TaskCosts(s) => (&s.benchmarks, &s.methods),
            ReportSpec::AblationPlot(s) => (&s.benchmarks, &s.methods),
            ReportSpec::AggregateScores(s) | ReportSpec::PerformanceProfile(s) => (&s.benchmarks, &s.methods),
            ReportSpec::Differences(s) => (&s.benchmarks, &s.methods),
            ReportSpec::TaskCurves(s) => (&s.benchmarks, &s.methods),
        };
        let unknown = |what, name: &String, available: String| ReportError::Unknown {
            index,
            kind,
            what,
            name: name.clone(),
            available,
        };
        if let Some(b) = bs.iter().find(|b| !benchmarks.contains(b)) {
            return Err(unknown("benchmark", b, super::error::list(benchmarks)));
        }
        if let Some(m) = ms.iter().find(|m| !methods.contains(m)) {
            return Err(unknown("method", m, super::error::list(methods)));
        }
        if let ReportSpec::Differences(s) = self {
            if !methods.contains(&s.against.method) {
                return Err(unknown("method", &s.against.method, super::error::list(methods)));
            }
            if let Some(k) = s.against.params.keys().find(|k| !params.contains(k)) {
                return Err(unknown("parameter", k, super::error::list(params)));
            }
        }
        if let ReportSpec::PnmTable(s) = self {
            let known = |k: &String| k == "benchmark" || k == "method" || params.contains(k);
            if let Some(k) = s.group_by.iter().find(|k| !known(k)) {
                let available = super::error::list(["benchmark", "method"].iter().map(|s| s.to_string()).chain(params.iter().cloned()));
                return Err(unknown("parameter", k, available));
            }
        }
        if let ReportSpec::AblationPlot(s) = self
            && let Some(a) = s.axes.iter().find(|a| !params.contains(a))
        {
            return Err(unknown("parameter", a, super::error::list(params)));
        }
        Ok(())
    }

    /// Checks the values that need no data (`index` is the entry's position, for messages).
    pub fn check(&self, index: usize) -> Result<(), ReportError> {
        let kind = self.kind();
        let err = |message: String| ReportError::Spec { index, kind, message };
        let name = match self {
            ReportSpec::PnmTable(s) => &s.name,
            ReportSpec::SummaryTable(s) => &s.name,
            ReportSpec::Curves(s) => &s.name,
            ReportSpec::Heatmaps(s) => &s.name,
            ReportSpec::Centroids(s) | ReportSpec::TopTd(s) => &s.name,
            ReportSpec::TaskCosts(s) => &s.name,
            ReportSpec::AblationPlot(s) => &s.name,
            ReportSpec::AggregateScores(s) | ReportSpec::PerformanceProfile(s) => &s.name,
            ReportSpec::Differences(s) => &s.name,
            ReportSpec::TaskCurves(s) => &s.name,
        };
        if let Some(n) = name {
            let ok = !n.is_empty()
                && n.len() <= 100
                && n != "report"
                && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
                && !n.starts_with('.');
            if !ok {
                return Err(err(format!(
                    "name = {n:?}: must be 1-100 characters of A-Z a-z 0-9 - _ . , not start with '.', and not be \"report\""
                )));
            }
        }
        match self {
            ReportSpec::PnmTable(s) => {
                if s.group_by.is_empty() {
                    return Err(err("group_by = []: name at least one key (benchmark, method or a parameter)".into()));
                }
                for (i, k) in s.group_by.iter().enumerate() {
                    if s.group_by[..i].contains(k) {
                        return Err(err(format!("group_by names `{k}` twice")));
                    }
                }
            }
            ReportSpec::Differences(s) if s.against.method.is_empty() => {
                return Err(err("against: name the reference series, e.g. {method: ddqn-er, params: {M: 50000}}".into()));
            }
            ReportSpec::Differences(s) if !(s.level > 0.0 && s.level < 1.0) => {
                return Err(ReportError::Field { index, kind, key: "level", message: format!("level = {}: must lie in (0, 1), e.g. 0.95", s.level) });
            }
            ReportSpec::SummaryTable(_) | ReportSpec::AblationPlot(_) | ReportSpec::Differences(_) => {
                let metrics = self.metrics();
                if metrics.is_empty() {
                    return Err(err(format!("metrics = []: name at least one of {}", METRICS.join(", "))));
                }
                for (i, m) in metrics.iter().enumerate() {
                    if !METRICS.contains(&m.as_str()) {
                        return Err(ReportError::Unknown {
                            index,
                            kind,
                            what: "metric",
                            name: m.clone(),
                            available: METRICS.join(", "),
                        });
                    }
                    if metrics[..i].contains(m) {
                        return Err(err(format!("metrics names `{m}` twice")));
                    }
                }
            }
            ReportSpec::Curves(s) => {
                if !(2..=10_000).contains(&s.bins) {
                    return Err(err(format!("bins = {}: must be in 2 ..= 10000", s.bins)));
                }
            }
            ReportSpec::Heatmaps(_) | ReportSpec::TaskCosts(_) | ReportSpec::TaskCurves(_) => {}
            ReportSpec::AggregateScores(s) | ReportSpec::PerformanceProfile(s) => {
                if s.interval.method != super::interval::IntervalMethod::Bootstrap {
                    return Err(ReportError::Field {
                        index,
                        kind,
                        key: "interval",
                        message: "interval.method = t: normalised scores take a stratified bootstrap over seeds within each task (method: bootstrap)".into(),
                    });
                }
            }
            ReportSpec::Centroids(s) | ReportSpec::TopTd(s) => {
                if s.columns > 1000 {
                    return Err(err(format!("columns = {}: must be in 0 ..= 1000 (0: square)", s.columns)));
                }
            }
        }
        if let Some(problem) = self.interval().and_then(IntervalSpec::problem) {
            return Err(ReportError::Field { index, kind, key: "interval", message: problem });
        }
        Ok(())
    }
}

/// A file-name-safe form of `s`: runs of other characters than `A-Z a-z 0-9 . _ -` become `-`.
pub fn slug(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        if c.is_ascii_alphanumeric() || c == '.' || c == '_' {
            out.push(c);
        } else if !out.ends_with('-') {
            out.push('-');
        }
    }
    let t = out.trim_matches('-');
    if t.is_empty() { "x".to_string() } else { t.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn check_names_rejects_what_the_grid_lacks_and_lists_what_it_has() {
        let (b, m, p) = (names(&["po", "lf"]), names(&["arl", "ddqn-er"]), names(&["M", "chi"]));
        let ok = ReportSpec::PnmTable(PnmTableSpec { group_by: names(&["benchmark", "chi"]), ..Default::default() });
        assert!(ok.check_names(0, &b, &m, &p).is_ok());
        let bad = ReportSpec::PnmTable(PnmTableSpec { group_by: names(&["benchmark", "sigma0"]), ..Default::default() });
        let e = bad.check_names(2, &b, &m, &p).unwrap_err().to_string();
        assert!(e.contains("entry 2") && e.contains("`sigma0`") && e.contains("benchmark, method, M, chi"), "{e}");
        let bad = ReportSpec::Curves(CurvesSpec { benchmarks: names(&["rp"]), ..Default::default() });
        let e = bad.check_names(0, &b, &m, &p).unwrap_err().to_string();
        assert!(e.contains("benchmark `rp`") && e.contains("po, lf"), "{e}");
    }

    #[test]
    fn check_rejects_invalid_values_naming_them() {
        let e = ReportSpec::Curves(CurvesSpec { bins: 1, ..Default::default() }).check(3).unwrap_err().to_string();
        assert!(e.contains("entry 3") && e.contains("bins = 1") && e.contains("2 ..= 10000"), "{e}");
        let e = ReportSpec::SummaryTable(SummaryTableSpec { metrics: vec![], ..Default::default() }).check(0).unwrap_err();
        assert!(e.to_string().contains("P, F"), "{e}");
        let e = ReportSpec::PnmTable(PnmTableSpec { group_by: vec![], ..Default::default() }).check(0).unwrap_err();
        assert!(e.to_string().contains("group_by"), "{e}");
        let e = ReportSpec::Heatmaps(HeatmapsSpec { name: Some("../x".into()), ..Default::default() }).check(0).unwrap_err();
        assert!(e.to_string().contains("\"../x\""), "{e}");
    }
}
