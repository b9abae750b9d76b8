//! The pipeline verbs: `run`, `plan`, `why`, `show`, `gc`, `worker`, `status`.

use super::global::{Failure, Global};
use super::session::{OVERRIDES_HELP, fail, load, print_reports, session};
use arlpipe::pipeline::exec::schedule;
use anyhow::anyhow;
use arlpipe::pipeline::accept::{self, AcceptError};
use arlpipe::pipeline::exec::{Job, Leased, compute_leased};
use arlpipe::pipeline::calibrate::Yardstick;
use arlpipe::pipeline::run::{calibrate_if_missing, cores};
use arlpipe::pipeline::{
    CacheIndex, Graph, PipelineError, PlanOptions, Planned, RunEvents, RunOptions, StageState, Store, Where, apply_gc,
    classify, default_registry, matches_stage, plan_gc,
};
use std::collections::BTreeSet;
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

/// Arguments of `arlpipe run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub places: super::Places,
    /// The pipeline file.
    pub file: PathBuf,
    #[arg(help = OVERRIDES_HELP, value_name = "PATH=VALUE")]
    pub overrides: Vec<String>,
    /// Stages computed at once (≥ 1; default: the number of cores).
    #[arg(long, short, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=4096))]
    pub jobs: Option<usize>,
    /// Recompute the stages matching this pattern even when cached (run id, glob such as
    /// `toy/*/train2*`, or key prefix); may be repeated.
    #[arg(long)]
    pub force: Vec<String>,
    /// Run only the stages matching this pattern (run id glob such as `*/seed1/*`, or key
    /// prefix) and the inputs they need; may be repeated. Reports still cover the whole
    /// grid, with what did not run marked missing.
    #[arg(long)]
    pub only: Vec<String>,
    /// After a failed stage, keep running the stages that do not depend on it.
    #[arg(long)]
    pub keep_going: bool,
    /// Seconds without heartbeat after which another process's lease is presumed dead.
    #[arg(long, default_value_t = 30)]
    pub lease_ttl: u64,
    /// Trust cached entries without re-checking their digests (faster on huge caches;
    /// a corrupt entry then goes unnoticed by this run).
    #[arg(long)]
    pub no_verify: bool,
    /// Run each stage on its own thread only, never lending idle cores to running stages
    /// (the same bytes either way; for timing the threads against one thread per stage).
    #[arg(long)]
    pub one_thread_per_stage: bool,
    /// Where stages run: `local` (this machine's cores) or `slurm` (job arrays on the
    /// cluster this machine submits to; the cache must be on a file system the compute
    /// nodes share).
    #[arg(long, value_enum, default_value_t = ExecutorKind::Local)]
    pub executor: ExecutorKind,
    /// With `--executor slurm`: submit and exit; `arlpipe status FILE` follows progress and
    /// `arlpipe run FILE` later collects the results (and submits only what is missing).
    #[arg(long)]
    pub detach: bool,
    /// With `--executor slurm`: longest pause in seconds between two queue queries.
    #[arg(long, default_value_t = 30)]
    pub poll_max: u64,
}

/// Where `arlpipe run` computes stages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ExecutorKind {
    /// This machine, one stage per core.
    Local,
    /// A Slurm cluster, as `sbatch` job arrays.
    Slurm,
}
/// Arguments of `arlpipe plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    #[command(flatten)]
    pub places: super::Places,
    /// The pipeline file.
    pub file: PathBuf,
    #[arg(help = OVERRIDES_HELP, value_name = "PATH=VALUE")]
    pub overrides: Vec<String>,
    /// Print the plan as JSON (one object per stage).
    #[arg(long)]
    pub json: bool,
    /// Cores to estimate the run's wall time for (default: this machine's).
    #[arg(short = 'j', long)]
    pub jobs: Option<usize>,
    /// Estimate the run as `run --one-thread-per-stage` makes it: no idle core lent to a
    /// running stage (what a run took before threads inside a stage).
    #[arg(long)]
    pub one_thread_per_stage: bool,
}
/// Arguments of `arlpipe why`.
#[derive(Debug, clap::Args)]
pub struct WhyArgs {
    #[command(flatten)]
    pub places: super::Places,
    /// The pipeline file.
    pub file: PathBuf,
    /// The stage (run id, glob or key prefix); a glob that names several explains each.
    pub stage: String,
    #[arg(help = OVERRIDES_HELP, value_name = "PATH=VALUE")]
    pub overrides: Vec<String>,
}
/// Arguments of `arlpipe show`.
#[derive(Debug, clap::Args)]
pub struct ShowArgs {
    #[command(flatten)]
    pub places: super::Places,
    /// `[FILE] STAGE [PATH=VALUE…]`: the stage (key prefix, run id or glob over run ids)
    /// among the cached ones; with a pipeline file first, among that pipeline's stages (a glob
    /// then shows every cached stage it names), the file's overrides after the stage.
    #[arg(num_args = 1.., required = true, value_names = ["FILE", "STAGE"])]
    pub args: Vec<String>,
    /// Print the manifest as stored (JSON; the pattern must name one stage).
    #[arg(long)]
    pub json: bool,
}
/// Arguments of `arlpipe gc`.
#[derive(Debug, clap::Args)]
pub struct GcArgs {
    #[command(flatten)]
    pub places: super::Places,
    /// Pipelines whose stages are kept (besides the keys listed in `CACHE/pins/*.txt`).
    pub files: Vec<PathBuf>,
    /// List what would be removed, removing nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Also remove entries that other pipeline files in `pipelines/` still reach (without
    /// it, gc refuses and names those files).
    #[arg(long)]
    pub yes: bool,
}
/// Arguments of `arlpipe worker`.
#[derive(Debug, clap::Args)]
pub struct WorkerArgs {
    #[command(flatten)]
    pub places: super::Places,
    /// The pipeline file.
    pub file: PathBuf,
    /// The stage to compute (run id, glob or key prefix; exactly one stage).
    #[arg(long)]
    pub stage: String,
    /// Seconds without heartbeat after which another process's lease is presumed dead.
    #[arg(long, default_value_t = 30)]
    pub lease_ttl: u64,
    /// Cores the stage may keep busy (its thread and helpers for its large passes); the
    /// Slurm executor passes the job's `--cpus-per-task`. Threads change no output byte.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: u32,
    /// The folder a Python method's `FILE.py:Name` entry is found against, where the file is a
    /// copy (the Slurm executor passes the original pipeline's folder).
    #[arg(long)]
    pub root: Option<PathBuf>,
    /// The interpreter of the pipeline's Python methods, over its `python:` (the Slurm
    /// executor passes the one the plan probed).
    #[arg(long)]
    pub python: Option<String>,
}
/// Arguments of `arlpipe accept`.
#[derive(Debug, clap::Args)]
pub struct AcceptArgs {
    #[command(flatten)]
    pub places: super::Places,
    /// The pipeline file.
    pub file: PathBuf,
    /// Only stages matching this pattern (run id glob such as `po/*`, or key prefix).
    pub pattern: Option<String>,
    /// Stages re-run per stage kind × benchmark × method kind (≥ 1).
    #[arg(long, default_value_t = 1, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=4096))]
    pub sample: usize,
    /// Stages re-run at once (≥ 1; default: the number of cores).
    #[arg(long, short, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=4096))]
    pub jobs: Option<usize>,
}
/// Arguments of `arlpipe status`.
#[derive(Debug, clap::Args)]
pub struct StatusArgs {
    #[command(flatten)]
    pub places: super::Places,
    /// The pipeline file (without it: every pipeline that has run on the cache).
    pub file: Option<PathBuf>,
    #[arg(help = OVERRIDES_HELP, value_name = "PATH=VALUE")]
    pub overrides: Vec<String>,
}

fn open(g: &Global) -> Result<Store, Failure> {
    Store::open(&g.cache).map_err(fail)
}

/// The cache for verbs that only read it (a missing cache reads as empty, nothing is created).
fn open_read(g: &Global) -> Store {
    Store::read_only(&g.cache)
}

/// The one stage `pattern` names, or a usage error listing the candidates.
fn one_stage(graph: &Graph, pattern: &str) -> Result<usize, Failure> {
    let found = graph.find(pattern);
    match found.len() {
        1 => Ok(found[0]),
        0 => Err(fail(PipelineError::NoSuchStage(format!("no stage of pipeline `{}` matches `{pattern}`", graph.name)))),
        n => {
            let some: Vec<&str> = found.iter().take(5).map(|&i| graph.stages[i].run_id.as_str()).collect();
            Err(fail(PipelineError::NoSuchStage(format!("`{pattern}` matches {n} stages ({}, …): name one", some.join(", ")))))
        }
    }
}

/// `--jobs`, or the number of cores.
fn jobs_or_cores(jobs: Option<usize>) -> usize {
    jobs.unwrap_or_else(cores).max(1)
}

fn out() -> std::io::BufWriter<std::io::StdoutLock<'static>> {
    std::io::BufWriter::new(std::io::stdout().lock())
}

/// The stages matching any of `patterns` (the values of option `flag`); a pattern that
/// matches none is a usage error.
fn compute_stages_matching(graph: &Graph, patterns: &[String], flag: &str) -> Result<BTreeSet<usize>, Failure> {
    graph.select(patterns, flag).map_err(fail)
}

/// What `arlpipe run` prints along the way: the plan's line, where the stages run.
struct Printed {
    where_: String,
}

impl RunEvents for Printed {
    fn planned(&self, p: &Planned) {
        println!("pipeline {}: {} stages: {} cached, {} to run ({})", p.name, p.stages, p.cached, p.to_run, self.where_);
    }
    fn measured_yardstick(&self, y: &Yardstick) {
        print_yardstick(y);
    }
    fn warning(&self, message: &str) {
        eprintln!("warning: {message}");
    }
}

fn print_yardstick(y: &Yardstick) {
    println!("yardstick of {}: {:.1} GFLOP/s (measured once per host; `arlpipe calibrate` measures it again)", y.host, y.gflops);
}

/// Runs `arlpipe run`: the library's [`Session::run`], printed.
pub fn run(g: &Global, a: RunArgs) -> Result<(), Failure> {
    if a.detach && a.executor != ExecutorKind::Slurm {
        return Err(Failure::usage(anyhow!("--detach needs --executor slurm (a local run cannot outlive this process)")));
    }
    let executor = match a.executor {
        ExecutorKind::Local => Where::Local,
        ExecutorKind::Slurm => Where::Slurm {
            binary: std::env::current_exe().map_err(|e| Failure::run(anyhow!("cannot find this binary's path: {e}")))?,
            detach: a.detach,
            poll_max: Duration::from_secs(a.poll_max.max(1)),
        },
    };
    let jobs = jobs_or_cores(a.jobs);
    let opts = RunOptions {
        jobs,
        force: a.force,
        only: a.only,
        keep_going: a.keep_going,
        lease_ttl: Duration::from_secs(a.lease_ttl.max(1)),
        verify: !a.no_verify,
        executor,
        progress_bar: true,
        lend_cores: !a.one_thread_per_stage,
        interrupt: None,
    };
    let session = session(g);
    let loaded = session.load_with(&a.file, &a.overrides).map_err(fail)?;
    let where_ = match a.executor {
        ExecutorKind::Local => format!("{jobs} jobs"),
        ExecutorKind::Slurm => "on slurm".to_string(),
    };
    // Ctrl-C stops the local run cleanly (see `interrupt.rs`); the handlers go once it returns.
    let on_ctrl_c = match a.executor {
        ExecutorKind::Local => super::interrupt::OnCtrlC::install(),
        ExecutorKind::Slurm => None,
    };
    let opts = RunOptions { interrupt: on_ctrl_c.as_ref().map(|h| h.interrupt()), ..opts };
    let summary = session.run(&loaded, &opts, &Printed { where_ }).map_err(fail)?;
    drop(on_ctrl_c);
    if summary.detached {
        println!("submitted or already queued: {} stages; follow with `arlpipe status {}`", summary.submitted, a.file.display());
        return Ok(());
    }
    for (run_id, msg) in &summary.failed {
        eprintln!("failed: {run_id}: {msg}");
    }
    println!(
        "computed {}, published by another run {}, failed {}, not run {} ({:.2} s)",
        summary.computed,
        summary.by_other,
        summary.failed.len(),
        summary.skipped,
        summary.seconds
    );
    if let Some(w) = &summary.reports {
        print_reports(w, &loaded.pipeline.name);
    }
    if let Some(e) = &summary.report_error {
        eprintln!("warning: reports not written: {e}");
    }
    summary.check().map_err(Failure::run)
}

/// Runs `arlpipe plan`.
pub fn plan(g: &Global, a: PlanArgs) -> Result<(), Failure> {
    let registry = default_registry();
    let graph = load(&a.file, &a.overrides, &registry)?;
    let store = open_read(g);
    let opts = PlanOptions { verify: false, reasons: true, force: BTreeSet::new(), lease_ttl: Duration::from_secs(30) };
    let states = classify(&graph, &store, &opts);
    let acceptable: std::collections::HashMap<usize, String> =
        accept::candidates(&graph, &store, None, false).into_iter().map(|c| (c.stage, c.from.key)).collect();
    let mut w = out();
    let io = |e: std::io::Error| Failure::run(anyhow!("cannot write the plan: {e}"));
    if a.json {
        let todo: Vec<usize> = states.iter().enumerate().filter(|(_, st)| matches!(st, StageState::ToRun(_))).map(|(i, _)| i).collect();
        let d = schedule::Durations::from_store(&graph, &store, &todo);
        let rows: Vec<serde_json::Value> = graph
            .stages
            .iter()
            .zip(&states)
            .enumerate()
            .map(|(i, (s, st))| {
                let (reasons, text): (Vec<serde_json::Value>, Vec<String>) = match st {
                    StageState::ToRun(r) => (r.iter().map(|x| serde_json::to_value(x).unwrap_or_default()).collect(), r.iter().map(|x| x.to_string()).collect()),
                    StageState::Running(info) => (vec![serde_json::to_value(info).unwrap_or_default()], vec![format!("running on {} (pid {})", info.host, info.pid)]),
                    _ => (vec![], vec![]),
                };
                let from = acceptable.get(&i).cloned();
                let mut row = serde_json::json!({"run_id": s.run_id, "key": s.key.hex(), "kind": s.kind.name(), "state": st.label(), "reasons": reasons, "why": text, "accept_from": from});
                if matches!(st, StageState::ToRun(_)) {
                    let e = d.estimate_with_basis(&graph, i);
                    row["estimate_s"] = serde_json::json!(e.seconds);
                    row["estimate_basis"] = serde_json::json!(e.basis.label());
                }
                row
            })
            .collect();
        serde_json::to_writer_pretty(&mut w, &rows).map_err(|e| Failure::run(anyhow!("{e}")))?;
        writeln!(w).map_err(io)?;
        return w.flush().map_err(io);
    }
    let mut counts = std::collections::BTreeMap::<&str, usize>::new();
    for (i, (s, st)) in graph.stages.iter().zip(&states).enumerate() {
        *counts.entry(st.label()).or_default() += 1;
        let mut why = match st {
            StageState::ToRun(r) => r.iter().map(|x| x.to_string()).collect::<Vec<_>>().join("; "),
            StageState::Running(info) => format!("on {} (pid {})", info.host, info.pid),
            _ => String::new(),
        };
        if let Some(from) = acceptable.get(&i) {
            why.push_str(&format!("; `arlpipe accept` can carry it over from {}", &from[..8]));
        }
        writeln!(w, "{:<8} {:<6} {}{}{}", st.label(), s.kind.name(), s.run_id, if why.is_empty() { "" } else { "  " }, why).map_err(io)?;
    }
    let mut summary: Vec<String> = counts.iter().map(|(k, n)| format!("{n} {k}")).collect();
    if !acceptable.is_empty() {
        summary.push(format!("{} of those to run acceptable from older code (`arlpipe accept`)", acceptable.len()));
    }
    writeln!(w, "{} stages: {}", graph.stages.len(), summary.join(", ")).map_err(io)?;
    let todo: Vec<usize> = states.iter().enumerate().filter(|(_, st)| matches!(st, StageState::ToRun(_))).map(|(i, _)| i).collect();
    if !todo.is_empty() {
        let jobs = jobs_or_cores(a.jobs);
        let d = schedule::Durations::from_store(&graph, &store, &todo);
        let e = schedule::estimate_wall(&graph, &todo, &d, jobs, !a.one_thread_per_stage);
        writeln!(w, "{}", estimate_line(&e, &d, jobs)).map_err(io)?;
        if jobs > 1 && a.one_thread_per_stage {
            writeln!(w, "threads: one per stage (--one-thread-per-stage): idle cores stay idle").map_err(io)?;
        } else if jobs > 1 {
            writeln!(
                w,
                "threads: idle cores lent to running stages (each at most {}; Amdahl's law with each class's measured sequential share, 100 % where none was measured)",
                schedule::MAX_PLAN_THREADS
            )
            .map_err(io)?;
        }
    }
    w.flush().map_err(io)
}

/// `plan`'s last line: the wall time on `jobs` idle cores, and what it rests on (measured,
/// extrapolated from other sizes, from another benchmark, never measured).
fn estimate_line(e: &schedule::WallEstimate, d: &schedule::Durations, jobs: usize) -> String {
    let mut basis = Vec::new();
    if d.is_empty() {
        basis.push("no stage has run on this cache yet: every stage counted as 1 s".to_string());
    } else {
        basis.push("each stage's work times its class's measured seconds per unit of work (docs/engine.md, \"Estimates\")".to_string());
        if !e.extrapolated.is_empty() {
            let list: Vec<String> = e
                .extrapolated
                .iter()
                .map(|(c, (lo, hi))| if (hi - lo).abs() < 0.005 * hi { format!("{c} ×{lo:.2}") } else { format!("{c} ×{lo:.2}-{hi:.2}") })
                .collect();
            basis.push(format!("extrapolated from measured stages of other sizes (work ratio): {}", list.join(", ")));
        }
        let other: Vec<&str> = e.unknown_classes.iter().filter(|c| !e.unmeasured.contains(c)).map(String::as_str).collect();
        if !other.is_empty() {
            basis.push(format!("from the same kind and method on another benchmark: {}", other.join(", ")));
        }
        if !e.unmeasured.is_empty() {
            basis.push(format!("never measured (a guess: their kind's mean): {}", e.unmeasured.join(", ")));
        }
    }
    let load = d.load();
    let at_load = if load > 1.2 {
        format!("; the measured stages ran {load:.1}× slower than their time on a CPU (other work on the cores): at that load {}", schedule::hms(e.seconds * load))
    } else {
        String::new()
    };
    format!("estimated: {} on {jobs} idle cores ({} of work{at_load}); {}", schedule::hms(e.seconds), schedule::hms(e.cpu_seconds), basis.join("; "))
}

/// Runs `arlpipe why`.
pub fn why(g: &Global, a: WhyArgs) -> Result<(), Failure> {
    let registry = default_registry();
    let graph = load(&a.file, &a.overrides, &registry)?;
    let store = open_read(g);
    let found = graph.find(&a.stage);
    if found.is_empty() {
        return Err(fail(PipelineError::NoSuchStage(format!("no stage of pipeline `{}` matches `{}`", graph.name, a.stage))));
    }
    let mut index: Option<CacheIndex> = None;
    let mut w = out();
    let io = |e: std::io::Error| Failure::run(anyhow!("cannot write: {e}"));
    // Each matching stage in turn (a glob may name several).
    for i in found {
        let s = &graph.stages[i];
        match store.verify(&s.key) {
            Ok(_) => {
                writeln!(w, "{}: cached (key {}), nothing to run", s.run_id, s.key.hex()).map_err(io)?;
                continue;
            }
            Err(detail) if store.object_dir(&s.key).exists() => {
                writeln!(w, "{}: to run: cached entry corrupt ({detail})", s.run_id).map_err(io)?;
                continue;
            }
            Err(_) => {}
        }
        let index = index.get_or_insert_with(|| CacheIndex::load(&store));
        let (closest, reasons) = index.explain(&s.slot, &s.run_id, &s.record);
        match closest {
            None => writeln!(w, "{}: to run: new (no cached {} stage at {})", s.run_id, s.kind.name(), s.slot).map_err(io)?,
            Some(m) => {
                writeln!(w, "{}: to run; closest cached: {} (key {})", s.run_id, m.run_id, &m.key[..8]).map_err(io)?;
                for r in reasons {
                    writeln!(w, "  - {r}").map_err(io)?;
                }
            }
        }
    }
    w.flush().map_err(io)
}

/// Runs `arlpipe show`: `show STAGE` over every cached stage, `show FILE STAGE` over the
/// stages of one pipeline (which tells apart configurations of other pipelines that share
/// run ids up to their tags, and shows the stage under this pipeline's run id).
pub fn show(g: &Global, a: ShowArgs) -> Result<(), Failure> {
    let store = open_read(g);
    let (file, pattern, overrides) = match a.args.as_slice() {
        [pattern] => (None, pattern.as_str(), &[][..]),
        [file, pattern, overrides @ ..] => (Some(PathBuf::from(file)), pattern.as_str(), overrides),
        _ => return Err(Failure::usage(anyhow!("usage: arlpipe show [FILE] STAGE [PATH=VALUE…]"))),
    };
    // (run id to print, manifest) of every cached stage the pattern names
    let found: Vec<(String, arlpipe::pipeline::Manifest)> = match &file {
        None => store.manifests().into_iter().filter(|m| matches_stage(pattern, &m.key, &m.run_id)).map(|m| (m.run_id.clone(), m)).collect(),
        Some(file) => {
            let graph = load(file, overrides, &default_registry())?;
            let stages = graph.find(pattern);
            if stages.is_empty() {
                return Err(fail(PipelineError::NoSuchStage(format!("no stage of pipeline `{}` matches `{pattern}`", graph.name))));
            }
            let cached: Vec<(String, arlpipe::pipeline::Manifest)> = stages
                .iter()
                .filter_map(|&i| store.manifest(&graph.stages[i].key).ok().flatten().map(|m| (graph.stages[i].run_id.clone(), m)))
                .collect();
            if cached.is_empty() {
                let first = &graph.stages[stages[0]].run_id;
                return Err(fail(PipelineError::NoSuchStage(format!(
                    "`{pattern}` names {} stage(s) of pipeline `{}` ({first}, …), none cached: `arlpipe why {} '{pattern}'` says why",
                    stages.len(),
                    graph.name,
                    file.display()
                ))));
            }
            cached
        }
    };
    if found.is_empty() {
        return Err(fail(PipelineError::NoSuchStage(format!("no cached stage matches `{pattern}`"))));
    }
    if found.len() > 1 && (file.is_none() || a.json) {
        let some: Vec<&str> = found.iter().take(5).map(|(id, _)| id.as_str()).collect();
        let hint = if file.is_none() { ", or name a pipeline file first (`arlpipe show FILE STAGE`) to show its stages" } else { "" };
        return Err(fail(PipelineError::NoSuchStage(format!(
            "`{pattern}` matches {} cached stages ({}, …): name one{hint}",
            found.len(),
            some.join(", ")
        ))));
    }
    for (n, (run_id, m)) in found.iter().enumerate() {
        if a.json {
            println!("{}", serde_json::to_string_pretty(m).unwrap_or_default());
        } else {
            if n > 0 {
                println!();
            }
            show_one(&store, run_id, m)?;
        }
    }
    Ok(())
}

/// Prints one cached stage under `run_id` (its manifest holds the run id it was computed
/// under, which another pipeline may name otherwise: `computed as` then says so).
fn show_one(store: &Store, run_id: &str, m: &arlpipe::pipeline::Manifest) -> Result<(), Failure> {
    let key = arlpipe::pipeline::StageKey::from_hex(&m.key).ok_or_else(|| Failure::run(anyhow!("bad key in manifest")))?;
    println!("run id   {run_id}");
    if m.run_id != run_id {
        println!("first as {} (the pipeline that computed it names it so)", m.run_id);
    }
    println!("key      {}", m.key);
    println!("kind     {}", m.record.kind);
    println!("dir      {}", store.object_dir(&key).display());
    let cpu = m.timing.cpu_seconds.map(|c| format!(" ({c:.3} s on a CPU)")).unwrap_or_default();
    println!("computed {:.3} s{cpu} on {} (pid {}), arlpipe {}", m.timing.seconds, m.host, m.pid, m.version);
    if let (Some(flops), Some(cpu)) = (m.timing.flops, m.timing.cpu_seconds) {
        let rate = flops as f64 / cpu.max(1e-9) / 1e9;
        let yardstick = arlpipe::pipeline::calibrate::load(store.root(), &m.host);
        let share = yardstick
            .as_ref()
            .map(|y| format!(" = {:.0} % of {}'s yardstick ({:.1} GFLOP/s)", 100.0 * rate / y.gflops, m.host, y.gflops))
            .unwrap_or_else(|| format!(" (no yardstick for {}: `arlpipe calibrate` there measures it)", m.host));
        println!("work     {:.1} GFLOP of products, {rate:.1} GFLOP/s on a CPU{share}", flops as f64 / 1e9);
        if let Some(bytes) = m.timing.memory_bytes() {
            let roof = match yardstick.as_ref().and_then(|y| Some((y.roofline_seconds(flops, &bytes)?, y.memory_seconds(&bytes)?))) {
                Some((r, mem)) => format!(
                    "; roofline {r:.3} s (FLOPs at the yardstick + {mem:.3} s for the bytes at the bandwidth of their working set{}) = {:.0} % of its time on a CPU",
                    if bytes.by_working_set.is_some() { "" } else { ": not recorded, all at DRAM's" },
                    100.0 * r / cpu.max(1e-9)
                ),
                None => format!(" (no bandwidth for {}: `arlpipe calibrate` there measures it)", m.host),
            };
            let levels = bytes
                .by_working_set
                .map(|l| {
                    let mb = |b: usize| b as f64 / (1 << 20) as f64;
                    let w = arlpipe::compute::WORKING_SETS;
                    format!(
                        " ({:.2} in working sets ≤ {:.2} MiB, {:.2} ≤ {:.0} MiB, {:.2} larger)",
                        l[0] as f64 / 1e9,
                        mb(w[0]),
                        l[1] as f64 / 1e9,
                        mb(w[1]),
                        l[2] as f64 / 1e9
                    )
                })
                .unwrap_or_default();
            println!("memory   {:.2} GB moved by memory-bound passes{levels}{roof}", bytes.total as f64 / 1e9);
        }
        if let (Some(split), Some(seq)) = (m.timing.split, m.timing.sequential_share()) {
            let threads = if split.seconds > 0.0 { split.thread_seconds / split.seconds } else { 1.0 };
            println!(
                "threads  {:.3} s in passes split over threads ({threads:.2} threads on average); sequential share {:.0} %",
                split.seconds,
                100.0 * seq
            );
        }
    }
    println!("digests  {}", match store.verify(&key) { Ok(_) => "ok".to_string(), Err(e) => format!("CORRUPT: {e}") });
    println!("params   {}", arlpipe::pipeline::show_value(&serde_json::Value::Object(arlpipe::protocol::to_json(&m.record.params))));
    for i in &m.record.inputs {
        println!("input    {} {}", i.kind, i.key);
    }
    if let Some(stream) = &m.stream {
        println!("stream   {stream}");
    }
    if let Some(acc) = &m.accepted {
        println!("accepted from {} (verified by re-running {} stage(s): {})", acc.from, acc.verified.len(), acc.verified.join(", "));
    }
    for (c, f) in &m.record.code {
        println!("code     {c} {}", &f[..f.len().min(16)]);
    }
    // Every crate the stage's code links (a paper stage: ~360), a few to a line.
    let crates: Vec<String> = m.record.crates.iter().map(|(c, v)| format!("{c} {v}")).collect();
    for (i, line) in crates.chunks(6).enumerate() {
        println!("{}{}", if i == 0 { "crates   " } else { "         " }, line.join(", "));
    }
    for o in &m.outputs {
        println!("output   {} ({} bytes, blake3 {})", o.path, o.bytes, &o.blake3[..16]);
    }
    Ok(())
}

/// Runs `arlpipe gc`.
pub fn gc(g: &Global, a: GcArgs) -> Result<(), Failure> {
    let store = open(g)?;
    let registry = default_registry();
    if a.files.is_empty() && store.pinned().is_empty() {
        return Err(Failure::usage(anyhow!("name the pipelines whose stages to keep (or pin keys in {}/pins/)", g.cache.display())));
    }
    let mut keep = BTreeSet::new();
    for f in &a.files {
        keep.extend(load(f, &[], &registry)?.stages.iter().map(|s| s.key));
    }
    // The project's other pipeline files: what of theirs would go is named, and kept unless
    // the user says --yes.
    let named: BTreeSet<PathBuf> = a.files.iter().filter_map(|f| f.canonicalize().ok()).collect();
    let mut others = Vec::new();
    let mut files: Vec<PathBuf> = std::fs::read_dir("pipelines").into_iter().flatten().flatten().map(|e| e.path()).collect();
    files.sort();
    for f in files.into_iter().filter(|f| f.extension().is_some_and(|e| e == "yaml")) {
        if f.canonicalize().is_ok_and(|c| named.contains(&c)) {
            continue;
        }
        if let Ok(graph) = load(&f, &[], &registry) {
            others.push((f.display().to_string(), graph.stages.iter().map(|s| s.key).collect()));
        }
    }
    let plan = plan_gc(&store, &keep, &others);
    let mut w = out();
    let io = |e: std::io::Error| Failure::run(anyhow!("cannot write: {e}"));
    if a.dry_run {
        for e in &plan.remove {
            writeln!(w, "would remove {}", e.run_id).map_err(io)?;
        }
    }
    for (file, n) in &plan.of_others {
        writeln!(w, "{} {n} entries of {file}", if a.dry_run || a.yes { "would remove" } else { "keeps" }).map_err(io)?;
    }
    let files: Vec<&str> = plan.of_others.keys().map(String::as_str).collect();
    let refusal = format!(
        "gc would remove entries that {} still reach{}: name {} to keep them, or pass --yes to remove them",
        files.join(", "),
        if files.len() == 1 { "es" } else { "" },
        if files.len() == 1 { "it" } else { "them" }
    );
    if a.dry_run && !a.yes && !files.is_empty() {
        writeln!(w, "without --dry-run, gc would refuse and remove nothing: {refusal}").map_err(io)?;
    }
    if !a.dry_run && !a.yes && !files.is_empty() {
        return Err(Failure::usage(anyhow!("{refusal}; nothing was removed")));
    }
    if !a.dry_run {
        apply_gc(&store, &plan).map_err(fail)?;
    }
    let verb = if a.dry_run { "would remove" } else { "removed" };
    writeln!(w, "{verb} {} entries ({} bytes); kept {} keys", plan.remove.len(), plan.bytes(), plan.kept).map_err(io)?;
    w.flush().map_err(io)
}

/// Runs `arlpipe worker`: computes one stage whose inputs are cached (what a cluster job runs).
pub fn worker(g: &Global, a: WorkerArgs) -> Result<(), Failure> {
    let registry = default_registry();
    let graph = if a.root.is_some() || a.python.is_some() {
        let mut pipeline = arlpipe::pipeline::Pipeline::load(&a.file).map_err(fail)?;
        if let Some(root) = &a.root {
            pipeline.root = root.clone();
        }
        if let Some(python) = &a.python {
            pipeline.python = Some((python.clone(), Default::default()));
        }
        arlpipe::pipeline::Loaded::from_pipeline(pipeline, &registry, &arlpipe::pipeline::Fingerprints::from_env()).map_err(fail)?.graph
    } else {
        load(&a.file, &[], &registry)?
    };
    // A worker must find the cache its run planned against; creating an empty one here (on a
    // node that does not share the file system) would compute into a directory nobody reads.
    if !g.cache.join("objects").is_dir() {
        return Err(Failure::usage(anyhow!(
            "the cache {} has no objects/ directory on {}: a worker computes into an existing cache, which on a cluster must be on a file system shared with the submitting host",
            g.cache.display(),
            arlpipe::host::host_name()
        )));
    }
    let store = open(g)?;
    let i = one_stage(&graph, &a.stage).map_err(|e| {
        if a.stage.len() == 64 && a.stage.chars().all(|c| c.is_ascii_hexdigit()) {
            Failure::usage(anyhow!(
                "no stage of pipeline `{}` has key {}: this binary or the pipeline file differs from the ones that submitted it (use the same arlpipe build on a shared file system)",
                graph.name,
                a.stage
            ))
        } else {
            e
        }
    })?;
    let s = &graph.stages[i];
    for &j in &s.inputs {
        if store.verify(&graph.stages[j].key).is_err() {
            return Err(fail(PipelineError::InputMissing { run_id: s.run_id.clone(), input: graph.stages[j].run_id.clone() }));
        }
    }
    let ttl = Duration::from_secs(a.lease_ttl.max(1));
    let todo = [i];
    let force = BTreeSet::new();
    if let Some(y) = calibrate_if_missing(&store) {
        print_yardstick(&y);
    }
    let job = Job { graph: &graph, store: &store, registry: &registry, todo: &todo, force: &force, lease_ttl: ttl };
    let cores = arlpipe::compute::Cores::new(a.threads as usize);
    let claim = arlpipe::compute::StageThreads::start(&cores, a.threads as usize);
    claim.run(|| loop {
        if store.verify(&s.key).is_ok() {
            println!("{}: cached", s.run_id);
            return Ok(());
        }
        match compute_leased(&job, i).map_err(fail)? {
            Leased::Held => std::thread::sleep(Duration::from_millis(200)),
            Leased::ByOther => {
                println!("{}: cached", s.run_id);
                return Ok(());
            }
            Leased::Computed(seconds) => {
                println!("{}: computed in {seconds:.3} s", s.run_id);
                return Ok(());
            }
        }
    })
}

/// Runs `arlpipe status`: per stage kind, how many stages are cached, queued, running, failed
/// or missing, from the store and (when the pipeline was submitted to Slurm) one queue query.
pub fn status(g: &Global, a: StatusArgs) -> Result<(), Failure> {
    use arlpipe::pipeline::exec::slurm::{Cluster, queue_view, slurm_dir};
    let Some(file) = &a.file else { return super::cache_status::status_all(g) };
    let registry = default_registry();
    let graph = load(file, &a.overrides, &registry)?;
    if !g.cache.join("objects").is_dir() {
        eprintln!("warning: there is no cache at {}: nothing of the pipeline is computed there (is --cache right?)", g.cache.display());
    }
    let store = open_read(g);
    let opts = PlanOptions { verify: false, reasons: false, force: BTreeSet::new(), lease_ttl: Duration::from_secs(30) };
    let states = classify(&graph, &store, &opts);
    let submitted = slurm_dir(&store, &graph.name).join("jobs.jsonl").is_file();
    let view = if submitted {
        match Cluster::discover().map_err(PipelineError::from).and_then(|c| queue_view(&store, &graph.name, &c)) {
            Ok(v) => Some(v),
            Err(e) => {
                eprintln!("warning: the pipeline was submitted to Slurm, but the queue cannot be asked: {e}");
                None
            }
        }
    } else {
        None
    };
    let st = arlpipe::pipeline::status(&graph, &store, &states, view.as_ref());
    let mut w = out();
    let io = |e: std::io::Error| Failure::run(anyhow!("cannot write: {e}"));
    writeln!(w, "pipeline {} ({} stages)", graph.name, graph.stages.len()).map_err(io)?;
    writeln!(w, "{:<8} {:>8} {:>8} {:>8} {:>8} {:>8}", "kind", "cached", "queued", "running", "failed", "missing").map_err(io)?;
    for (k, r) in &st.by_kind {
        writeln!(w, "{k:<8} {:>8} {:>8} {:>8} {:>8} {:>8}", r.cached, r.queued, r.running, r.failed, r.missing).map_err(io)?;
    }
    for f in &st.failures {
        writeln!(w, "failed: {f}").map_err(io)?;
    }
    w.flush().map_err(io)
}

/// Runs `arlpipe accept`.
pub fn accept(g: &Global, a: AcceptArgs) -> Result<(), Failure> {
    let registry = default_registry();
    let graph = load(&a.file, &[], &registry)?;
    let store = open(g)?;
    store.clean_stale_temps();
    let only = match &a.pattern {
        Some(p) => Some(compute_stages_matching(&graph, std::slice::from_ref(p), "PATTERN")?),
        None => None,
    };
    let cands = accept::candidates(&graph, &store, only.as_ref(), true);
    if cands.is_empty() {
        println!("accept: no stage of {} is missing with an entry of older code that means the same; nothing to do", graph.name);
        return Ok(());
    }
    let jobs = jobs_or_cores(a.jobs);
    let sampled = accept::sample(&graph, &store, &cands, a.sample).map_err(|e| Failure::run(anyhow!(e)))?;
    println!(
        "accept: {} stages of {} have an entry of older code with the same meaning; re-running {} to verify ({jobs} jobs)",
        cands.len(),
        graph.name,
        sampled.len()
    );
    let on_verified = |i: usize, seconds: f64| println!("verified {} ({seconds:.2} s): every output identical", graph.stages[i].run_id);
    match accept::accept(&graph, &store, &registry, &cands, &sampled, jobs, &on_verified) {
        Ok(r) => {
            println!("accepted {} stages (verified {} by re-running them; `arlpipe show KEY` says from where)", r.accepted, r.verified.len());
            Ok(())
        }
        Err(e @ (AcceptError::Differs { .. } | AcceptError::Unverifiable { .. })) => Err(Failure::run(anyhow!("refused: {e}"))),
        Err(AcceptError::Pipeline(e)) => Err(fail(e)),
    }
}
