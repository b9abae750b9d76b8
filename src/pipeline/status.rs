//! `arlpipe status`: per stage kind, how many stages of a pipeline are cached, queued,
//! running, failed or missing, from the plan's states, the failures local runs recorded in
//! the cache (`failed/`), and (for a pipeline submitted to Slurm) the queue's view of its
//! tasks.

use super::exec::slurm::{QueuedTask, TaskState};
use super::graph::Graph;
use super::plan::StageState;
use super::store::Store;
use std::collections::{BTreeMap, HashMap};

/// The counts of one stage kind.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StatusCounts {
    /// Published in the cache.
    pub cached: usize,
    /// Waiting in the cluster's queue.
    pub queued: usize,
    /// Being computed (a live lease, or a running cluster task).
    pub running: usize,
    /// Failed on the cluster and not published.
    pub failed: usize,
    /// None of the above.
    pub missing: usize,
}

/// A pipeline's progress.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Status {
    /// Counts per stage kind (`babble`, `eval`, `init`, `train`).
    pub by_kind: BTreeMap<&'static str, StatusCounts>,
    /// One line per failed cluster task: stage, job, state, attempt, log.
    pub failures: Vec<String>,
}

/// The status of `graph` given its stages' `states`, the failures `store` recorded, and,
/// when it was submitted to a cluster, the queue's view of its tasks by stage key.
pub fn status(graph: &Graph, store: &Store, states: &[StageState], queue: Option<&HashMap<String, QueuedTask>>) -> Status {
    let mut out = Status::default();
    for (s, st) in graph.stages.iter().zip(states) {
        let r = out.by_kind.entry(s.kind.name()).or_default();
        let queued = queue.and_then(|v| v.get(&s.key.hex())).and_then(|q| q.state.as_ref().map(|st| (q, st)));
        match (st, queued) {
            (StageState::Cached, _) => r.cached += 1,
            (StageState::Running(_), _) | (_, Some((_, TaskState::Running))) => r.running += 1,
            (_, Some((_, TaskState::Pending))) => r.queued += 1,
            (_, Some((q, TaskState::Ended { state, reason }))) => {
                r.failed += 1;
                out.failures.push(format!(
                    "{}: job {}_{} {state} ({reason}), attempt {}; log {}",
                    s.run_id,
                    q.job_id,
                    q.task,
                    q.attempt,
                    q.log.display()
                ));
            }
            (_, Some((q, TaskState::Completed))) => {
                r.failed += 1;
                out.failures.push(format!("{}: job {}_{} finished without publishing its stage; log {}", s.run_id, q.job_id, q.task, q.log.display()));
            }
            (_, None) => match store.failure(&s.key) {
                Some(f) => {
                    r.failed += 1;
                    out.failures.push(format!("{}: {} (on {})", s.run_id, f.message, f.host));
                }
                None => r.missing += 1,
            },
        }
    }
    out
}
