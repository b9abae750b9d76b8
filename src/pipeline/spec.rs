//! Pipeline files: the YAML a user writes, read in two phases (ripgrep's habit): serde parses
//! it into raw types that keep every value's line and column ([`serde_saphyr::Spanned`]),
//! then [`Pipeline::parse`] checks it into a [`Pipeline`] with grids expanded, so every later
//! error can still point at the line that caused it.
//!
//! ```yaml
//! name: ablation-chi
//! benchmarks: [po]
//! seeds: [1, 2]
//! defaults: {tasks: 4, task_steps: 5000, eval_episodes: 25}
//! bench: {po: {supersample: 2, label: "Pushing objects"}}   # label: a display name
//! methods:
//!   arl:
//!     kind: arl
//!     label: "ARL (ours)"        # optional display name in reports (in no stage key)
//!     params: {chi: 0.1}
//!     grid: {chi: [0.1, 0.2], C: [1000, 2500]}
//!     zip: [[chi, C]]            # optional: these axes advance together
//!     exclude: [{chi: 0.2, C: 1000}]
//! reports:
//!   - {kind: pnm_table, group_by: [benchmark, chi]}
//! ```
//!
//! serde-saphyr is the YAML crate: maintained, pure Rust, and it reports line and column for
//! syntax, type and unknown-field errors (serde_yaml is deprecated).

use super::PipelineError;
use super::overrides::{Edited, parse_overrides};
use super::position::{spec_err, yaml_error};
pub use super::method_point::MethodPoint;
pub use super::position::Loc;
use crate::protocol::ParamMap;
use serde::Deserialize;
use serde_json::Value;
use serde_saphyr::Spanned;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Report kinds a pipeline may name (rendered by `crate::report`).
pub const REPORT_KINDS: &[&str] = &crate::report::REPORT_KINDS;

/// Axes every report may group by besides the methods' parameter names.
pub const REPORT_AXES: &[&str] = &["benchmark", "seed", "method", "task"];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPipeline {
    name: Spanned<String>,
    benchmarks: Spanned<Vec<Spanned<String>>>,
    seeds: Spanned<Vec<Spanned<u64>>>,
    #[serde(default)]
    defaults: Option<Spanned<RawDefaults>>,
    #[serde(default)]
    bench: BTreeMap<String, Spanned<BTreeMap<String, Value>>>,
    methods: Spanned<BTreeMap<String, Spanned<RawMethod>>>,
    #[serde(default)]
    reports: Vec<Spanned<BTreeMap<String, Spanned<Value>>>>,
    #[serde(default)]
    slurm: Option<Spanned<RawSlurm>>,
    #[serde(default)]
    profile: Option<Spanned<String>>,
    #[serde(default)]
    python: Option<Spanned<String>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawResources {
    partition: Option<String>,
    time: Option<Spanned<String>>,
    mem: Option<Spanned<String>>,
    cpus: Option<Spanned<u32>>,
    #[serde(default)]
    extra: Vec<String>,
}

// The resource fields are repeated rather than `#[serde(flatten)]`ed from RawResources:
// serde cannot combine `flatten` with `deny_unknown_fields`, and a typo in `slurm:` must be
// an error with its line.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSlurm {
    partition: Option<String>,
    time: Option<Spanned<String>>,
    mem: Option<Spanned<String>>,
    cpus: Option<Spanned<u32>>,
    #[serde(default)]
    extra: Vec<String>,
    retries: Option<Spanned<u32>>,
    throttle: Option<Spanned<u32>>,
    #[serde(default)]
    kinds: BTreeMap<String, Spanned<RawResources>>,
}

/// What one Slurm array task of a stage kind asks for (`sbatch` options).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SlurmResources {
    /// `--partition` (default: the cluster's default partition).
    pub partition: Option<String>,
    /// `--time`, Slurm's time format (`30`, `01:00:00`, `1-00:00:00`).
    pub time: Option<String>,
    /// `--mem` per node (`2G`, `500M`).
    pub mem: Option<String>,
    /// `--cpus-per-task` (default 1: a stage is single-threaded).
    pub cpus: Option<u32>,
    /// More `sbatch` options, passed verbatim (`--qos=long`).
    pub extra: Vec<String>,
}

/// The pipeline's `slurm:` section: resources for every stage, per-kind overrides, retries
/// and the array throttle. It never enters a stage key: where a stage ran does not change
/// what it computes.
///
/// ```yaml
/// slurm:
///   partition: gpu          # every stage
///   time: "00:30:00"
///   mem: 2G
///   cpus: 1
///   extra: ["--qos=normal"]
///   retries: 2              # a failed task is resubmitted up to this many times (default 1)
///   throttle: 50            # at most this many tasks of one array run at once (sbatch `%`)
///   kinds:
///     train: {time: "02:00:00", mem: 4G}
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SlurmSpec {
    /// Resources of every stage kind.
    pub all: SlurmResources,
    /// Overrides per stage kind (`babble`, `init`, `train`, `eval`), field by field.
    pub kinds: BTreeMap<String, SlurmResources>,
    /// Resubmissions of a failed task (0..=10; default 1).
    pub retries: u32,
    /// Array throttle (`--array=0-N%throttle`); none when absent.
    pub throttle: Option<u32>,
}

impl Default for SlurmSpec {
    fn default() -> Self {
        SlurmSpec { all: SlurmResources::default(), kinds: BTreeMap::new(), retries: 1, throttle: None }
    }
}

impl SlurmSpec {
    /// The resources of stage kind `kind`: its overrides over the common ones.
    pub fn resources(&self, kind: &str) -> SlurmResources {
        let mut r = self.all.clone();
        if let Some(k) = self.kinds.get(kind) {
            r.partition = k.partition.clone().or(r.partition);
            r.time = k.time.clone().or(r.time);
            r.mem = k.mem.clone().or(r.mem);
            r.cpus = k.cpus.or(r.cpus);
            r.extra.extend(k.extra.iter().cloned());
        }
        r
    }
}

/// Stage kinds a `slurm.kinds` entry may name.
pub const SLURM_KINDS: &[&str] = &["babble", "init", "train", "eval", "score", "curve", "reference"];

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawDefaults {
    tasks: Option<Spanned<u64>>,
    task_steps: Option<Spanned<u64>>,
    eval_episodes: Option<Spanned<u64>>,
    babble_steps: Option<Spanned<u64>>,
    eval_tasks: Option<Spanned<String>>,
    eval_initial: Option<Spanned<bool>>,
    truncation: Option<Spanned<String>>,
    eval_every: Option<Spanned<u64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMethod {
    kind: Spanned<String>,
    /// A Python method's agent (`FILE.py:Name` or `module:Name`).
    #[serde(default)]
    entry: Option<Spanned<String>>,
    /// Display name in reports; presentation only, in no stage key.
    #[serde(default)]
    label: Option<Spanned<String>>,
    #[serde(default)]
    params: BTreeMap<String, Spanned<Value>>,
    #[serde(default)]
    grid: BTreeMap<String, Spanned<Vec<Value>>>,
    #[serde(default)]
    zip: Vec<Spanned<Vec<String>>>,
    #[serde(default)]
    exclude: Vec<Spanned<BTreeMap<String, Value>>>,
}

/// The run protocol's sizes shared by every method of a pipeline.
#[derive(Debug, Clone, PartialEq)]
pub struct Defaults {
    /// Number of tasks N, trained one after the other (≥ 1 and at most each benchmark's
    /// number of tasks, which the graph checks; default 4).
    pub tasks: usize,
    /// Where `tasks` is written (the file's start when it is not), for the graph's check.
    pub tasks_at: Loc,
    /// Environment steps T per task (≥ 1; default 5000).
    pub task_steps: usize,
    /// Greedy evaluation episodes E per (trained task, evaluated task) (≥ 1; default 25).
    pub eval_episodes: usize,
    /// Babbling steps for methods that babble and do not set `babble_steps` themselves.
    pub babble_steps: Option<usize>,
    /// Evaluate every task of the benchmark after each training (`eval_tasks: all`, a
    /// transfer probe: how a policy trained on task n does on tasks it never saw) instead
    /// of only the tasks trained so far (`seen`, the paper's protocol and the default).
    pub eval_all_tasks: bool,
    /// Also evaluate the initial agent (after init, before any task) on every task: the
    /// column n = 0 of P[m][n], the untrained scores b_m that forward transfer (FWT) is
    /// measured against (`eval_initial: true`; default false, which adds no stage).
    pub eval_initial: bool,
    /// What learners store as `done` when a step cap ends a training episode
    /// (`truncation: bootstrap`, the default, or `terminal`, the authors' runs).
    pub truncation: crate::protocol::Truncation,
    /// Evaluate the greedy policy on every seen task every this many training steps (and at
    /// each task's end): `curve` stages that replay each train stage, adding stages and
    /// re-keying none (`eval_every: K`; default none).
    pub eval_every: Option<usize>,
}

/// What a report reads: the evaluations of a method, or another report's output.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReportInput {
    /// Every eval stage of the method of this name (all its grid points).
    Method(String),
    /// The report of this name.
    Report(String),
}

/// A report stage as declared; `crate::report` renders it.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportSpec {
    /// Unique name (default: its kind).
    pub name: String,
    /// The entry as the renderer takes it, checked against the grid's names.
    pub render: crate::report::ReportSpec,
    /// One of [`REPORT_KINDS`].
    pub kind: String,
    /// Every other key of the entry (`group_by`, `layout`, …), for the renderer.
    pub params: ParamMap,
    /// What it reads (default: every method).
    pub inputs: Vec<ReportInput>,
    /// Where it is declared.
    pub at: Loc,
}

/// A checked pipeline: grids expanded, every name and size validated; reports ordered so a
/// report comes after the reports it reads.
#[derive(Debug, Clone, PartialEq)]
pub struct Pipeline {
    /// The file it was read from, as the user named it (for error messages).
    pub file: String,
    /// The pipeline's name.
    pub name: String,
    /// Benchmarks with where each is named (a runner checks the name at plan time).
    pub benchmarks: Vec<(String, Loc)>,
    /// Seeds, each an independent repetition of every run.
    pub seeds: Vec<u64>,
    /// Protocol sizes.
    pub defaults: Defaults,
    /// Per-benchmark parameters (`bench: {po: {supersample: 2}}`), with where each is given.
    pub bench_params: BTreeMap<String, (ParamMap, Loc)>,
    /// Every method grid point, in method-name order.
    pub methods: Vec<MethodPoint>,
    /// Reports in dependency order.
    pub reports: Vec<ReportSpec>,
    /// How stages run on a Slurm cluster (`arlpipe run --executor slurm`).
    pub slurm: SlurmSpec,
    /// The profile laid over the methods and benchmarks (`profile: as-run`), already
    /// applied to `methods` and `bench_params`.
    pub profile: Option<super::Profile>,
    /// Display names of methods (`methods.<m>.label`) and benchmarks (`bench.<b>.label`)
    /// for reports. Kept apart from `methods` and `bench_params`, so no stage key sees them.
    pub labels: crate::report::Labels,
    /// The text it was parsed from, with the command-line overrides applied (what a report
    /// quotes and a cluster job reads), and how to move an error back to where it was written.
    pub source: Edited,
    /// The interpreter of its Python methods (`python:`; relative to the pipeline's folder
    /// where it has a `/`), with where it is written; none: ARLPIPE_PYTHON, the active
    /// virtual environment or `python3` (`pybridge::PythonRuntime::find`).
    pub python: Option<(String, Loc)>,
    /// The folder a Python method's `FILE.py:Name` entry is written against: the pipeline
    /// file's (a cluster job, which reads a copy of the file, is told the original's).
    pub root: std::path::PathBuf,
}

/// Compact JSON of a value for labels and messages (`0.2`, `"fifo"`, `[1,2]`).
pub fn show_value(v: &Value) -> String {
    match v {
        // Most parameters are f32 inside: print the value the user wrote (the f32's shortest
        // representation), not the f64 it widens to (0.2, not 0.20000000298023224). Keys
        // still hash the f64 bits.
        Value::Number(n) if n.is_f64() => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            let narrow = x as f32;
            if narrow as f64 == x { format!("{narrow:?}") } else { format!("{x:?}") }
        }
        Value::Array(a) => format!("[{}]", a.iter().map(show_value).collect::<Vec<_>>().join(", ")),
        Value::Object(o) => {
            let fields: Vec<String> = o.iter().map(|(k, v)| format!("{k}: {}", show_value(v))).collect();
            format!("{{{}}}", fields.join(", "))
        }
        other => serde_json::to_string(other).unwrap_or_else(|_| "?".into()),
    }
}

fn values_equal(a: &Value, b: &Value) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

impl Pipeline {
    /// Reads and checks the pipeline file at `path`.
    pub fn load(path: &Path) -> Result<Pipeline, PipelineError> {
        Pipeline::load_with(path, &[])
    }

    /// Reads the pipeline file at `path`, applies the command-line `overrides`
    /// (`path.to.key=value`, see `overrides.rs`) and checks the result.
    pub fn load_with(path: &Path, overrides: &[String]) -> Result<Pipeline, PipelineError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| PipelineError::ReadSpec { path: path.to_path_buf(), cause: source })?;
        Pipeline::parse_with(&path.display().to_string(), &text, overrides)
    }

    /// Parses and checks pipeline `text`; `file` names it in errors.
    pub fn parse(file: &str, text: &str) -> Result<Pipeline, PipelineError> {
        Pipeline::parse_with(file, text, &[])
    }

    /// Parses pipeline `text` with the command-line `overrides` applied, and checks it.
    pub fn parse_with(file: &str, text: &str, overrides: &[String]) -> Result<Pipeline, PipelineError> {
        let edited = Edited::apply(file, text, parse_overrides(overrides)?)?;
        let mut p = Pipeline::parse_text(file, &edited.text).map_err(|e| edited.relocate(e))?;
        p.source = edited;
        Ok(p)
    }

    fn parse_text(file: &str, text: &str) -> Result<Pipeline, PipelineError> {
        let raw: RawPipeline = serde_saphyr::from_str(text).map_err(|e| yaml_error(file, text, &e))?;
        let err = |at: Loc, m: String| spec_err(file, at, m);

        let name = raw.name.value.clone();
        if name.trim().is_empty() {
            return Err(err((&raw.name).into(), "`name` must not be empty".into()));
        }
        let mut benchmarks = Vec::new();
        if raw.benchmarks.value.is_empty() {
            return Err(err((&raw.benchmarks).into(), "`benchmarks` must list at least one benchmark".into()));
        }
        for b in &raw.benchmarks.value {
            if benchmarks.iter().any(|(n, _)| n == &b.value) {
                return Err(err(b.into(), format!("benchmark `{}` is listed twice", b.value)));
            }
            benchmarks.push((b.value.clone(), Loc::from(b)));
        }
        let mut seeds = Vec::new();
        if raw.seeds.value.is_empty() {
            return Err(err((&raw.seeds).into(), "`seeds` must list at least one seed".into()));
        }
        for s in &raw.seeds.value {
            if seeds.contains(&s.value) {
                return Err(err(s.into(), format!("seed {} is listed twice", s.value)));
            }
            seeds.push(s.value);
        }
        let mut defaults = check_defaults(file, raw.defaults.as_ref())?;
        let mut bench_params = BTreeMap::new();
        let mut labels = crate::report::Labels::default();
        for (b, params) in &raw.bench {
            if !benchmarks.iter().any(|(n, _)| n == b) {
                let valid: Vec<&str> = benchmarks.iter().map(|(n, _)| n.as_str()).collect();
                return Err(err(
                    params.into(),
                    format!("`bench.{b}` names a benchmark the pipeline does not run (valid: {})", valid.join(", ")),
                ));
            }
            let mut values = params.value.clone();
            if let Some(label) = values.remove("label") {
                labels.benchmarks.insert(b.clone(), check_label(file, params.into(), &format!("bench.{b}.label"), &label)?);
            }
            bench_params.insert(b.clone(), (values.into_iter().collect(), Loc::from(params)));
        }
        if raw.methods.value.is_empty() {
            return Err(err((&raw.methods).into(), "`methods` must define at least one method".into()));
        }
        let mut methods = Vec::new();
        for (mname, m) in &raw.methods.value {
            methods.extend(expand_method(file, mname, m)?);
            if let Some(l) = &m.value.label {
                let label = check_label(file, l.into(), &format!("methods.{mname}.label"), &Value::String(l.value.clone()))?;
                labels.methods.insert(mname.clone(), label);
            }
        }
        let profile = match &raw.profile {
            None => None,
            Some(p) => {
                let profile = super::Profile::find(file, p.into(), &p.value)?;
                profile.apply(file, p.into(), &mut methods, &benchmarks, &mut bench_params)?;
                // the profile's protocol values, applied last like the rest of it
                if let Some(e) = profile.defaults.eval_episodes {
                    defaults.eval_episodes = e as usize;
                }
                if let Some(t) = profile.defaults.truncation {
                    defaults.truncation = t;
                }
                Some(profile)
            }
        };
        let method_names: BTreeSet<String> = raw.methods.value.keys().cloned().collect();
        let mut axes: BTreeSet<String> = REPORT_AXES.iter().map(|s| s.to_string()).collect();
        for m in &methods {
            axes.extend(m.params.keys().cloned());
        }
        let bench_names: Vec<String> = benchmarks.iter().map(|(n, _)| n.clone()).collect();
        let reports = check_reports(file, &raw.reports, &bench_names, &method_names, &axes)?;
        // FWT compares P[m][m−1] (a task before it is trained) with the initial agent's score
        // on it: the protocol must evaluate both.
        for r in &reports {
            if r.render.metrics().iter().any(|m| m == "FWT") && !(defaults.eval_initial && defaults.eval_all_tasks) {
                return Err(spec_err(
                    file,
                    r.at,
                    format!(
                        "report `{}`: metric FWT needs `defaults.eval_initial: true` (the initial agent's score b_m) and `defaults.eval_tasks: all` (P[m][m−1], task m before it is trained)",
                        r.name
                    ),
                ));
            }
        }
        // Task curves, and the areas under them (AUC, FT), are drawn from the evaluations
        // `eval_every` adds.
        if defaults.eval_every.is_none()
            && let Some(r) = reports.iter().find(|r| r.render.needs_curves())
        {
            let what = if r.kind == "task_curves" {
                " draws the evaluations during training".to_string()
            } else {
                let named: Vec<&str> = r.render.metrics().iter().map(String::as_str).filter(|m| matches!(*m, "FT" | "AUC")).collect();
                format!(": metric {} is an area under the evaluations during training", named.join(" and "))
            };
            return Err(spec_err(file, r.at, format!("report `{}`{what}: set `defaults.eval_every: K` (steps between evaluations)", r.name)));
        }
        // A stratified bootstrap over seeds, and a profile's band, need two seeds at least.
        if seeds.len() < 2
            && let Some(r) = reports.iter().find(|r| r.render.resamples_within_tasks())
        {
            return Err(spec_err(
                file,
                r.at,
                format!("report `{}` ({}): its intervals resample the seeds within each task, so it needs at least 2 seeds (the pipeline has 1)", r.name, r.kind),
            ));
        }
        let slurm = match &raw.slurm {
            None => SlurmSpec::default(),
            Some(s) => check_slurm(file, s)?,
        };
        let source = Edited::plain(text);
        let python = raw.python.as_ref().map(|s| (s.value.clone(), Loc::from(s)));
        if let Some((s, at)) = &python
            && s.trim().is_empty()
        {
            return Err(err(*at, "`python` must name an interpreter (a path, or a name on PATH)".into()));
        }
        let root = Path::new(file).parent().map(Path::to_path_buf).unwrap_or_default();
        let root = if root.as_os_str().is_empty() { std::path::PathBuf::from(".") } else { root };
        let root = std::fs::canonicalize(&root).unwrap_or(root);
        Ok(Pipeline { file: file.to_string(), name, benchmarks, seeds, defaults, bench_params, methods, reports, slurm, profile, labels, source, python, root })
    }
}

/// A `label:` value: a non-empty string of one line.
fn check_label(file: &str, at: Loc, what: &str, v: &Value) -> Result<String, PipelineError> {
    match v.as_str() {
        Some(s) if !s.trim().is_empty() && !s.contains('\n') => Ok(s.to_string()),
        _ => Err(spec_err(file, at, format!("`{what}` = {} must be a non-empty one-line string, e.g. `label: \"ARL (ours)\"`", show_value(v)))),
    }
}

fn check_resources(file: &str, at: Loc, where_: &str, r: &RawResources) -> Result<SlurmResources, PipelineError> {
    if let Some(t) = &r.time {
        let ok = !t.value.is_empty() && t.value.chars().all(|c| c.is_ascii_digit() || c == ':' || c == '-');
        if !ok {
            return Err(spec_err(file, t.into(), format!("`{where_}time` = `{}` is not a Slurm time (minutes, `HH:MM:SS` or `D-HH:MM:SS`)", t.value)));
        }
    }
    if let Some(m) = &r.mem {
        let digits = m.value.trim_end_matches(['K', 'M', 'G', 'T']);
        if digits.is_empty() || !digits.chars().all(|c| c.is_ascii_digit()) || m.value.len() - digits.len() > 1 {
            return Err(spec_err(file, m.into(), format!("`{where_}mem` = `{}` is not a Slurm size (a number with K, M, G or T)", m.value)));
        }
    }
    if let Some(c) = &r.cpus
        && !(1..=1024).contains(&c.value)
    {
        return Err(spec_err(file, c.into(), format!("`{where_}cpus` = {} is out of range (valid: 1..=1024)", c.value)));
    }
    if let Some(e) = r.extra.iter().find(|e| !e.starts_with('-')) {
        return Err(spec_err(file, at, format!("`{where_}extra` entry `{e}` is not an sbatch option (they start with `-`)")));
    }
    Ok(SlurmResources {
        partition: r.partition.clone(),
        time: r.time.as_ref().map(|t| t.value.clone()),
        mem: r.mem.as_ref().map(|m| m.value.clone()),
        cpus: r.cpus.as_ref().map(|c| c.value),
        extra: r.extra.clone(),
    })
}

fn check_slurm(file: &str, s: &Spanned<RawSlurm>) -> Result<SlurmSpec, PipelineError> {
    let at = Loc::from(s);
    let raw = &s.value;
    let all = RawResources {
        partition: raw.partition.clone(),
        time: raw.time.clone(),
        mem: raw.mem.clone(),
        cpus: raw.cpus.clone(),
        extra: raw.extra.clone(),
    };
    let mut spec = SlurmSpec { all: check_resources(file, at, "slurm.", &all)?, ..SlurmSpec::default() };
    if let Some(r) = &raw.retries {
        if r.value > 10 {
            return Err(spec_err(file, r.into(), format!("`slurm.retries` = {} is out of range (valid: 0..=10)", r.value)));
        }
        spec.retries = r.value;
    }
    if let Some(t) = &raw.throttle {
        if t.value == 0 {
            return Err(spec_err(file, t.into(), "`slurm.throttle` must be at least 1 (tasks of one array running at once)"));
        }
        spec.throttle = Some(t.value);
    }
    for (kind, r) in &raw.kinds {
        if !SLURM_KINDS.contains(&kind.as_str()) {
            return Err(spec_err(file, r.into(), format!("`slurm.kinds.{kind}` is not a stage kind (valid: {})", SLURM_KINDS.join(", "))));
        }
        spec.kinds.insert(kind.clone(), check_resources(file, r.into(), &format!("slurm.kinds.{kind}."), &r.value)?);
    }
    Ok(spec)
}

/// `defaults.task_steps` when a pipeline does not set it (the paper's T).
pub const DEFAULT_TASK_STEPS: usize = 5000;
/// `defaults.eval_episodes` when a pipeline does not set it.
pub const DEFAULT_EVAL_EPISODES: usize = 25;

fn check_defaults(file: &str, raw: Option<&Spanned<RawDefaults>>) -> Result<Defaults, PipelineError> {
    let none = RawDefaults::default();
    let d = raw.map(|s| &s.value).unwrap_or(&none);
    let get = |f: &Option<Spanned<u64>>, name: &str, default: u64, min: u64, max: u64| match f {
        None => Ok(default as usize),
        Some(v) if v.value >= min && v.value <= max => Ok(v.value as usize),
        Some(v) => Err(spec_err(
            file,
            v.into(),
            format!("`defaults.{name}` = {} is out of range (valid: {min}..={max})", v.value),
        )),
    };
    if let Some(k) = &d.eval_every {
        let steps = d.task_steps.as_ref().map_or(DEFAULT_TASK_STEPS as u64, |t| t.value);
        if k.value == 0 || k.value > steps {
            return Err(spec_err(
                file,
                k.into(),
                format!("`defaults.eval_every` = {}: must be a whole number in 1..={steps} (at most a task's `task_steps`)", k.value),
            ));
        }
    }
    if let Some(t) = d.tasks.as_ref().filter(|t| t.value == 0) {
        return Err(spec_err(file, t.into(), "`defaults.tasks` = 0: a run needs at least 1 task (at most the benchmark's number of tasks, 4 for lf, po and rp)".to_string()));
    }
    Ok(Defaults {
        tasks: get(&d.tasks, "tasks", 4, 1, u32::MAX as u64)?,
        tasks_at: d.tasks.as_ref().map(Loc::from).or(raw.map(Loc::from)).unwrap_or(Loc { line: 1, column: 1 }),
        task_steps: get(&d.task_steps, "task_steps", DEFAULT_TASK_STEPS as u64, 1, u32::MAX as u64)?,
        eval_episodes: get(&d.eval_episodes, "eval_episodes", DEFAULT_EVAL_EPISODES as u64, 1, 1_000_000)?,
        babble_steps: match &d.babble_steps {
            None => None,
            Some(_) => Some(get(&d.babble_steps, "babble_steps", 0, 1, u32::MAX as u64)?),
        },
        eval_all_tasks: match &d.eval_tasks {
            None => false,
            Some(v) if v.value == "seen" => false,
            Some(v) if v.value == "all" => true,
            Some(v) => return Err(spec_err(file, v.into(), format!("`defaults.eval_tasks` = `{}`: valid values are `seen` (default) and `all`", v.value))),
        },
        eval_initial: d.eval_initial.as_ref().is_some_and(|v| v.value),
        truncation: match &d.truncation {
            None => crate::protocol::Truncation::default(),
            Some(v) => crate::protocol::Truncation::parse(&v.value).ok_or_else(|| {
                spec_err(file, v.into(), format!("`defaults.truncation` = `{}`: {}", v.value, crate::protocol::Truncation::VALUES))
            })?,
        },
        eval_every: d.eval_every.as_ref().map(|k| k.value as usize),
    })
}

/// Expands one method's grid: the product of its axes, where each `zip` group of axes
/// advances together as one axis, minus the `exclude`d points.
fn expand_method(file: &str, name: &str, m: &Spanned<RawMethod>) -> Result<Vec<MethodPoint>, PipelineError> {
    let raw = &m.value;
    let at = Loc::from(m);
    let err = |at: Loc, msg: String| spec_err(file, at, format!("method `{name}`: {msg}"));
    if raw.kind.value.trim().is_empty() {
        return Err(err((&raw.kind).into(), "`kind` must not be empty".into()));
    }
    let entry = check_entry(raw).map_err(|(at, msg)| err(at, msg))?;
    for (axis, values) in &raw.grid {
        if values.value.is_empty() {
            return Err(err(values.into(), format!("grid axis `{axis}` is empty (give at least one value)")));
        }
    }
    // Dimensions: a zip group (several axes of one length) or a lone axis.
    let mut zipped: BTreeMap<&str, usize> = BTreeMap::new();
    let mut dims: Vec<Vec<&str>> = Vec::new();
    for (gi, group) in raw.zip.iter().enumerate() {
        let gat = Loc::from(group);
        if group.value.len() < 2 {
            return Err(err(gat, "a `zip` group names at least two grid axes".into()));
        }
        let mut len = None;
        for axis in &group.value {
            let Some(values) = raw.grid.get(axis) else {
                let valid: Vec<&str> = raw.grid.keys().map(String::as_str).collect();
                return Err(err(gat, format!("`zip` names `{axis}`, which is not a grid axis (valid: {})", valid.join(", "))));
            };
            if zipped.insert(axis, gi).is_some() {
                return Err(err(gat, format!("grid axis `{axis}` is in two `zip` groups")));
            }
            match len {
                None => len = Some(values.value.len()),
                Some(l) if l != values.value.len() => {
                    return Err(err(gat, format!("zipped axes must have equal lengths: `{axis}` has {}, the group's first has {l}", values.value.len())));
                }
                _ => {}
            }
        }
        dims.push(group.value.iter().map(String::as_str).collect());
    }
    for axis in raw.grid.keys() {
        if !zipped.contains_key(axis.as_str()) {
            dims.push(vec![axis.as_str()]);
        }
    }
    dims.sort();
    // As for seeds: a value listed twice would be one grid point computed under two labels.
    // A lone axis must not repeat a value; a zip group, a tuple (`C: [2500, 2500, 1000]`
    // zipped with three values of chi is three points).
    for dim in &dims {
        let axis = &raw.grid[dim[0]];
        let tuple = |i: usize| dim.iter().map(|a| &raw.grid[*a].value[i]).collect::<Vec<_>>();
        for i in 0..axis.value.len() {
            if let Some(j) = (0..i).find(|&j| tuple(j).iter().zip(tuple(i)).all(|(u, v)| values_equal(u, v))) {
                let what = if dim.len() == 1 {
                    format!("grid axis `{}` lists {} twice", dim[0], show_value(&axis.value[i]))
                } else {
                    let shown: Vec<String> = dim.iter().map(|a| format!("{a} = {}", show_value(&raw.grid[*a].value[i]))).collect();
                    format!("zipped grid axes give the point {} twice (positions {} and {})", shown.join(", "), j + 1, i + 1)
                };
                return Err(err(axis.into(), what));
            }
        }
    }
    let mut points: Vec<ParamMap> = vec![ParamMap::new()];
    for dim in &dims {
        let len = raw.grid[dim[0]].value.len();
        let mut next = Vec::with_capacity(points.len() * len);
        for p in &points {
            for i in 0..len {
                let mut q = p.clone();
                for axis in dim {
                    q.insert(axis.to_string(), raw.grid[*axis].value[i].clone());
                }
                next.push(q);
            }
        }
        points = next;
    }
    for ex in &raw.exclude {
        for axis in ex.value.keys() {
            if !raw.grid.contains_key(axis) {
                let valid: Vec<&str> = raw.grid.keys().map(String::as_str).collect();
                return Err(err(ex.into(), format!("`exclude` names `{axis}`, which is not a grid axis (valid: {})", valid.join(", "))));
            }
        }
        points.retain(|p| !ex.value.iter().all(|(k, v)| p.get(k).is_some_and(|pv| values_equal(pv, v))));
    }
    if points.is_empty() {
        return Err(err(at, "`exclude` removes every grid point: the grid is empty".into()));
    }
    Ok(points
        .into_iter()
        .map(|grid| {
            let mut params: ParamMap = raw.params.iter().map(|(k, v)| (k.clone(), v.value.clone())).collect();
            params.extend(grid.clone());
            let mut param_at: BTreeMap<String, Loc> = raw.params.iter().map(|(k, v)| (k.clone(), Loc::from(v))).collect();
            param_at.extend(grid.keys().map(|k| (k.clone(), Loc::from(&raw.grid[k]))));
            let label = if grid.is_empty() {
                name.to_string()
            } else {
                let parts: Vec<String> = grid.iter().map(|(k, v)| format!("{k}={}", show_value(v))).collect();
                format!("{name}[{}]", parts.join(","))
            };
            MethodPoint { method: name.to_string(), label, kind: raw.kind.value.clone(), entry: entry.clone(), params, grid, on_bench: BTreeMap::new(), at, param_at }
        })
        .collect())
}

/// A method's `entry:`: required for kind `python` (and its parameters may not use the
/// engine's names for it), refused for every other kind.
fn check_entry(raw: &RawMethod) -> Result<Option<(String, Loc)>, (Loc, String)> {
    let python = raw.kind.value == "python";
    match &raw.entry {
        None if python => Err((
            (&raw.kind).into(),
            "a method of kind python names its agent with `entry: FILE.py:Name` (a file beside the pipeline) or `entry: package.module:Name`".into(),
        )),
        None => Ok(None),
        Some(e) if !python => Err((e.into(), format!("`entry` is for methods of kind python; kind `{}` is arlpipe's own", raw.kind.value))),
        Some(e) => {
            let (where_, name) = e.value.rsplit_once(':').unwrap_or(("", ""));
            if where_.trim().is_empty() || name.trim().is_empty() {
                return Err((e.into(), format!("entry `{}` is not `FILE.py:Name` or `package.module:Name`", e.value)));
            }
            let reserved = |k: &str| ["entry", "python"].contains(&k);
            if let Some((k, v)) = raw.params.iter().find(|(k, _)| reserved(k)) {
                return Err((v.into(), format!("parameter `{k}` is the engine's own for a Python method (its entry and what it runs); name the agent's parameter otherwise")));
            }
            if let Some((k, v)) = raw.grid.iter().find(|(k, _)| reserved(k)) {
                return Err((v.into(), format!("grid axis `{k}` is the engine's own for a Python method; name the agent's parameter otherwise")));
            }
            Ok(Some((e.value.clone(), e.into())))
        }
    }
}

fn check_reports(
    file: &str,
    raw: &[Spanned<BTreeMap<String, Spanned<Value>>>],
    benchmarks: &[String],
    methods: &BTreeSet<String>,
    axes: &BTreeSet<String>,
) -> Result<Vec<ReportSpec>, PipelineError> {
    let mut specs: Vec<ReportSpec> = Vec::new();
    let mut raw_inputs: Vec<Vec<(String, Loc)>> = Vec::new();
    for entry in raw {
        let at = Loc::from(entry);
        let e = |at: Loc, m: String| spec_err(file, at, format!("report: {m}"));
        let kind = match entry.value.get("kind") {
            None => return Err(e(at, format!("missing `kind` (valid: {})", REPORT_KINDS.join(", ")))),
            Some(k) => match k.value.as_str() {
                Some(s) if REPORT_KINDS.contains(&s) => s.to_string(),
                _ => {
                    return Err(e(k.into(), format!("unknown kind {} (valid: {})", show_value(&k.value), REPORT_KINDS.join(", "))));
                }
            },
        };
        let name = match entry.value.get("name") {
            None => kind.clone(),
            Some(n) => match n.value.as_str() {
                Some(s) if !s.is_empty() => s.to_string(),
                _ => return Err(e(n.into(), "`name` must be a non-empty string".into())),
            },
        };
        if specs.iter().any(|s| s.name == name) {
            return Err(e(at, format!("two reports are named `{name}` (give each a distinct `name`)")));
        }
        let mut inputs = Vec::new();
        if let Some(list) = entry.value.get("inputs") {
            let Some(items) = list.value.as_array() else {
                return Err(e(list.into(), "`inputs` must be a list of method or report names".into()));
            };
            for item in items {
                let Some(s) = item.as_str() else {
                    return Err(e(list.into(), format!("`inputs` entry {} is not a name", show_value(item))));
                };
                inputs.push((s.to_string(), Loc::from(list)));
            }
        }
        if let Some(g) = entry.value.get("group_by") {
            let Some(items) = g.value.as_array() else {
                return Err(e(g.into(), "`group_by` must be a list of axes".into()));
            };
            for item in items {
                match item.as_str() {
                    Some(s) if axes.contains(s) => {}
                    _ => {
                        let valid: Vec<&str> = axes.iter().map(String::as_str).collect();
                        return Err(e(g.into(), format!("`group_by` axis {} is unknown (valid: {})", show_value(item), valid.join(", "))));
                    }
                }
            }
        }
        let params: ParamMap = entry
            .value
            .iter()
            .filter(|(k, _)| !matches!(k.as_str(), "kind" | "name" | "inputs"))
            .map(|(k, v)| (k.clone(), v.value.clone()))
            .collect();
        // The renderer's own types check every key and value of the entry.
        let mut entry_json: serde_json::Map<String, Value> = params.clone().into_iter().collect();
        entry_json.insert("kind".into(), Value::String(kind.clone()));
        if let Some(n) = entry.value.get("name") {
            entry_json.insert("name".into(), n.value.clone());
        }
        let render: crate::report::ReportSpec = serde_json::from_value(Value::Object(entry_json))
            .map_err(|x| e(at, format!("`{kind}`: {x}")))?;
        let index = specs.len();
        // At the key an error names, where the entry writes it (`interval:`, `metrics:`).
        let key_at = |x: &crate::report::ReportError| {
            let key = match x {
                crate::report::ReportError::Field { key, .. } => Some(*key),
                crate::report::ReportError::Unknown { what: "metric", .. } => Some("metrics"),
                _ => None,
            };
            key.and_then(|k| entry.value.get(k)).map_or(at, Loc::from)
        };
        render.check(index).map_err(|x| e(key_at(&x), x.to_string()))?;
        let method_list: Vec<String> = methods.iter().cloned().collect();
        let params_list: Vec<String> = axes.iter().filter(|a| !REPORT_AXES.contains(&a.as_str())).cloned().collect();
        render.check_names(index, benchmarks, &method_list, &params_list).map_err(|x| e(at, x.to_string()))?;
        specs.push(ReportSpec { name, render, kind, params, inputs: Vec::new(), at });
        raw_inputs.push(inputs);
    }
    // Resolve names: a method name first, then a report name.
    for (i, inputs) in raw_inputs.iter().enumerate() {
        let mut resolved = Vec::new();
        for (n, at) in inputs {
            if methods.contains(n) {
                resolved.push(ReportInput::Method(n.clone()));
            } else if specs.iter().any(|s| &s.name == n) {
                resolved.push(ReportInput::Report(n.clone()));
            } else {
                let mut valid: Vec<&str> = methods.iter().map(String::as_str).collect();
                valid.extend(specs.iter().map(|s| s.name.as_str()));
                return Err(spec_err(
                    file,
                    *at,
                    format!("report `{}`: input `{n}` is neither a method nor a report (valid: {})", specs[i].name, valid.join(", ")),
                ));
            }
        }
        if resolved.is_empty() {
            resolved = methods.iter().map(|m| ReportInput::Method(m.clone())).collect();
        }
        specs[i].inputs = resolved;
    }
    order_reports(file, specs)
}

/// Orders reports so each comes after the reports it reads; a cycle is an error naming it.
fn order_reports(file: &str, specs: Vec<ReportSpec>) -> Result<Vec<ReportSpec>, PipelineError> {
    let index: BTreeMap<&str, usize> = specs.iter().enumerate().map(|(i, s)| (s.name.as_str(), i)).collect();
    // 0 = unvisited, 1 = on the stack, 2 = done.
    let mut state = vec![0u8; specs.len()];
    let mut order = Vec::new();
    fn visit(
        i: usize,
        specs: &[ReportSpec],
        index: &BTreeMap<&str, usize>,
        state: &mut [u8],
        stack: &mut Vec<usize>,
        order: &mut Vec<usize>,
    ) -> Result<(), Vec<usize>> {
        if state[i] == 2 {
            return Ok(());
        }
        if state[i] == 1 {
            let from = stack.iter().position(|&s| s == i).unwrap_or(0);
            let mut cycle = stack[from..].to_vec();
            cycle.push(i);
            return Err(cycle);
        }
        state[i] = 1;
        stack.push(i);
        for input in &specs[i].inputs {
            if let ReportInput::Report(n) = input {
                visit(index[n.as_str()], specs, index, state, stack, order)?;
            }
        }
        stack.pop();
        state[i] = 2;
        order.push(i);
        Ok(())
    }
    for i in 0..specs.len() {
        if let Err(cycle) = visit(i, &specs, &index, &mut state, &mut Vec::new(), &mut order) {
            let names: Vec<&str> = cycle.iter().map(|&c| specs[c].name.as_str()).collect();
            return Err(spec_err(file, specs[cycle[0]].at, format!("reports form a cycle: {}", names.join(" → "))));
        }
    }
    let mut slots: Vec<Option<ReportSpec>> = specs.into_iter().map(Some).collect();
    Ok(order.into_iter().filter_map(|i| slots[i].take()).collect())
}
