//! The plain data model a report is rendered from.
//!
//! `report` never reads the cache: the pipeline engine gathers what its stages wrote (eval
//! returns, training logs, GMM centroids, top-|TD| samples) into a [`ReportInput`] and hands it
//! to [`crate::report::render`]. Every type here is serde-serializable, so a gathered input can
//! be saved next to a report and rendered again without the cache.
//!
//! A *series* is one (benchmark, method, params) point of a pipeline's grid; its *runs* are its
//! seeds. Tasks are 1-based everywhere in this model, as printed in the paper.

use std::collections::BTreeMap;

/// Grid values of one point, by parameter name (e.g. `{"M": 5000}`).
pub type Params = BTreeMap<String, serde_json::Value>;

/// What one cached stage took (from its manifest), for the costs table.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StageCost {
    /// Stage kind (`babble`, `init`, `train`, `eval`).
    pub kind: String,
    /// Benchmark name.
    pub benchmark: String,
    /// Method kind (`-` for babbling).
    pub method_kind: String,
    /// Wall-clock seconds.
    pub wall_seconds: f64,
    /// Seconds on a CPU, where recorded.
    pub cpu_seconds: Option<f64>,
    /// Floating-point operations of the learners' products, where recorded.
    #[serde(default)]
    pub flops: Option<u64>,
    /// The yardstick (GFLOP/s of one thread) of the host that computed the stage, where
    /// `arlpipe calibrate` measured it.
    #[serde(default)]
    pub yardstick_gflops: Option<f64>,
    /// Bytes of the learners' memory-bound passes, where recorded.
    #[serde(default)]
    pub bytes: Option<u64>,
    /// The least CPU seconds those bytes take on the host that computed the stage (each at
    /// one thread's bandwidth over its working set), where `arlpipe calibrate` measured it.
    #[serde(default)]
    pub memory_seconds: Option<f64>,
}

/// One cell of one run's matrix P[m][n]: the greedy policy after training task n, evaluated
/// on task m.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EvalRecord {
    /// Benchmark name as in the pipeline (`lf`, `po`, `rp`).
    pub benchmark: String,
    /// The method's name in the pipeline, e.g. `ddqn-er`.
    pub method: String,
    /// The grid values of this point, e.g. `{"M": 5000}` (empty for a method without a grid).
    pub params: Params,
    /// The run's seed.
    pub seed: u64,
    /// n: the task trained last before this evaluation (1-based).
    pub trained_task: usize,
    /// m: the task evaluated (1-based, m ≤ n).
    pub eval_task: usize,
    /// Mean undiscounted return over the evaluation episodes.
    pub mean_return: f64,
    /// Number of evaluation episodes behind `mean_return`.
    pub episodes: usize,
    /// The id (stage key) of the eval stage that produced this record.
    pub run_id: String,
    /// A reference run's evaluation (`trained_task` = `eval_task` = m: task m trained alone
    /// from the method's init), not a cell of the run's matrix: intransigence reads it.
    #[serde(default)]
    pub reference: bool,
}

/// One training episode, for learning curves.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainEpisode {
    /// Benchmark name as in the pipeline.
    pub benchmark: String,
    /// The method's name in the pipeline.
    pub method: String,
    /// The grid values of this point.
    pub params: Params,
    /// The run's seed.
    pub seed: u64,
    /// The task being trained (1-based).
    pub task: usize,
    /// The global env step (counted over all tasks of the run) at which the episode ended.
    pub end_step: u64,
    /// Undiscounted return of the episode.
    pub episode_return: f64,
}

/// A set of images shown as one tiled grid: GMM centroids (paper Fig. 6) or the
/// highest-|TD| samples of a wake phase (Fig. 7).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImageGrid {
    /// Benchmark name as in the pipeline.
    pub benchmark: String,
    /// The method's name in the pipeline.
    pub method: String,
    /// The grid values of this point.
    pub params: Params,
    /// The run's seed.
    pub seed: u64,
    /// What the grid shows, e.g. `after babbling`, `after task 2`.
    pub label: String,
    /// Image height in pixels.
    pub height: usize,
    /// Image width in pixels.
    pub width: usize,
    /// Channels per pixel: 1 (gray) or 3 (RGB).
    pub channels: usize,
    /// The images, each `height × width × channels` values in [0, 1], HWC, row-major.
    pub images: Vec<Vec<f32>>,
}

/// One point of the pipeline's grid as declared, whether or not any of its stages ran: a
/// report covers every declared series, printing `missing` where nothing was computed.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DeclaredSeries {
    /// Benchmark name as in the pipeline.
    pub benchmark: String,
    /// The method's name in the pipeline.
    pub method: String,
    /// The grid values of this point.
    pub params: Params,
    /// Tasks N of its runs.
    pub tasks: usize,
}

/// Everything one report is rendered from.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReportInput {
    /// The pipeline's name (title of the report).
    pub pipeline_name: String,
    /// The pipeline file as written (quoted in the PDF).
    pub pipeline_text: String,
    /// Code fingerprints, (component, blake3 hex), quoted in the PDF.
    pub fingerprints: Vec<(String, String)>,
    /// Evaluation cells of every run.
    pub evals: Vec<EvalRecord>,
    /// Training episodes of every run.
    pub train_episodes: Vec<TrainEpisode>,
    /// GMM centroids (Fig. 6), in the order they are to be shown.
    pub centroids: Vec<ImageGrid>,
    /// Highest-|TD| samples (Fig. 7), in the order they are to be shown.
    pub top_td: Vec<ImageGrid>,
    /// The pipeline's seeds: a cell averaging fewer of them is marked `(n=k)`. Empty: take
    /// the most seeds any series has as complete.
    #[serde(default)]
    pub seeds: Vec<u64>,
    /// Every series the pipeline declares, in its order (empty: only what the data has).
    #[serde(default)]
    pub declared: Vec<DeclaredSeries>,
    /// Names of the tasks per benchmark (task 1 first), e.g. `po: [red · heavy, …]`; a
    /// benchmark without names prints its task numbers alone.
    #[serde(default)]
    pub task_names: BTreeMap<String, Vec<String>>,
    /// What each cached stage of the pipeline took, in graph order (the costs table).
    #[serde(default)]
    pub stage_costs: Vec<StageCost>,
    /// What each cached train stage took and the agent's memory after it (`task_costs`).
    #[serde(default)]
    pub task_costs: Vec<TaskCost>,
    /// Display names of methods and benchmarks (the pipeline's `label:`s).
    #[serde(default)]
    pub labels: Labels,
    /// When the newest stage behind the report finished (its manifest's start plus its wall
    /// time), milliseconds since the Unix epoch: the report's date. `None`: nothing cached.
    #[serde(default)]
    pub computed_until_unix_ms: Option<u64>,
    /// The arlpipe versions the report's stages were computed by (from their manifests),
    /// distinct, in sorted order.
    #[serde(default)]
    pub stage_versions: Vec<String>,
    /// Reference scores (the random policy and the scripted controller per task and seed),
    /// where a report normalises by them.
    #[serde(default)]
    pub reference_scores: Vec<ReferenceScore>,
    /// Evaluations during training (`eval_every`'s curve stages), for `task_curves`.
    #[serde(default)]
    pub curve_points: Vec<CurveRecord>,
}

/// One evaluation during training: after `step` env steps of the whole sequence (task
/// `trained` being trained), the greedy policy's mean return on task `task`; or one of a
/// reference run's (`reference`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CurveRecord {
    /// Benchmark name.
    pub benchmark: String,
    /// The method's name in the pipeline.
    pub method: String,
    /// The grid values of this point.
    pub params: Params,
    /// The run's seed.
    pub seed: u64,
    /// The task being trained (1-based).
    pub trained: usize,
    /// Env steps since the first task's start.
    pub step: u64,
    /// The task evaluated (1-based).
    pub task: usize,
    /// Mean undiscounted return of the evaluation's episodes.
    pub mean_return: f64,
    /// Env steps since the trained task's start (`step` counts from the first task's).
    #[serde(default)]
    pub in_task: u64,
    /// A reference run's evaluation (task `trained` trained alone from the method's init; its
    /// `step` counts from that training's start), not a point of the sequence: FT reads it.
    #[serde(default)]
    pub reference: bool,
}

/// The mean return of a reference policy on one task of one seed (a `score` stage).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReferenceScore {
    /// Benchmark name.
    pub benchmark: String,
    /// Seed.
    pub seed: u64,
    /// Task (1-based).
    pub task: usize,
    /// `random` (a normalised 0) or `scripted` (a normalised 1).
    pub policy: String,
    /// Mean undiscounted return over its episodes.
    pub mean_return: f64,
}

/// Display names for tables and figures, by the name in the pipeline (`arl` → `ARL (ours)`).
/// A name without a label shows as itself. Labels are presentation only: they are in no
/// stage key, and file names keep the pipeline's names.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Labels {
    /// Method name → display name.
    #[serde(default)]
    pub methods: BTreeMap<String, String>,
    /// Benchmark name → display name.
    #[serde(default)]
    pub benchmarks: BTreeMap<String, String>,
}

impl Labels {
    /// The display name of method `name`.
    pub fn method<'a>(&'a self, name: &'a str) -> &'a str {
        self.methods.get(name).map_or(name, String::as_str)
    }

    /// The display name of benchmark `name`.
    pub fn benchmark<'a>(&'a self, name: &'a str) -> &'a str {
        self.benchmarks.get(name).map_or(name, String::as_str)
    }

    /// The display label of a series: its method's display name with the grid values,
    /// as [`series_label`] writes them.
    pub fn series(&self, method: &str, params: &Params) -> String {
        series_label(self.method(method), params)
    }
}

/// One train stage's time and the agent's memory after it: a point of the `task_costs`
/// figure (time and memory per task against the task index).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TaskCost {
    /// Benchmark name.
    pub benchmark: String,
    /// The method's name in the pipeline.
    pub method: String,
    /// The grid values of this point.
    pub params: Params,
    /// Seed.
    pub seed: u64,
    /// The trained task (1-based).
    pub task: usize,
    /// Wall-clock seconds of the train stage.
    pub wall_seconds: f64,
    /// Its seconds on a CPU, where recorded.
    pub cpu_seconds: Option<f64>,
    /// `memory_bytes()` of the agent after the task.
    pub memory_bytes: u64,
}

/// A parameter value as printed in labels: strings without quotes, numbers as JSON writes them.
pub fn param_text(value: &serde_json::Value) -> String {
    match value {
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// The label of a series: `method` alone, or `method (M=5000, chi=0.1)`.
pub fn series_label(method: &str, params: &Params) -> String {
    if params.is_empty() {
        method.to_string()
    } else {
        let p: Vec<String> = params.iter().map(|(k, v)| format!("{k}={}", param_text(v))).collect();
        format!("{method} ({})", p.join(", "))
    }
}
