//! One stage's run as every executor does it: the [`Job`] an executor is given, the
//! [`Executor`] trait, and computing a stage into the store, with its lease, timing and
//! manifest ([`run_stage`], [`compute_stage`], [`compute_leased`]).

use crate::pipeline::graph::Graph;
use crate::pipeline::registry::Registry;
use crate::pipeline::store::{Manifest, Split, Store, Timing};
use crate::host::{host_name, now_ms};
use crate::pipeline::PipelineError;
use crate::protocol::{StageInput, StageParams};
use std::collections::BTreeSet;
use std::time::Duration;

/// The work handed to an executor.
#[derive(Debug, Clone, Copy)]
pub struct Job<'a> {
    /// The pipeline's stages.
    pub graph: &'a Graph,
    /// The cache.
    pub store: &'a Store,
    /// The runners.
    pub registry: &'a Registry,
    /// Stages to compute (compute stages only), in graph order.
    pub todo: &'a [usize],
    /// Stages to compute even when a valid entry exists (`--force`); theirs is replaced.
    pub force: &'a BTreeSet<usize>,
    /// Lease time-to-live: a holder silent for longer is presumed dead.
    pub lease_ttl: Duration,
}

/// How a stage of the job ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Computed and published by this process, in this many seconds.
    Computed(f64),
    /// Published by another process while this one waited for its lease.
    ByOther,
    /// Its computation or publication failed (message); not cached.
    Failed(String),
    /// Not run: an input failed, or the run stopped (fail-fast) before it started.
    Skipped,
    /// Queued on a cluster (`--detach`): the array task (`jobid_task`) that will compute it.
    Submitted(String),
}

/// What an executor reports: one outcome per stage of `Job::todo`, in the same order.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// Outcomes, parallel to `Job::todo`.
    pub outcomes: Vec<Outcome>,
    /// Wall-clock seconds of the whole execution.
    pub seconds: f64,
}

impl RunReport {
    /// Number of outcomes matching `f`.
    pub fn count(&self, f: impl Fn(&Outcome) -> bool) -> usize {
        self.outcomes.iter().filter(|o| f(o)).count()
    }
}

/// Runs the stages of a job.
pub trait Executor {
    /// Computes every stage of `job.todo` whose inputs can be had, publishing each into the
    /// store; returns the outcome of each. `Err` only when the executor itself cannot work.
    fn execute(&self, job: &Job<'_>) -> Result<RunReport, PipelineError>;
}

/// Runs stage `i` of `graph` into `out_dir` (an empty directory), reading its inputs from
/// `input_dirs` (one per input, in order), drawing from a generator seeded by its stream key.
/// Returns the time it took; a panicking stage is a failed stage, not a dead scheduler.
/// Nothing is published: [`compute_stage`] and `arlpipe accept` decide what happens next.
pub fn run_stage(
    graph: &Graph,
    registry: &Registry,
    i: usize,
    input_dirs: &[std::path::PathBuf],
    out_dir: &std::path::Path,
) -> Result<Spent, PipelineError> {
    let stage = &graph.stages[i];
    let kind = stage.kind;
    let inputs: Vec<StageInput> = stage
        .inputs
        .iter()
        .zip(input_dirs)
        .map(|(&j, dir)| {
            StageInput { kind: graph.stages[j].kind, dir: dir.clone() }
        })
        .collect();
    let clock = std::time::Instant::now();
    let cpu = crate::pipeline::calibrate::thread_cpu_seconds();
    let flops = crate::compute::flops_done();
    let bytes = crate::compute::bytes_by_working_set();
    let helped = || crate::compute::current().map(|t| t.helped()).unwrap_or_default();
    let helped_before = helped();
    // Seeded by what the stage means, never by its key: a pure refactor re-keys the stage
    // and must still reproduce its bytes (key.rs, "Random streams").
    // (a curve stage replays its train stage's training, so it draws that stage's stream)
    let mut rng = crate::rng::rng_from_key(&stage.rng_seed.0);
    let runner = registry.get(stage.runner);
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let params = StageParams::parse(kind, &stage.record.params)?;
        // a Python method's interpreter and folder travel beside the parameters (no key holds them)
        crate::pybridge::with_runtime(graph.python.as_ref(), || runner.run(&params, &inputs, out_dir, &mut rng))
    }))
    .unwrap_or_else(|payload| {
        let what = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown payload".into());
        Err(format!("the stage panicked: {what}").into())
    });
    result.map_err(|cause| PipelineError::StageFailed { run_id: stage.run_id.clone(), cause })?;
    let helped_after = helped();
    Ok(Spent {
        seconds: clock.elapsed().as_secs_f64(),
        cpu_seconds: crate::pipeline::calibrate::thread_cpu_seconds() - cpu + (helped_after.helper_cpu_seconds - helped_before.helper_cpu_seconds),
        flops: crate::compute::flops_done() - flops,
        bytes: std::array::from_fn(|i| crate::compute::bytes_by_working_set()[i] - bytes[i]),
        split_seconds: helped_after.split_seconds - helped_before.split_seconds,
        split_thread_seconds: helped_after.split_thread_seconds - helped_before.split_thread_seconds,
    })
}

/// The time a stage took.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spent {
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Seconds on a CPU: the stage's thread's CPU time plus its helper threads' on its
    /// blocks (`compute`); less than `seconds` on one thread when the machine was busy
    /// with other work.
    pub cpu_seconds: f64,
    /// Floating-point operations of the learners' products (`compute::flops_done`).
    pub flops: u64,
    /// Bytes of the learners' memory-bound passes by working set
    /// (`compute::bytes_by_working_set`).
    pub bytes: [u64; 3],
    /// Wall seconds of the passes large enough to split over threads, on however many
    /// threads they got.
    pub split_seconds: f64,
    /// The same passes' seconds times their threads.
    pub split_thread_seconds: f64,
}


/// Computes stage `i` of `job.graph` into a staging dir and publishes it (see [`run_stage`]);
/// its inputs are their published directories. The caller holds the lease.
pub fn compute_stage(job: &Job<'_>, i: usize, replace: bool) -> Result<f64, PipelineError> {
    let stage = &job.graph.stages[i];
    let input_dirs: Vec<_> = stage.inputs.iter().map(|&j| job.store.object_dir(&job.graph.stages[j].key)).collect();
    let staging = job.store.staging(&stage.key)?;
    let started = now_ms();
    let spent = match run_stage(job.graph, job.registry, i, &input_dirs, &staging) {
        Ok(s) => s,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&staging);
            return Err(e);
        }
    };
    let manifest = Manifest {
        key: stage.key.hex(),
        run_id: stage.run_id.clone(),
        slot: stage.slot.clone(),
        record: stage.record.clone(),
        stream: Some(stage.stream.hex()),
        accepted: None,
        outputs: Vec::new(),
        timing: Timing {
            started_unix_ms: started,
            seconds: spent.seconds,
            cpu_seconds: Some(spent.cpu_seconds),
            flops: Some(spent.flops),
            bytes: Some(spent.bytes.iter().sum()),
            bytes_by_working_set: Some(spent.bytes),
            split: Some(Split { seconds: spent.split_seconds, thread_seconds: spent.split_thread_seconds }),
        },
        host: host_name(),
        pid: std::process::id(),
        version: env!("CARGO_PKG_VERSION").to_string(),
        nondeterministic: stage.nondeterministic,
    };
    job.store.publish(&stage.key, &staging, manifest, replace)?;
    Ok(spent.seconds)
}

/// How one leased attempt at a stage ended ([`compute_leased`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Leased {
    /// Computed and published by this process, in this many seconds.
    Computed(f64),
    /// Found published (by another process) once the lease was ours.
    ByOther,
    /// Another live process holds the lease: try again later.
    Held,
}

/// The one way a stage is computed under its lease, shared by the local executor and
/// `arlpipe worker` (a cluster job): takes the lease of stage `i`, re-checks the cache
/// (another process may have published it meanwhile; `job.force` stages are recomputed
/// anyway), computes and publishes it while a thread of its own keeps the lease's
/// heartbeat, and releases the lease.
pub fn compute_leased(job: &Job<'_>, i: usize) -> Result<Leased, PipelineError> {
    use crate::pipeline::lease::{self, Acquire};
    let stage = &job.graph.stages[i];
    let lease = match lease::acquire(&job.store.lease_dir(), &stage.key, job.lease_ttl) {
        Ok(Acquire::Got(l)) => l,
        Ok(Acquire::Held(_)) => return Ok(Leased::Held),
        Err(e) => return Err(PipelineError::io("take lease of", job.store.lease_dir(), e)),
    };
    let replace = job.force.contains(&i);
    if !replace && job.store.verify(&stage.key).is_ok() {
        return Ok(Leased::ByOther);
    }
    let done = std::sync::atomic::AtomicBool::new(false);
    let beat = (job.lease_ttl / 4).clamp(Duration::from_millis(10), Duration::from_millis(500));
    let result = std::thread::scope(|scope| {
        scope.spawn(|| {
            let mut last = std::time::Instant::now();
            while !done.load(std::sync::atomic::Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(10).min(beat));
                if last.elapsed() >= beat {
                    lease.heartbeat();
                    last = std::time::Instant::now();
                }
            }
        });
        let r = compute_stage(job, i, replace);
        done.store(true, std::sync::atomic::Ordering::Relaxed);
        r
    });
    drop(lease);
    result.map(Leased::Computed)
}
