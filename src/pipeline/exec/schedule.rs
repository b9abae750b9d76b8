//! Which ready stage starts first, and how long a run will take.
//!
//! Both come from past durations through a model of each stage's work (`estimate.rs`): a
//! stage is expected to take its class's (`kind benchmark method-kind`, e.g. `train lf arl`)
//! measured rate times its own work, so a stage twice the size of the measured ones takes
//! twice as long. The history is the graph's own cached stages (up to 20 per class), and, for
//! classes the graph has none of, every manifest in the cache.
//!
//! Ready stages start longest remaining path first: the stage whose chain of dependents
//! still needs the most time goes before a short side branch, so a multi-seed run keeps
//! every core busy until its end instead of leaving one long ARL chain for last. Before
//! that, one stage of each kind that has no history at all starts first ([`pop_next`]), so
//! that every kind's estimate comes from a measured stage early in a cold run.
//! [`estimate_wall`] simulates exactly that list schedule on N cores for `plan`.

use super::super::key::KeyRecord;
use super::estimate::{Basis, Estimate, Model, any_benchmark_group};
use super::super::graph::Graph;
use super::super::store::Store;
use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};

/// The measured stages a run's estimates come from ([`Model`], `estimate.rs`): the graph's
/// own cached stages, then the cache's for classes it has none of; and the sequential shares
/// of the stages that recorded one (`Timing::sequential_share`), by class.
#[derive(Debug, Clone, Default)]
pub struct Durations {
    model: Model,
    sequential: BTreeMap<String, (f64, usize)>,
}

impl Durations {
    /// The history for `graph`: its cached stages outside `todo` (up to 20 per class), then
    /// every manifest of the cache of the classes of `todo` that still have none.
    pub fn from_store(graph: &Graph, store: &Store, todo: &[usize]) -> Durations {
        let todo_set: HashSet<usize> = todo.iter().copied().collect();
        let mut d = Durations::default();
        for i in 0..graph.stages.len() {
            let record = &graph.stages[i].record;
            if todo_set.contains(&i) || d.model.measured_in_class(record) >= 20 {
                continue;
            }
            if let Ok(Some(m)) = store.manifest(&graph.stages[i].key) {
                d.model.add(record, one_thread_seconds(&m.timing), m.timing.cpu_seconds);
                d.add_share(record, &m.timing);
            }
        }
        let unmeasured: Vec<&KeyRecord> =
            todo.iter().map(|&i| &graph.stages[i].record).filter(|r| d.model.measured_in_class(r) == 0).collect();
        if !unmeasured.is_empty() {
            // A missing class takes the cache's stages of its class, and those of the same kind
            // and method kind on other benchmarks (the model's second group): a pipeline of
            // LF alone, on a cache that ran PO, is estimated from PO's rates through the work.
            let missing: BTreeSet<String> = unmeasured.iter().map(|r| super::super::graph::class_of(r)).collect();
            let missing_any: BTreeSet<String> = unmeasured.iter().map(|r| any_benchmark_group(r)).collect();
            for m in store.manifests() {
                if missing.contains(&super::super::graph::class_of(&m.record)) || missing_any.contains(&any_benchmark_group(&m.record)) {
                    d.model.add(&m.record, one_thread_seconds(&m.timing), m.timing.cpu_seconds);
                    d.add_share(&m.record, &m.timing);
                }
            }
        }
        d
    }

    /// Records that stage `i` took `seconds` (wall time and on a CPU alike).
    pub fn add(&mut self, graph: &Graph, i: usize, seconds: f64) {
        self.model.add(&graph.stages[i].record, seconds, None);
    }

    /// Records that stage `i` took `wall` seconds, `cpu` of them on a CPU.
    pub fn add_timed(&mut self, graph: &Graph, i: usize, wall: f64, cpu: Option<f64>) {
        self.model.add(&graph.stages[i].record, wall, cpu);
    }

    /// Records that a stage of stage `i`'s class ran `share` of its one-thread time outside
    /// split passes (what a manifest's `timing` gives, `Timing::sequential_share`).
    pub fn add_sequential_share(&mut self, graph: &Graph, i: usize, share: f64) {
        let e = self.sequential.entry(graph.stages[i].class()).or_insert((0.0, 0));
        e.0 += share.clamp(0.0, 1.0);
        e.1 += 1;
    }

    /// The mean sequential share of stage `i`'s class: 1 (no speed-up from threads) where
    /// no stage of the class recorded one.
    pub fn sequential_share(&self, graph: &Graph, i: usize) -> f64 {
        self.sequential.get(&graph.stages[i].class()).map_or(1.0, |(s, n)| s / *n as f64)
    }

    /// Counts the sequential share that `timing` recorded (if any) for `record`'s class.
    fn add_share(&mut self, record: &KeyRecord, timing: &super::super::store::Timing) {
        if let Some(share) = timing.sequential_share() {
            let e = self.sequential.entry(super::super::graph::class_of(record)).or_insert((0.0, 0));
            e.0 += share;
            e.1 += 1;
        }
    }

    /// Has any stage of this kind (`train`, `eval`, …) a duration?
    pub fn knows_kind(&self, kind: &str) -> bool {
        self.model.knows_kind(kind)
    }

    /// Is there any history at all?
    pub fn is_empty(&self) -> bool {
        self.model.is_empty()
    }

    /// The measured stages' wall time over their time on a CPU ([`Model::load`]).
    pub fn load(&self) -> f64 {
        self.model.load()
    }

    /// The expected seconds of stage `i` on an idle core, and whether they come from its own
    /// class (at its size or scaled from others).
    pub fn estimate(&self, graph: &Graph, i: usize) -> (f64, bool) {
        let e = self.model.estimate_stage(graph, i);
        (e.seconds, matches!(e.basis, Basis::Measured | Basis::Scaled { .. }))
    }

    /// [`Model::estimate`] of stage `i`, with its basis.
    pub fn estimate_with_basis(&self, graph: &Graph, i: usize) -> Estimate {
        self.model.estimate_stage(graph, i)
    }
}

/// A stage's seconds on one thread: its split passes counted at their thread-seconds.
fn one_thread_seconds(t: &super::super::store::Timing) -> f64 {
    t.split.map_or(t.seconds, |s| (t.seconds - s.seconds).max(0.0) + s.thread_seconds)
}

/// Threads that a stage's passes can use at most in `plan`'s model: a DQN layer of 256
/// columns has 8 blocks of 32 (`compute::COLUMN_BLOCK`), but no stage's gain beyond
/// 2 threads has been measured, and its short passes and Adam's memory-bound one gain less
/// with every thread. ARL's wider passes could use more: the model errs long.
pub const MAX_PLAN_THREADS: usize = 4;

/// Seconds of a stage of one-thread `seconds` and sequential share `sequential` on
/// `threads` threads (Amdahl's law, threads capped at [`MAX_PLAN_THREADS`]).
pub fn on_threads(seconds: f64, sequential: f64, threads: usize) -> f64 {
    let t = threads.clamp(1, MAX_PLAN_THREADS) as f64;
    seconds * (sequential + (1.0 - sequential) / t)
}

/// For every stage of `todo`: its expected seconds plus the longest expected path through
/// its dependents in `todo` (the time the run needs after it starts, on unlimited cores).
/// `dependents` is `graph.dependents()`.
pub fn remaining_paths(graph: &Graph, dependents: &[Vec<usize>], todo: &[usize], d: &Durations) -> HashMap<usize, f64> {
    let in_todo: HashSet<usize> = todo.iter().copied().collect();
    let mut path: HashMap<usize, f64> = HashMap::with_capacity(todo.len());
    // inputs come before the stages that read them, so walk the graph backwards
    for &i in todo.iter().rev() {
        let after = dependents[i].iter().filter(|j| in_todo.contains(j)).filter_map(|j| path.get(j)).fold(0.0f64, |a, &b| a.max(b));
        path.insert(i, d.estimate(graph, i).0 + after);
    }
    path
}

/// The position in `ready` of the stage with the longest remaining path among those `keep`
/// keeps (ties: the earliest in the graph).
fn longest(ready: &[usize], path: &HashMap<usize, f64>, keep: impl Fn(usize) -> bool) -> Option<usize> {
    (0..ready.len()).filter(|&p| keep(ready[p])).max_by(|&a, &b| {
        let (pa, pb) = (path.get(&ready[a]).copied().unwrap_or(0.0), path.get(&ready[b]).copied().unwrap_or(0.0));
        pa.total_cmp(&pb).then(ready[b].cmp(&ready[a]))
    })
}

/// Takes the next ready stage to start: first, once per stage kind, a stage of a kind with
/// no history at all (a probe, the longest path among them), then the longest remaining
/// path. `probed` keeps the kinds probed so far. On a cold cache the evaluations, whose
/// paths are the shortest, would otherwise start last, and until then every estimate of
/// them, and with it the run's eta, is the mean of the long stages that finished: a
/// paper-main run with 47 minutes left showed an eta of 6 hours. One evaluation started
/// early costs a second.
pub fn pop_next(ready: &mut Vec<usize>, path: &HashMap<usize, f64>, graph: &Graph, d: &Durations, probed: &mut BTreeSet<&'static str>) -> Option<usize> {
    let kind = |i: usize| graph.stages[i].kind.name();
    let probe = longest(ready, path, |i| !d.knows_kind(kind(i)) && !probed.contains(kind(i)));
    let i = ready.remove(probe.or_else(|| longest(ready, path, |_| true))?);
    probed.insert(kind(i));
    Some(i)
}

/// What [`estimate_wall`] predicts.
#[derive(Debug, Clone, PartialEq)]
pub struct WallEstimate {
    /// Seconds from start to the last stage's end on `jobs` cores.
    pub seconds: f64,
    /// Sum of the stages' expected seconds (one core's work).
    pub cpu_seconds: f64,
    /// Classes of stages to run without any history of their own (their estimate is the
    /// same kind and method on another benchmark, or a guess).
    pub unknown_classes: Vec<String>,
    /// Classes measured only at other sizes: class → the range of (its stages' work / the
    /// measured stages' work).
    pub extrapolated: BTreeMap<String, (f64, f64)>,
    /// Classes with nothing of their kind and method kind measured (a guess).
    pub unmeasured: Vec<String>,
}

/// Simulates the local executor's schedule (longest remaining path first) of `todo` on
/// `jobs` cores with the expected durations, and its lending of idle cores: while `r`
/// stages run, each runs on its share of [`lend`](crate::compute::lend)`(jobs, r)`
/// threads (in the order they started), at the speed [`on_threads`] gives for its class's
/// measured sequential share; the shares change whenever a stage starts or ends. Without
/// `lend_cores` (`--one-thread-per-stage`) every stage runs on one thread.
pub fn estimate_wall(graph: &Graph, todo: &[usize], d: &Durations, jobs: usize, lend_cores: bool) -> WallEstimate {
    let dependents = graph.dependents();
    let path = remaining_paths(graph, &dependents, todo, d);
    let in_todo: HashSet<usize> = todo.iter().copied().collect();
    let mut pending: HashMap<usize, usize> =
        todo.iter().map(|&i| (i, graph.stages[i].inputs.iter().filter(|j| in_todo.contains(j)).count())).collect();
    let mut ready: Vec<usize> = todo.iter().copied().filter(|i| pending[i] == 0).collect();
    // running: (work left as a fraction of the stage, its seconds on one thread, its
    // sequential share, stage), in the order they started
    let mut running: Vec<(f64, f64, f64, usize)> = Vec::new();
    let (mut now, mut cpu) = (0.0f64, 0.0f64);
    let (mut unknown, mut probed, mut unmeasured) = (BTreeSet::new(), BTreeSet::new(), BTreeSet::new());
    let mut extrapolated: BTreeMap<String, (f64, f64)> = BTreeMap::new();
    loop {
        while running.len() < jobs.max(1) {
            let Some(i) = pop_next(&mut ready, &path, graph, d, &mut probed) else { break };
            let Estimate { seconds: secs, basis } = d.estimate_with_basis(graph, i);
            let class = graph.stages[i].class();
            match basis {
                Basis::Measured => {}
                Basis::Scaled { ratio } => {
                    let e = extrapolated.entry(class).or_insert((ratio, ratio));
                    *e = (e.0.min(ratio), e.1.max(ratio));
                }
                Basis::OtherBenchmark => {
                    unknown.insert(class);
                }
                Basis::Unmeasured => {
                    unknown.insert(class.clone());
                    unmeasured.insert(class);
                }
            }
            cpu += secs;
            running.push((1.0, secs, d.sequential_share(graph, i), i));
        }
        let shares = if lend_cores { crate::compute::lend(jobs.max(1), running.len()) } else { vec![1; running.len()] };
        // Seconds until each running stage ends at its current share.
        let until: Vec<f64> = running.iter().zip(&shares).map(|(r, &t)| r.0 * on_threads(r.1, r.2, t)).collect();
        let Some(k) = (0..running.len()).min_by(|&a, &b| until[a].total_cmp(&until[b]).then(running[a].3.cmp(&running[b].3))) else {
            break;
        };
        let dt = until[k];
        for (r, u) in running.iter_mut().zip(&until) {
            r.0 = if *u > 0.0 { (r.0 * (1.0 - dt / u)).max(0.0) } else { 0.0 };
        }
        let (.., i) = running.remove(k);
        now += dt;
        for &j in &dependents[i] {
            if let Some(p) = pending.get_mut(&j) {
                *p -= 1;
                if *p == 0 {
                    ready.push(j);
                }
            }
        }
    }
    WallEstimate {
        seconds: now,
        cpu_seconds: cpu,
        unknown_classes: unknown.into_iter().collect(),
        extrapolated,
        unmeasured: unmeasured.into_iter().collect(),
    }
}

/// `1h02m`, `3m05s` or `42s`.
pub fn hms(seconds: f64) -> String {
    let s = seconds.round() as u64;
    match (s / 3600, s % 3600 / 60, s % 60) {
        (0, 0, sec) => format!("{sec}s"),
        (0, m, sec) => format!("{m}m{sec:02}s"),
        (h, m, _) => format!("{h}h{m:02}m"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stage of 100 s with a 20 % sequential share: 60 s on 2 threads, 40 s on 4, no
    /// faster beyond the cap; a fully sequential stage keeps its 100 s.
    #[test]
    fn threads_shorten_the_split_share_of_a_stage_only() {
        assert_eq!(on_threads(100.0, 0.2, 1), 100.0);
        assert!((on_threads(100.0, 0.2, 2) - 60.0).abs() < 1e-9);
        assert!((on_threads(100.0, 0.2, 4) - 40.0).abs() < 1e-9);
        assert_eq!(on_threads(100.0, 0.2, 64), on_threads(100.0, 0.2, MAX_PLAN_THREADS));
        assert_eq!(on_threads(100.0, 1.0, 8), 100.0);
    }
}
