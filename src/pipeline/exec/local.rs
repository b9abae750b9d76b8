//! The local executor: runs ready stages on `jobs` threads (one stage per core), the one
//! with the longest expected remaining path first (`schedule.rs`), taking each stage's lease
//! first so that another `arlpipe run` on the same cache never computes it too; a stage
//! whose lease another live process holds waits until that process publishes it (or dies,
//! and the lease goes stale).
//!
//! **Idle cores are lent.** The run owns `jobs` cores ([`Cores`]); whenever a stage starts
//! or ends, each running stage's share becomes [`lend`]`(jobs, running)`, so that when fewer
//! stages run than `jobs` (a lone ARL chain, the tail of a run) the spare cores go to their
//! large passes as helper threads, and when every worker computes, each stage has one. A
//! stage reads its share at the start of each large pass (`compute`); tokens keep the
//! busy threads at `jobs` or fewer. Threads change no output byte, so no key holds them.

use super::schedule::{Durations, hms, pop_next, remaining_paths};
use super::{Executor, Job, Leased, Outcome, RunReport, compute_leased};
use crate::compute::{Cores, StageThreads, lend};
use crate::pipeline::lease;
use crate::pipeline::PipelineError;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

/// Runs stages on this machine.
#[derive(Debug, Clone)]
pub struct LocalExecutor {
    /// Stages computed at once (≥ 1).
    pub jobs: usize,
    /// Keep running independent stages after a failure (else stop starting new ones).
    pub keep_going: bool,
    /// Draw a progress bar on stderr (only shown on a terminal).
    pub progress: bool,
    /// Lend idle cores to the running stages (else each stage runs on its own thread only:
    /// the baseline of the `threads` bench).
    pub lend_cores: bool,
    /// Stop on a signal (Ctrl-C): see [`Interrupt`].
    pub interrupt: Option<Interrupt>,
}

/// How a local run stops when asked to (Ctrl-C): once `flag` is set, no stage starts, this
/// process's leases and temp dirs are released (`Store::release_own`), and `stop` is called
/// with what the run did. The stages being computed cannot be cut short from outside, so
/// `stop` never returns: the binary's prints its line and exits; the cache keeps every
/// stage that finished, and the next run computes the rest.
#[derive(Debug, Clone)]
pub struct Interrupt {
    /// Set by the signal handler.
    pub flag: std::sync::Arc<std::sync::atomic::AtomicBool>,
    /// Called once the run is released; ends the process.
    pub stop: fn(&Interrupted) -> !,
}

/// What an interrupted run did.
#[derive(Debug, Clone, PartialEq)]
pub struct Interrupted {
    /// Stages this run computed and published.
    pub computed: usize,
    /// Run ids of the stages being computed when it stopped (nothing of theirs is kept).
    pub interrupted: Vec<String>,
    /// Stages that had not started.
    pub not_started: usize,
}

/// The scheduler's state, behind one mutex.
struct Sched {
    /// Stage (graph index) → position in `job.todo`.
    pos: HashMap<usize, usize>,
    /// Unfinished inputs of each todo stage.
    pending: Vec<usize>,
    outcomes: Vec<Option<Outcome>>,
    ready: Vec<usize>,
    /// Expected seconds from a stage's start to the end of its longest chain of dependents:
    /// the ready stage with the most goes first.
    path: HashMap<usize, f64>,
    /// Waiting for another process's lease.
    waiting: Vec<usize>,
    /// Stages being computed here (graph index), for the heartbeat.
    running: Vec<usize>,
    /// The running stages' claims on the cores, in the order they started.
    claims: Vec<(usize, std::sync::Arc<StageThreads>)>,
    resolved: usize,
    abort: bool,
    /// Seconds of computed stages by class (`kind benchmark method-kind`) and by kind
    /// (`kind`): this run's, and cached ones', for the ETA.
    durations: Durations,
    /// When each running stage started, so the ETA moves between completions.
    started: HashMap<usize, Instant>,
    /// Stage kinds of which this run has started a stage (`schedule::pop_next`).
    probed: BTreeSet<&'static str>,
    /// Compute stages of the graph that were cached before the run.
    cached: usize,
    /// Wall and CPU seconds of the stages this run computed: their ratio is the load the
    /// run's stages see (other work on the cores), by which the ETA scales the model's
    /// idle-core seconds.
    ran: (f64, f64),
}

impl Sched {
    fn finish(&mut self, job: &Job<'_>, dependents: &[Vec<usize>], i: usize, outcome: Outcome) {
        let p = self.pos[&i];
        if self.outcomes[p].is_some() {
            return;
        }
        let ok = matches!(outcome, Outcome::Computed(_) | Outcome::ByOther);
        if let Outcome::Computed(s) = outcome {
            // The model counts time on a CPU (the manifest just written has it); the ETA
            // scales it back by the load this run's stages see.
            let cpu = job.store.manifest(&job.graph.stages[i].key).ok().flatten().and_then(|m| m.timing.cpu_seconds);
            self.durations.add_timed(job.graph, i, s, cpu);
            self.ran.0 += s;
            self.ran.1 += cpu.unwrap_or(s);
            // What the run learns re-ranks what is still to run: on a cold cache every
            // stage starts at the same guess, and the first finished ARL stage tells the
            // scheduler that ARL chains, not DDQN ones, are the long paths.
            self.path = remaining_paths(job.graph, dependents, job.todo, &self.durations);
        }
        self.outcomes[p] = Some(outcome);
        self.resolved += 1;
        for &d in &dependents[i] {
            let Some(&dp) = self.pos.get(&d) else { continue };
            if ok {
                self.pending[dp] -= 1;
                if self.pending[dp] == 0 && self.outcomes[dp].is_none() {
                    self.ready.push(d);
                }
            } else {
                self.finish(job, dependents, d, Outcome::Skipped);
            }
        }
    }

    /// Seconds left: the estimated duration of every unfinished stage (`estimate.rs`, times
    /// the load this run's stages ran under) less what the running ones have already run,
    /// over `jobs`.
    fn eta(&self, job: &Job<'_>, jobs: usize) -> Option<f64> {
        if self.durations.is_empty() {
            return None;
        }
        let load = if self.ran.1 > 0.0 { (self.ran.0 / self.ran.1).max(1.0) } else { self.durations.load() };
        let mut left = 0.0;
        for (p, &i) in job.todo.iter().enumerate() {
            if self.outcomes[p].is_none() {
                let estimate = self.durations.estimate(job.graph, i).0 * load;
                let ran = self.started.get(&i).map_or(0.0, |t| t.elapsed().as_secs_f64());
                left += (estimate - ran).max(0.0);
            }
        }
        Some(left / jobs as f64)
    }

    fn message(&self, job: &Job<'_>, jobs: usize) -> String {
        let mut per: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
        for (p, &i) in job.todo.iter().enumerate() {
            let e = per.entry(job.graph.stages[i].kind.name()).or_default();
            e.1 += 1;
            if self.outcomes[p].is_some() {
                e.0 += 1;
            }
        }
        let mut parts = vec![format!("cached {}", self.cached)];
        parts.extend(per.iter().map(|(k, (d, n))| format!("{k} {d}/{n}")));
        let failed = self.outcomes.iter().filter(|o| matches!(o, Some(Outcome::Failed(_)))).count();
        parts.push(format!("running {}", self.running.len()));
        parts.push(format!("queued {}", self.ready.len()));
        if !self.waiting.is_empty() {
            parts.push(format!("waiting for other runs {}", self.waiting.len()));
        }
        if failed > 0 {
            parts.push(format!("failed {failed}"));
        }
        if let Some(eta) = self.eta(job, jobs) {
            parts.push(format!("eta {eta:.1} s"));
        }
        parts.join(" · ")
    }
}

impl Sched {
    /// Gives each running stage its share of the `jobs` cores.
    fn lend_cores(&self, jobs: usize) {
        for ((_, claim), share) in self.claims.iter().zip(lend(jobs, self.claims.len())) {
            claim.set_share(share);
        }
    }
}

fn lock(m: &Mutex<Sched>) -> std::sync::MutexGuard<'_, Sched> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

enum Attempt {
    Done(Outcome),
    Held,
}

impl LocalExecutor {
    fn attempt(job: &Job<'_>, i: usize) -> Attempt {
        let outcome = match compute_leased(job, i) {
            Ok(Leased::Held) => return Attempt::Held,
            Ok(Leased::ByOther) => Outcome::ByOther,
            Ok(Leased::Computed(s)) => Outcome::Computed(s),
            // The outcome belongs to the stage already: keep only what went wrong.
            Err(PipelineError::StageFailed { cause, .. }) => Outcome::Failed(cause.to_string()),
            Err(e) => Outcome::Failed(e.to_string()),
        };
        if let Outcome::Failed(message) = &outcome {
            let s = &job.graph.stages[i];
            job.store.record_failure(&s.key, &s.run_id, message);
        }
        Attempt::Done(outcome)
    }
}

/// The local executor's shared state: the schedule under its lock, and the condition its
/// threads wait on.
type Shared = (Mutex<Sched>, Condvar);

/// What a run's threads share besides the schedule: the job, what depends on what, the
/// cores and how progress is shown.
struct RunContext<'a, 'j> {
    job: &'a Job<'j>,
    dependents: Vec<Vec<usize>>,
    cores: std::sync::Arc<Cores>,
    jobs: usize,
    /// Stages to run.
    n: usize,
    /// One line per finished stage on stderr (a log, not a terminal).
    log_lines: bool,
}

impl Executor for LocalExecutor {
    fn execute(&self, job: &Job<'_>) -> Result<RunReport, PipelineError> {
        let clock = Instant::now();
        let jobs = self.jobs.max(1);
        let dependents = job.graph.dependents();
        let pos: HashMap<usize, usize> = job.todo.iter().enumerate().map(|(p, &i)| (i, p)).collect();
        let pending: Vec<usize> =
            job.todo.iter().map(|&i| job.graph.stages[i].inputs.iter().filter(|j| pos.contains_key(j)).count()).collect();
        let ready: Vec<usize> = job.todo.iter().zip(&pending).filter(|(_, n)| **n == 0).map(|(&i, _)| i).collect();
        let durations = Durations::from_store(job.graph, job.store, job.todo);
        let path = remaining_paths(job.graph, &dependents, job.todo, &durations);
        let n = job.todo.len();
        // A log (`| tee`, nohup, a Slurm log) gets one line per finished stage instead of a bar.
        let log_lines = self.progress && n > 0 && !std::io::IsTerminal::is_terminal(&std::io::stderr());
        let bar = if self.progress && n > 0 {
            let b = ProgressBar::with_draw_target(Some(n as u64), ProgressDrawTarget::stderr());
            b.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}").unwrap_or_else(|_| ProgressStyle::default_bar()));
            b
        } else {
            ProgressBar::hidden()
        };
        let shared: Shared = (
            Mutex::new(Sched {
            pos,
            pending,
            outcomes: vec![None; n],
            ready,
            path,
            waiting: Vec::new(),
            running: Vec::new(),
            claims: Vec::new(),
            resolved: 0,
            abort: false,
            durations,
            started: HashMap::new(),
            probed: BTreeSet::new(),
            cached: job.graph.stages.len() - n,
            ran: (0.0, 0.0),
        }),
            Condvar::new(),
        );
        let run = RunContext { job, dependents, cores: Cores::new(jobs), jobs, n, log_lines };
        std::thread::scope(|scope| {
            for _ in 0..jobs.min(n.max(1)) {
                scope.spawn(|| self.work(&run, &shared));
            }
            self.watch(&run, &shared, &bar);
        });
        bar.finish_and_clear();
        let s = shared.0.into_inner().unwrap_or_else(|p| p.into_inner());
        let outcomes = s.outcomes.into_iter().map(|o| o.unwrap_or(Outcome::Skipped)).collect();
        Ok(RunReport { outcomes, seconds: clock.elapsed().as_secs_f64() })
    }
}

impl LocalExecutor {
    /// One worker thread: takes the next ready stage, computes it on its own core token
    /// (lending idle cores to the running stages), records its outcome; until every stage is
    /// resolved or the run aborts.
    fn work(&self, run: &RunContext<'_, '_>, shared: &Shared) {
        let (job, dependents, jobs, n) = (run.job, &run.dependents, run.jobs, run.n);
        loop {
            let i = {
                let mut s = lock(&shared.0);
                loop {
                    if s.resolved == n || s.abort {
                        return;
                    }
                    let sched = &mut *s;
                    if let Some(i) = pop_next(&mut sched.ready, &sched.path, job.graph, &sched.durations, &mut sched.probed) {
                        s.running.push(i);
                        s.started.insert(i, Instant::now());
                        break i;
                    }
                    s = shared.1.wait_timeout(s, Duration::from_millis(200)).map(|r| r.0).unwrap_or_else(|p| p.into_inner().0);
                }
            };
            // The stage's own core (waiting, at most for one pass of another
            // stage, for the helpers to give it back), then everyone's share.
            let claim = StageThreads::start(&run.cores, 1);
            {
                let mut s = lock(&shared.0);
                s.claims.push((i, claim.clone()));
                if self.lend_cores {
                    s.lend_cores(jobs);
                }
            }
            let attempt = claim.run(|| Self::attempt(job, i));
            drop(claim);
            let mut s = lock(&shared.0);
            s.claims.retain(|(r, _)| *r != i);
            if self.lend_cores {
                s.lend_cores(jobs);
            }
            s.running.retain(|&r| r != i);
            s.started.remove(&i);
            match attempt {
                Attempt::Held => s.waiting.push(i),
                Attempt::Done(o) => {
                    let failed = matches!(o, Outcome::Failed(_));
                    let line = run.log_lines.then(|| (outcome_word(&o), o.clone()));
                    s.finish(job, dependents, i, o);
                    if let Some((word, o)) = line {
                        let secs = match o {
                            Outcome::Computed(x) => format!(" in {x:.1} s"),
                            _ => String::new(),
                        };
                        let eta = s.eta(job, jobs).map(|e| format!(" · eta {}", hms(e))).unwrap_or_default();
                        eprintln!(
                            "{} {word} {}{secs} · {}/{n}{eta}",
                            utc_time(),
                            job.graph.stages[i].run_id,
                            s.resolved
                        );
                    }
                    if failed && !self.keep_going {
                        s.abort = true;
                    }
                }
            }
            shared.1.notify_all();
        }
    }

    /// The main thread of a run: polls stages other processes compute, draws progress (each
    /// computing stage keeps its own lease's heartbeat, `compute_leased`), and handles Ctrl-C.
    fn watch(&self, run: &RunContext<'_, '_>, shared: &Shared, bar: &ProgressBar) {
        let (job, dependents, jobs, n) = (run.job, &run.dependents, run.jobs, run.n);
        let mut last_draw = Instant::now() - Duration::from_secs(1);
        loop {
            let mut s = lock(&shared.0);
            if let Some(int) = self.interrupt.as_ref().filter(|i| i.flag.load(std::sync::atomic::Ordering::Relaxed)) {
                s.abort = true;
                job.store.release_own();
                // A running stage whose entry is already published (its thread had not yet
                // recorded the outcome) finished: it is cached, so it is no interrupted one.
                let (done, running): (Vec<usize>, Vec<usize>) =
                    s.running.iter().partition(|&&i| job.store.manifest(&job.graph.stages[i].key).is_ok_and(|m| m.is_some()));
                let computed = s.outcomes.iter().filter(|o| matches!(o, Some(Outcome::Computed(_)))).count() + done.len();
                let interrupted: Vec<String> = running.iter().map(|&i| job.graph.stages[i].run_id.clone()).collect();
                let summary = Interrupted { computed, not_started: n - s.resolved - done.len() - interrupted.len(), interrupted };
                bar.finish_and_clear();
                (int.stop)(&summary);
            }
            if s.resolved == n || (s.abort && s.running.is_empty()) {
                s.abort = true;
                shared.1.notify_all();
                break;
            }
            s = shared.1.wait_timeout(s, Duration::from_millis(50)).map(|r| r.0).unwrap_or_else(|p| p.into_inner().0);
            if !s.waiting.is_empty() {
                let waiting = std::mem::take(&mut s.waiting);
                for i in waiting {
                    let key = &job.graph.stages[i].key;
                    if job.store.verify(key).is_ok() && !job.force.contains(&i) {
                        s.finish(job, dependents, i, Outcome::ByOther);
                    } else if lease::holder(&job.store.lease_dir(), key, job.lease_ttl).is_none() {
                        s.ready.push(i);
                    } else {
                        s.waiting.push(i);
                    }
                }
                shared.1.notify_all();
            }
            if !bar.is_hidden() && last_draw.elapsed() > Duration::from_millis(100) {
                bar.set_position(s.resolved as u64);
                bar.set_message(s.message(job, jobs));
                last_draw = Instant::now();
            }
        }
    }
}

fn outcome_word(o: &Outcome) -> &'static str {
    match o {
        Outcome::Computed(_) => "done",
        Outcome::ByOther => "published by another run:",
        Outcome::Failed(_) => "FAILED",
        Outcome::Skipped => "not run",
        Outcome::Submitted(_) => "submitted",
    }
}

/// The time of day, UTC, as `HH:MM:SS`.
fn utc_time() -> String {
    let s = crate::host::now_ms() / 1000;
    format!("{:02}:{:02}:{:02}", s / 3600 % 24, s / 60 % 60, s % 60)
}
