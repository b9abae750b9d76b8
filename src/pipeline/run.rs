//! A run of a pipeline from its file to its reports, as one library call: what `arlpipe run`
//! does, and what a binding in another language calls (`arlpipe.run(file, jobs=…)`).
//!
//! ```text
//! Session::load(file)        Pipeline::load → Graph::build (the binary's runners and code)
//! Session::run(loaded, opts) Store::open → classify → --only / --force → Executor::execute
//!                            → write_reports (a report never fails a run) → RunSummary
//! ```
//!
//! Nothing here prints: what a front end shows along the way it gets from [`RunEvents`]
//! (the local executor's progress bar on stderr is [`RunOptions::progress_bar`]).

use super::calibrate::{self, Yardstick};
use super::exec::{Executor, Job, LocalExecutor, Outcome, SlurmExecutor};
use super::graph::Graph;
use super::key::{Fingerprints, StaleReason};
use super::plan::{PlanOptions, StageState, classify};
use super::registry::{Registry, default_registry};
use super::reports::{render_reports, report_dir};
use super::spec::Pipeline;
use super::store::Store;
use crate::host::host_name;
use super::PipelineError;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A pipeline read and expanded into its stage graph (reports need both).
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The checked pipeline.
    pub pipeline: Pipeline,
    /// Its stages, keyed by this binary's code.
    pub graph: Graph,
}

impl Loaded {
    /// Reads the pipeline file, applies the command-line `overrides` and expands it into
    /// stages with `registry`'s runners, keyed by `fingerprints`.
    pub fn read(file: &Path, overrides: &[String], registry: &Registry, fingerprints: &Fingerprints) -> Result<Loaded, PipelineError> {
        Loaded::from_pipeline(Pipeline::load_with(file, overrides)?, registry, fingerprints)
    }

    /// Expands a pipeline already read (a cluster worker's, whose Python methods' folder and
    /// interpreter it was told) into stages.
    pub fn from_pipeline(pipeline: Pipeline, registry: &Registry, fingerprints: &Fingerprints) -> Result<Loaded, PipelineError> {
        let graph = Graph::build(&pipeline, registry, fingerprints).map_err(|e| pipeline.source.relocate(e))?;
        Ok(Loaded { pipeline, graph })
    }
}

/// Where a session finds its cache and writes reports, and the runners and code
/// fingerprints its stages are keyed by.
#[derive(Debug)]
pub struct Session {
    /// Cache directory (stage outputs, manifests, leases).
    pub cache: PathBuf,
    /// Report output directory (`REPORTS/<pipeline name>/`).
    pub reports: PathBuf,
    /// The stage runners.
    pub registry: Registry,
    /// The code fingerprints of the keys (this binary's, or `ARLPIPE_FINGERPRINTS`).
    pub fingerprints: Fingerprints,
}

/// Where `run` computes stages.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Where {
    /// This machine, `jobs` stages at once.
    Local,
    /// A Slurm cluster, as `sbatch` job arrays of `arlpipe worker` tasks run by `binary`.
    Slurm {
        /// The arlpipe binary the cluster's tasks run (the nodes must reach it).
        binary: PathBuf,
        /// Submit and return (`arlpipe status` follows; a later run collects).
        detach: bool,
        /// Longest pause between two queue queries.
        poll_max: Duration,
    },
}

/// How a run goes: what `arlpipe run`'s flags say.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Stages computed at once (≥ 1) on the local executor.
    pub jobs: usize,
    /// Patterns of stages recomputed even when cached (`--force`).
    pub force: Vec<String>,
    /// Patterns of the stages to run, with the inputs they need (`--only`); empty: all.
    pub only: Vec<String>,
    /// After a failed stage, keep running the stages that do not depend on it.
    pub keep_going: bool,
    /// Silence after which another process's lease is presumed dead.
    pub lease_ttl: Duration,
    /// Re-check cached entries' digests before trusting them.
    pub verify: bool,
    /// Where the stages run.
    pub executor: Where,
    /// Draw the local executor's progress bar (or, off a terminal, a line per stage) on stderr.
    pub progress_bar: bool,
    /// Lend idle cores to the running stages as threads (`compute`); off, each stage
    /// runs on its own thread only. Either way the bytes are the same.
    pub lend_cores: bool,
    /// How a local run stops when asked to (the CLI's Ctrl-C); `None`: it is not asked.
    pub interrupt: Option<super::exec::Interrupt>,
}

impl RunOptions {
    /// A local run on `jobs` cores: every stage, failing fast, verifying the cache, no bar.
    pub fn local(jobs: usize) -> Self {
        RunOptions {
            jobs: jobs.max(1),
            force: Vec::new(),
            only: Vec::new(),
            keep_going: false,
            lease_ttl: Duration::from_secs(30),
            verify: true,
            executor: Where::Local,
            progress_bar: false,
            lend_cores: true,
            interrupt: None,
        }
    }
}

/// What a run found before computing anything.
#[derive(Debug, Clone, PartialEq)]
pub struct Planned {
    /// The pipeline's name.
    pub name: String,
    /// Its stages.
    pub stages: usize,
    /// Stages already cached.
    pub cached: usize,
    /// Stages this run computes (or submits).
    pub to_run: usize,
}

/// What a run tells its front end along the way; every method does nothing by default.
pub trait RunEvents {
    /// The plan, before any stage starts.
    fn planned(&self, _planned: &Planned) {}
    /// This host's yardstick was measured (the cache had none).
    fn measured_yardstick(&self, _yardstick: &Yardstick) {}
    /// Something the user should know that does not stop the run (a corrupt entry recomputed).
    fn warning(&self, _message: &str) {}
}

/// A front end that wants no news.
#[derive(Debug, Clone, Copy, Default)]
pub struct Quiet;
impl RunEvents for Quiet {}

/// The reports a run (or `arlpipe report`) wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct WrittenReports {
    /// The folder, `REPORTS/<pipeline name>/`.
    pub dir: PathBuf,
    /// Every file written, `report.pdf` last.
    pub files: Vec<PathBuf>,
    /// The pipeline file the folder held the report of before, when another one of the same
    /// `name:` (its report was replaced).
    pub replaced_other: Option<String>,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// What it found before computing.
    pub planned: Planned,
    /// Stages computed by this process.
    pub computed: usize,
    /// Stages another process published while this one waited for their leases.
    pub by_other: usize,
    /// Failed stages: (run id, what went wrong), in plan order.
    pub failed: Vec<(String, String)>,
    /// Stages not run (an input failed, or the run stopped at the first failure).
    pub skipped: usize,
    /// Stages queued on the cluster (`--detach`).
    pub submitted: usize,
    /// Whether the run only submitted (`--detach`): nothing was collected, no report written.
    pub detached: bool,
    /// Wall-clock seconds of the execution.
    pub seconds: f64,
    /// The reports written (none when the pipeline has none, or detached).
    pub reports: Option<WrittenReports>,
    /// Why the reports could not be written (the run's outcome is still its stages').
    pub report_error: Option<String>,
}

impl RunSummary {
    /// `Ok` when every stage of the plan is now computed (or submitted, detached), else the
    /// failure as [`PipelineError::StagesFailed`].
    pub fn check(&self) -> Result<(), PipelineError> {
        if self.failed.is_empty() && self.skipped == 0 {
            return Ok(());
        }
        Err(PipelineError::StagesFailed {
            failed: self.failed.len(),
            skipped: self.skipped,
            first: self.failed.first().map(|(id, msg)| format!("{id}: {msg}")),
        })
    }
}

/// The file in a report folder that names the pipeline file it was rendered from.
const SOURCE_NOTE: &str = "pipeline-file.txt";

impl Session {
    /// A session on `cache` and `reports` with the binary's runners and fingerprints.
    pub fn new(cache: impl Into<PathBuf>, reports: impl Into<PathBuf>) -> Self {
        Session { cache: cache.into(), reports: reports.into(), registry: default_registry(), fingerprints: Fingerprints::from_env() }
    }

    /// Reads the pipeline file and expands it into stages.
    pub fn load(&self, file: &Path) -> Result<Loaded, PipelineError> {
        self.load_with(file, &[])
    }

    /// Reads the pipeline file, applies the command-line `overrides` (`path.to.key=value`)
    /// and expands it into stages; an error in an override's value names the override.
    pub fn load_with(&self, file: &Path, overrides: &[String]) -> Result<Loaded, PipelineError> {
        Loaded::read(file, overrides, &self.registry, &self.fingerprints)
    }

    /// The cache, created when missing (for verbs that write it).
    pub fn open(&self) -> Result<Store, PipelineError> {
        Store::open(&self.cache)
    }

    /// The cache for verbs that only read it (a missing cache reads as empty, nothing is created).
    pub fn open_read(&self) -> Store {
        Store::read_only(&self.cache)
    }

    /// Loads `file` with `overrides` and runs it ([`Session::run`]).
    pub fn run_file(&self, file: &Path, overrides: &[String], opts: &RunOptions, events: &dyn RunEvents) -> Result<RunSummary, PipelineError> {
        let loaded = self.load_with(file, overrides)?;
        self.run(&loaded, opts, events)
    }

    /// Computes every stage of `loaded` that is not cached (those `opts.only` names, and the
    /// inputs they need), then writes the pipeline's reports from what the cache holds.
    /// `Err` when the run cannot start or its executor cannot work; failed stages are in the
    /// summary ([`RunSummary::check`]).
    pub fn run(&self, loaded: &Loaded, opts: &RunOptions, events: &dyn RunEvents) -> Result<RunSummary, PipelineError> {
        let (pipeline, graph) = (&loaded.pipeline, &loaded.graph);
        let slurm = matches!(opts.executor, Where::Slurm { .. });
        let store = self.open()?;
        store.clean_stale_temps();
        let force = graph.select(&opts.force, "--force")?;
        let ttl = opts.lease_ttl.max(Duration::from_secs(1));
        let states = classify(graph, &store, &PlanOptions { verify: opts.verify, reasons: false, force: force.clone(), lease_ttl: ttl });
        let mut todo: Vec<usize> =
            (0..states.len()).filter(|&i| matches!(states[i], StageState::ToRun(_) | StageState::Running(_))).collect();
        if !opts.only.is_empty() {
            let wanted = graph.with_inputs(graph.select(&opts.only, "--only")?);
            todo.retain(|i| wanted.contains(i));
        }
        let cached = states.iter().filter(|s| **s == StageState::Cached).count();
        for &i in &todo {
            if let StageState::ToRun(r) = &states[i] {
                for reason in r.iter().filter(|r| matches!(r, StaleReason::Corrupt { .. })) {
                    events.warning(&format!("{}: {reason}; recomputing", graph.stages[i].run_id));
                }
            }
        }
        if slurm && !force.is_empty() {
            return Err(PipelineError::Options(
                "--force is not supported with --executor slurm: run the forced stages locally, or remove their entries with `arlpipe gc`".into(),
            ));
        }
        let planned = Planned { name: graph.name.clone(), stages: states.len(), cached, to_run: todo.len() };
        events.planned(&planned);
        if !slurm && !todo.is_empty()
            && let Some(y) = calibrate_if_missing(&store)
        {
            events.measured_yardstick(&y);
        }
        // `arlpipe status` without a file lists what ran here; a cache that cannot take the
        // record still runs.
        if let Err(e) = super::record_run(&store, &graph.name, Path::new(&pipeline.file), graph.stages.len()) {
            events.warning(&e.to_string());
        }
        let job = Job { graph, store: &store, registry: &self.registry, todo: &todo, force: &force, lease_ttl: ttl };
        let detached = matches!(opts.executor, Where::Slurm { detach: true, .. });
        let report = match &opts.executor {
            Where::Local => LocalExecutor {
                jobs: opts.jobs.max(1),
                keep_going: opts.keep_going,
                progress: opts.progress_bar,
                lend_cores: opts.lend_cores,
                interrupt: opts.interrupt.clone(),
            }
            .execute(&job),
            Where::Slurm { binary, detach, poll_max } => SlurmExecutor {
                spec: pipeline.slurm.clone(),
                pipeline_text: pipeline.source.text.clone(),
                binary: binary.clone(),
                detach: *detach,
                poll_max: (*poll_max).max(Duration::from_secs(1)),
                verbose: true,
            }
            .execute(&job),
        }?;
        let failed: Vec<(String, String)> = report
            .outcomes
            .iter()
            .enumerate()
            .filter_map(|(p, o)| match o {
                Outcome::Failed(msg) => Some((graph.stages[todo[p]].run_id.clone(), msg.clone())),
                _ => None,
            })
            .collect();
        let mut summary = RunSummary {
            planned,
            computed: report.count(|o| matches!(o, Outcome::Computed(_))),
            by_other: report.count(|o| *o == Outcome::ByOther),
            failed,
            skipped: report.count(|o| *o == Outcome::Skipped),
            submitted: report.count(|o| matches!(o, Outcome::Submitted(_))),
            detached,
            seconds: report.seconds,
            reports: None,
            report_error: None,
        };
        // Reports render what exists, so a run with failures still gets a report with its
        // missing cells marked. A report never fails a run: the run's outcome is its stages'
        // (the entries were checked at plan time; `arlpipe report` re-renders and fails loudly).
        if !detached && !pipeline.reports.is_empty() {
            match self.write_reports(loaded, &store) {
                Ok(w) => summary.reports = Some(w),
                Err(e) => summary.report_error = Some(e.to_string()),
            }
        }
        Ok(summary)
    }

    /// Renders the pipeline's reports from the cache. The folder is named after the
    /// pipeline's `name:`, so when it last held the report of another pipeline file with the
    /// same name, [`WrittenReports::replaced_other`] names that file.
    pub fn write_reports(&self, loaded: &Loaded, store: &Store) -> Result<WrittenReports, PipelineError> {
        let p = &loaded.pipeline;
        let dir = report_dir(p, &self.reports);
        let this = Path::new(&p.file).canonicalize().unwrap_or_else(|_| PathBuf::from(&p.file)).display().to_string();
        let before = std::fs::read_to_string(dir.join(SOURCE_NOTE)).ok().map(|s| s.trim().to_string());
        let files = render_reports(p, &loaded.graph, store, &self.fingerprints, &self.reports)?;
        if !files.is_empty() {
            let _ = std::fs::write(dir.join(SOURCE_NOTE), format!("{this}\n"));
        }
        Ok(WrittenReports { dir, files, replaced_other: before.filter(|b| *b != this) })
    }
}

/// Measures this host's yardstick (`arlpipe calibrate`, half a CPU second) when the cache
/// has none, before any stage starts, so that the costs table and `show` can say how close
/// the stages came to it; returns it when measured and kept. A cache that cannot be written
/// keeps no yardstick: the run goes on.
pub fn calibrate_if_missing(store: &Store) -> Option<Yardstick> {
    if calibrate::load(store.root(), &host_name()).is_some() {
        return None;
    }
    let y = calibrate::measure(0.5);
    calibrate::save(store.root(), &y).is_ok().then_some(y)
}

/// The number of cores, the default of `--jobs`.
pub fn cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}
