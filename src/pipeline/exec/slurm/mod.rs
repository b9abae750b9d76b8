//! The Slurm executor: runs the stages of a plan as `sbatch` job arrays on a cluster whose
//! nodes share the cache's file system.
//!
//! - **Waves.** The stages to run are levelled by their longest chain of unfinished inputs;
//!   each (level, stage kind) becomes one job array (split at the cluster's `MaxArraySize`,
//!   throttled with `%` when the pipeline says `slurm.throttle`), so resources follow the kind.
//!   An array waits with `--dependency=afterok:` for the arrays holding its stages' inputs,
//!   so the whole DAG is submitted at once and no front end has to stay attached.
//! - **Tasks.** Array task i runs `arlpipe --cache DIR worker SNAPSHOT --stage KEY` for the
//!   i-th key of the array's key file: the worker takes the stage's lease, computes it and
//!   publishes it atomically into the shared cache, as the local executor would. SNAPSHOT is
//!   a copy of the pipeline file taken at submission, so editing the file while jobs queue
//!   does not change what they compute.
//! - **Polling.** One `squeue` (or, where the cluster keeps accounting, `sacct`) call per
//!   round asks for every job of the pipeline by its job name, `arlpipe-<pipeline>`; the
//!   interval grows from 1 s to `poll_max` while nothing changes. The store, not the exit
//!   status, says whether a stage is done: a task counts as computed only when its entry
//!   verifies.
//! - **Failures.** A failed, timed-out, cancelled or out-of-memory task is reported with its
//!   state, reason and log path and resubmitted up to `slurm.retries` times. The arrays that
//!   waited for it can never start (`afterok`); they are cancelled and their stages
//!   resubmitted against the retry, without counting as an attempt of theirs.
//! - **Detach.** `--detach` submits and returns. The ledger (`ledger.rs`) remembers what each
//!   array computes, so `arlpipe status` and a later `arlpipe run` see what is queued.

mod commands;
mod ledger;

pub use commands::{Cluster, SlurmError, TaskState, expand_job_id, parse_states};
pub use ledger::{ArrayRecord, Ledger};

use super::{Executor, Job, Outcome, RunReport};
use crate::pipeline::graph::Graph;
use crate::pipeline::spec::SlurmSpec;
use crate::host::now_ms;
use crate::pipeline::store::Store;
use crate::pipeline::PipelineError;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Runs stages as Slurm job arrays.
#[derive(Debug, Clone)]
pub struct SlurmExecutor {
    /// The pipeline's `slurm:` section.
    pub spec: SlurmSpec,
    /// The pipeline's text as the plan parsed it, command-line overrides applied (written
    /// out at each submission, for the tasks to read).
    pub pipeline_text: String,
    /// The `arlpipe` binary the tasks run (must be reachable from the compute nodes).
    pub binary: PathBuf,
    /// Submit and return without waiting.
    pub detach: bool,
    /// Longest pause between two queue queries.
    pub poll_max: Duration,
    /// Print submissions, state changes and failures on stderr.
    pub verbose: bool,
}

/// The job name of every array of pipeline `name`: what the one queue query per round asks for.
pub fn job_name(pipeline: &str) -> String {
    let clean: String = pipeline.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    format!("arlpipe-{clean}")
}

/// `CACHE/slurm/<pipeline>`: the ledger, pipeline snapshots, key files, scripts and logs.
pub fn slurm_dir(store: &Store, pipeline: &str) -> PathBuf {
    store.root().join("slurm").join(job_name(pipeline))
}

/// Where one stage stands on the cluster, as the ledger and one queue query say.
#[derive(Debug, Clone, PartialEq)]
pub struct QueuedTask {
    /// The array job id.
    pub job_id: String,
    /// The task index within the array.
    pub task: u32,
    /// Its log file.
    pub log: PathBuf,
    /// Which attempt it is.
    pub attempt: u32,
    /// What Slurm says (None: Slurm no longer knows the job).
    pub state: Option<TaskState>,
}

/// The latest submission of every stage key in the ledger, with its state from one query.
pub fn queue_view(store: &Store, pipeline: &str, cluster: &Cluster) -> Result<HashMap<String, QueuedTask>, PipelineError> {
    let records = Ledger::new(&slurm_dir(store, pipeline)).read();
    let states = if records.is_empty() { BTreeMap::new() } else { cluster.states(&job_name(pipeline))? };
    Ok(view_of(&records, &states))
}

/// The latest task of every stage key in `records`, with its state in `states`.
fn view_of(records: &[ArrayRecord], states: &BTreeMap<commands::TaskId, TaskState>) -> HashMap<String, QueuedTask> {
    let mut out = HashMap::new();
    for r in records {
        for (t, key) in r.keys.iter().enumerate() {
            let t = t as u32;
            let state = states.get(&(r.job_id.clone(), t)).cloned();
            out.insert(
                key.clone(),
                QueuedTask { job_id: r.job_id.clone(), task: t, log: r.log_of(t), attempt: r.attempts.get(t as usize).copied().unwrap_or(1), state },
            );
        }
    }
    out
}

/// Where a stage of the run is.
#[derive(Debug, Clone)]
enum Track {
    /// Must be (re)submitted.
    Submit,
    /// In array `job_id` as task `task`.
    Queued { job_id: String, task: u32, log: PathBuf, since: Instant },
    /// Finished, one way or another.
    Done(Outcome),
}

/// A run's bookkeeping: one entry per stage of `Job::todo`.
struct Run<'a> {
    job: &'a Job<'a>,
    exec: &'a SlurmExecutor,
    cluster: Cluster,
    dir: PathBuf,
    cache: PathBuf,
    ledger: Ledger,
    tracks: Vec<Track>,
    attempts: Vec<u32>,
    /// Graph index → position in `todo`.
    pos: HashMap<usize, usize>,
    /// Array job id → the arrays it waits for.
    after: HashMap<String, Vec<String>>,
    /// Arrays that can never start (an array they wait for had a failed task).
    doomed: BTreeSet<String>,
    submissions: usize,
}

/// How long a submitted task may be unknown to Slurm before it counts as lost (the
/// controller may answer a query before it lists a job it just accepted).
const UNKNOWN_GRACE: Duration = Duration::from_secs(120);

fn log_tail(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    lines[lines.len().saturating_sub(2)..].join(" | ")
}

impl<'a> Run<'a> {
    fn say(&self, msg: impl AsRef<str>) {
        if self.exec.verbose {
            eprintln!("slurm: {}", msg.as_ref());
        }
    }

    fn run_id(&self, p: usize) -> &str {
        &self.job.graph.stages[self.job.todo[p]].run_id
    }

    /// Submits every stage marked `Submit`, one array per (level, kind) chunk.
    fn submit_pending(&mut self) -> Result<(), PipelineError> {
        let graph = self.job.graph;
        let todo = self.job.todo;
        let to_submit: Vec<usize> = (0..todo.len()).filter(|&p| matches!(self.tracks[p], Track::Submit)).collect();
        if to_submit.is_empty() {
            return Ok(());
        }
        self.submissions += 1;
        let sub = format!("{}-{}-{}", now_ms(), std::process::id(), self.submissions);
        let sub_dir = self.dir.join(&sub);
        let io = |what: &'static str, path: &Path, e: std::io::Error| PipelineError::io(what, path, e);
        std::fs::create_dir_all(sub_dir.join("logs")).map_err(|e| io("create", &sub_dir, e))?;
        let snapshot = sub_dir.join("pipeline.yaml");
        std::fs::write(&snapshot, &self.exec.pipeline_text).map_err(|e| io("write the pipeline to", &snapshot, e))?;

        // Levels: 0 for a stage whose inputs are all cached or queued elsewhere.
        let submitting: BTreeSet<usize> = to_submit.iter().map(|&p| todo[p]).collect();
        let mut level: HashMap<usize, usize> = HashMap::new();
        for &p in &to_submit {
            let i = todo[p];
            let l = graph.stages[i].inputs.iter().filter(|j| submitting.contains(j)).map(|j| level[j] + 1).max().unwrap_or(0);
            level.insert(i, l);
        }
        let items: Vec<(usize, &'static str, usize)> =
            to_submit.iter().map(|&p| (level[&todo[p]], graph.stages[todo[p]].kind.name(), p)).collect();
        let mut placed: HashMap<usize, String> = HashMap::new(); // graph index → array job id
        let mut new_jobs = Vec::new();
        for (tag, kind, part) in arrays(&items, self.cluster.max_array_size) {
            let part = &part[..];
            let mut after = BTreeSet::new();
            for &p in part {
                for &j in &graph.stages[todo[p]].inputs {
                    if let Some(id) = placed.get(&j) {
                        after.insert(id.clone());
                    } else if let Some(&q) = self.pos.get(&j)
                        && let Track::Queued { job_id, .. } = &self.tracks[q]
                    {
                        after.insert(job_id.clone());
                    }
                }
            }
            let keys: Vec<String> = part.iter().map(|&p| graph.stages[todo[p]].key.hex()).collect();
            let keys_file = sub_dir.join(format!("{tag}.keys"));
            std::fs::write(&keys_file, keys.join("\n") + "\n").map_err(|e| io("write", &keys_file, e))?;
            let script = sub_dir.join(format!("{tag}.sh"));
            std::fs::write(&script, self.script(&keys_file, &snapshot)).map_err(|e| io("write", &script, e))?;
            let log = sub_dir.join("logs").join(format!("{tag}_%a.log"));
            let after: Vec<String> = after.into_iter().collect();
            let options = self.sbatch_options(kind, part.len(), &log, &after);
            let job_id = commands::sbatch(&options, &script)?;
            for &p in part {
                placed.insert(todo[p], job_id.clone());
            }
            let record = ArrayRecord {
                job_id: job_id.clone(),
                tag: tag.clone(),
                kind: kind.to_string(),
                keys,
                run_ids: part.iter().map(|&p| self.run_id(p).to_string()).collect(),
                attempts: part.iter().map(|&p| self.attempts[p] + 1).collect(),
                log: log.display().to_string(),
                after: after.clone(),
                submitted_unix_ms: now_ms(),
            };
            self.ledger.append(&record).map_err(|e| io("append to", &self.dir.join("jobs.jsonl"), e))?;
            for (t, &p) in part.iter().enumerate() {
                self.tracks[p] = Track::Queued { job_id: job_id.clone(), task: t as u32, log: record.log_of(t as u32), since: Instant::now() };
            }
            self.after.insert(job_id.clone(), after);
            new_jobs.push(format!("{job_id} ({tag}, {} tasks)", part.len()));
        }
        self.say(format!("submitted {} stages as {} arrays: {}", to_submit.len(), new_jobs.len(), new_jobs.join(", ")));
        Ok(())
    }

    /// The batch script of one array. It checks what a compute node must see (the cache and
    /// the binary) before running the worker, so a node without the shared file system fails
    /// with a message that says so instead of computing into a local directory.
    fn script(&self, keys_file: &Path, snapshot: &Path) -> String {
        let q = |p: &Path| shell_quote(&p.display().to_string());
        format!(
            "#!/bin/bash\n\
             # Written by arlpipe: task i of this array computes the stage whose key is line i+1 of the key file.\n\
             set -u\n\
             cache={cache}\n\
             if [ ! -r \"$cache/objects\" ] || [ ! -w \"$cache/objects\" ]; then\n  \
               echo \"arlpipe: the cache $cache is not readable and writable on $(hostname): it must be on a file system shared by the submitting host and every compute node\" >&2\n  \
               exit 3\n\
             fi\n\
             if [ ! -x {bin} ]; then\n  \
               echo \"arlpipe: the binary {bin_msg} is not on $(hostname): put it on a shared file system\" >&2\n  \
               exit 3\n\
             fi\n\
             key=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" {keys})\n\
             exec {bin} --cache \"$cache\" worker {snap} --stage \"$key\" --threads \"${{SLURM_CPUS_PER_TASK:-1}}\"{python}\n",
            cache = q(&self.cache),
            bin = q(&self.exec.binary),
            bin_msg = self.exec.binary.display(),
            keys = q(keys_file),
            snap = q(snapshot),
            // the copy of the pipeline lies in the cache: a Python method's entry is found
            // against the original's folder, with the interpreter the plan probed
            python = match &self.job.graph.python {
                Some(rt) => format!(" --root {} --python {}", q(&rt.root), q(&rt.interpreter)),
                None => String::new(),
            },
        )
    }

    fn sbatch_options(&self, kind: &str, n: usize, log: &Path, after: &[String]) -> Vec<String> {
        let r = self.exec.spec.resources(kind);
        let mut o = vec![
            format!("--job-name={}", job_name(&self.job.graph.name)),
            format!("--array={}", commands::array_arg(n, self.exec.spec.throttle)),
            format!("--output={}", log.display()),
            format!("--cpus-per-task={}", r.cpus.unwrap_or(1)),
            "--kill-on-invalid-dep=yes".to_string(),
        ];
        if let Some(p) = &r.partition {
            o.push(format!("--partition={p}"));
        }
        if let Some(t) = &r.time {
            o.push(format!("--time={t}"));
        }
        if let Some(m) = &r.mem {
            o.push(format!("--mem={m}"));
        }
        if !after.is_empty() {
            o.push(format!("--dependency=afterok:{}", after.join(":")));
        }
        o.extend(r.extra.iter().cloned());
        o
    }

    /// Marks the stages that depend (transitively) on position `p` as not run.
    fn skip_dependents(&mut self, p: usize) {
        let dependents = self.job.graph.dependents();
        let mut stack = vec![self.job.todo[p]];
        while let Some(i) = stack.pop() {
            for &d in &dependents[i] {
                if let Some(&q) = self.pos.get(&d)
                    && !matches!(self.tracks[q], Track::Done(_))
                {
                    self.tracks[q] = Track::Done(Outcome::Skipped);
                    stack.push(d);
                }
            }
        }
    }

    /// One poll round; returns whether anything changed.
    fn poll(&mut self) -> Result<bool, PipelineError> {
        let states = self.cluster.states(&job_name(&self.job.graph.name))?;
        // First what each queued stage's task says; then the arrays that failed tasks doom;
        // only then are failures charged, so a task Slurm cancelled because an input's task
        // failed is resubmitted, not counted as a failure of its own.
        enum Seen {
            Computed(f64),
            Failed(String),
            Resubmit,
        }
        let mut seen = Vec::new();
        for p in 0..self.tracks.len() {
            let Track::Queued { job_id, task, since, .. } = &self.tracks[p] else { continue };
            let key = &self.job.graph.stages[self.job.todo[p]].key;
            let what = match states.get(&(job_id.clone(), *task)) {
                Some(TaskState::Pending | TaskState::Running) => continue,
                Some(TaskState::Completed) => match self.job.store.verify(key) {
                    Ok(m) => Seen::Computed(m.timing.seconds),
                    Err(e) => Seen::Failed(format!(
                        "finished but its result is not in the cache {} ({e}): is the cache on a file system shared with the compute nodes?",
                        self.cache.display()
                    )),
                },
                Some(TaskState::Ended { reason, .. }) if self.doomed.contains(job_id) || reason.starts_with("Dependency") => Seen::Resubmit,
                Some(TaskState::Ended { state, reason }) => {
                    let reason = if reason.is_empty() || reason == "None" { String::new() } else { format!(" ({reason})") };
                    Seen::Failed(format!("{state}{reason}"))
                }
                None if since.elapsed() < UNKNOWN_GRACE => continue,
                None => match self.job.store.verify(key) {
                    Ok(m) => Seen::Computed(m.timing.seconds),
                    Err(_) => Seen::Failed("left the queue without publishing its stage".to_string()),
                },
            };
            seen.push((p, what));
        }
        let failed_arrays: BTreeSet<String> = seen
            .iter()
            .filter(|(_, w)| matches!(w, Seen::Failed(_)))
            .filter_map(|(p, _)| match &self.tracks[*p] {
                Track::Queued { job_id, .. } => Some(job_id.clone()),
                _ => None,
            })
            .collect();
        self.doom(&failed_arrays)?;
        let changed = !seen.is_empty();
        let mut failures = Vec::new();
        for (p, what) in seen {
            match what {
                Seen::Computed(secs) => self.tracks[p] = Track::Done(Outcome::Computed(secs)),
                Seen::Resubmit => self.tracks[p] = Track::Submit,
                Seen::Failed(f) => failures.push((p, f)),
            }
        }
        // Charged last: giving up on a stage skips its dependents, whatever state they had.
        for (p, failure) in failures {
            let Track::Queued { job_id, task, log, .. } = self.tracks[p].clone() else { continue };
            self.attempts[p] += 1;
            let tail = log_tail(&log);
            let tail = if tail.is_empty() { String::new() } else { format!("; it printed: {tail}") };
            let msg = format!("job {job_id}_{task} {failure}; log {}{tail}", log.display());
            if self.attempts[p] <= self.exec.spec.retries {
                self.say(format!("{}: {msg}; retrying (attempt {} of {})", self.run_id(p), self.attempts[p] + 1, self.exec.spec.retries + 1));
                self.tracks[p] = Track::Submit;
            } else {
                self.say(format!("{}: {msg}; giving up after {} attempts", self.run_id(p), self.attempts[p]));
                self.tracks[p] = Track::Done(Outcome::Failed(format!("{msg} (after {} attempts)", self.attempts[p])));
                self.skip_dependents(p);
            }
        }
        Ok(changed)
    }

    /// Arrays waiting (transitively) for one of `failed` can never start: cancel them and
    /// resubmit their stages.
    fn doom(&mut self, failed: &BTreeSet<String>) -> Result<(), PipelineError> {
        let mut frontier: Vec<String> = failed.iter().cloned().collect();
        let mut newly = BTreeSet::new();
        while let Some(f) = frontier.pop() {
            for (job, after) in &self.after {
                if after.contains(&f) && !self.doomed.contains(job) && newly.insert(job.clone()) {
                    frontier.push(job.clone());
                }
            }
        }
        if newly.is_empty() {
            return Ok(());
        }
        // Slurm cancels them itself (`--kill-on-invalid-dep`); cancelling here too covers
        // clusters that configure it otherwise. Their stages are resubmitted at once, so
        // the new arrays wait for the retries, not for a cancelled job.
        let ids: Vec<String> = newly.iter().cloned().collect();
        commands::scancel(&ids)?;
        for t in &mut self.tracks {
            if let Track::Queued { job_id, .. } = t
                && newly.contains(job_id)
            {
                *t = Track::Submit;
            }
        }
        self.doomed.extend(newly);
        Ok(())
    }

    fn summary(&self) -> String {
        let (mut done, mut queued, mut failed) = (0, 0, 0);
        for t in &self.tracks {
            match t {
                Track::Done(Outcome::Failed(_)) => failed += 1,
                Track::Done(_) => done += 1,
                Track::Queued { .. } => queued += 1,
                Track::Submit => {}
            }
        }
        format!("done {done}/{} · queued or running {queued} · failed {failed}", self.tracks.len())
    }
}

/// Groups (level, kind, item) into job arrays: one per (level, kind), in level order, each
/// split into chunks of at most `max_array_size - 1` tasks (Slurm's task ids run from 0 to
/// `MaxArraySize - 1`). Returns (tag, kind, items) per array.
fn arrays(items: &[(usize, &'static str, usize)], max_array_size: u32) -> Vec<(String, &'static str, Vec<usize>)> {
    let mut groups: BTreeMap<(usize, &'static str), Vec<usize>> = BTreeMap::new();
    for &(level, kind, item) in items {
        groups.entry((level, kind)).or_default().push(item);
    }
    let chunk = (max_array_size.max(2) - 1) as usize;
    let mut out = Vec::new();
    for ((level, kind), members) in groups {
        for (c, part) in members.chunks(chunk).enumerate() {
            out.push((format!("w{level}-{kind}-{c}"), kind, part.to_vec()));
        }
    }
    out
}

fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

impl SlurmExecutor {
    /// Checks the cluster against the pipeline: Slurm's commands are installed, every
    /// partition the pipeline names exists. Returns what the run needs to know of it.
    pub fn check(&self, graph: &Graph) -> Result<Cluster, PipelineError> {
        let cluster = Cluster::discover()?;
        let kinds: BTreeSet<&str> = graph.stages.iter().map(|s| s.kind.name()).collect();
        for kind in kinds {
            if let Some(p) = self.spec.resources(kind).partition {
                cluster.check_partition(&p)?;
            }
        }
        Ok(cluster)
    }
}

impl Executor for SlurmExecutor {
    fn execute(&self, job: &Job<'_>) -> Result<RunReport, PipelineError> {
        let clock = Instant::now();
        let cluster = self.check(job.graph)?;
        // Absolute paths: the batch scripts run on other hosts, in other directories.
        let cache = std::fs::canonicalize(job.store.root()).map_err(|e| PipelineError::io("resolve", job.store.root(), e))?;
        let dir = cache.join("slurm").join(job_name(&job.graph.name));
        let pos: HashMap<usize, usize> = job.todo.iter().enumerate().map(|(p, &i)| (i, p)).collect();
        let mut run = Run {
            job,
            exec: self,
            cluster,
            ledger: Ledger::new(&dir),
            dir,
            cache,
            tracks: vec![Track::Submit; job.todo.len()],
            attempts: vec![0; job.todo.len()],
            pos,
            after: HashMap::new(),
            doomed: BTreeSet::new(),
            submissions: 0,
        };
        // Adopt what an earlier run (detached, or killed) left queued or running: one read of
        // the ledger, one queue query.
        let records = run.ledger.read();
        let states = if records.is_empty() { BTreeMap::new() } else { run.cluster.states(&job_name(&job.graph.name))? };
        let view = view_of(&records, &states);
        let mut adopted = 0;
        for (p, &i) in job.todo.iter().enumerate() {
            if let Some(q) = view.get(&job.graph.stages[i].key.hex())
                && q.state.as_ref().is_some_and(TaskState::is_active)
            {
                run.tracks[p] = Track::Queued { job_id: q.job_id.clone(), task: q.task, log: q.log.clone(), since: Instant::now() };
                run.attempts[p] = q.attempt.saturating_sub(1);
                adopted += 1;
            }
        }
        if adopted > 0 {
            run.say(format!("{adopted} stages are already queued or running from an earlier run; not submitting them again"));
        }
        // The arrays adopted stages sit in keep their dependencies, for `doom`.
        for r in records {
            run.after.entry(r.job_id).or_insert(r.after);
        }
        run.submit_pending()?;
        if self.detach {
            let outcomes = run
                .tracks
                .iter()
                .map(|t| match t {
                    Track::Queued { job_id, task, .. } => Outcome::Submitted(format!("{job_id}_{task}")),
                    Track::Done(o) => o.clone(),
                    Track::Submit => Outcome::Skipped,
                })
                .collect();
            return Ok(RunReport { outcomes, seconds: clock.elapsed().as_secs_f64() });
        }
        let min = Duration::from_millis(1000).min(self.poll_max);
        let mut interval = min;
        let mut errors = 0;
        while run.tracks.iter().any(|t| !matches!(t, Track::Done(_))) {
            std::thread::sleep(interval);
            match run.poll() {
                Ok(changed) => {
                    errors = 0;
                    run.submit_pending()?;
                    if changed {
                        run.say(run.summary());
                        interval = min;
                    } else {
                        interval = (interval * 3 / 2).min(self.poll_max);
                    }
                }
                // A busy controller may refuse a query now and then; give up after several.
                Err(e) if errors < 5 => {
                    errors += 1;
                    run.say(format!("queue query failed ({e}); trying again"));
                    interval = (interval * 2).min(self.poll_max);
                }
                Err(e) => return Err(e),
            }
        }
        let outcomes = run.tracks.into_iter().map(|t| if let Track::Done(o) = t { o } else { Outcome::Skipped }).collect();
        Ok(RunReport { outcomes, seconds: clock.elapsed().as_secs_f64() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn job_names_are_safe_for_slurm() {
        assert_eq!(job_name("paper-main"), "arlpipe-paper-main");
        assert_eq!(job_name("a b/c"), "arlpipe-a_b_c");
    }

    #[test]
    fn arrays_are_per_level_and_kind_and_split_at_max_array_size() {
        let mut items: Vec<(usize, &'static str, usize)> = (0..2500).map(|i| (1, "eval", i)).collect();
        items.push((0, "babble", 9000));
        items.push((1, "train", 9001));
        let a = arrays(&items, 1001);
        let shape: Vec<(&str, usize)> = a.iter().map(|(t, _, m)| (t.as_str(), m.len())).collect();
        assert_eq!(shape, vec![("w0-babble-0", 1), ("w1-eval-0", 1000), ("w1-eval-1", 1000), ("w1-eval-2", 500), ("w1-train-0", 1)]);
        // Every item lands in exactly one array, in order.
        let evals: Vec<usize> = a[1..4].iter().flat_map(|(_, _, m)| m.clone()).collect();
        assert_eq!(evals, (0..2500).collect::<Vec<_>>());
    }

    #[test]
    fn shell_quoting_survives_quotes_and_spaces() {
        assert_eq!(shell_quote("/a b/c'd"), "'/a b/c'\\''d'");
    }
}
