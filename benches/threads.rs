//! Threads inside a stage, timed: runs one pipeline twice on fresh temp caches with the
//! local executor on `--jobs` cores, once with each stage on its own thread only and once
//! with idle cores lent to the running stages (`compute`), prints both wall times,
//! the speed-up, each computed stage's sequential share in the threaded run, and checks
//! that every output file of every stage has the same bytes in both runs.
//!
//! `cargo bench --bench threads` runs a tiny smoke pipeline (seconds). The bars
//! (one chain alone, paper settings, an otherwise idle machine) are measured with a
//! pipeline file of that one chain, e.g.
//! `cargo bench --bench threads -- pipelines/bench-chain-po-arl.yaml --jobs 2`.

use arlpipe::pipeline::exec::{Executor, Job, LocalExecutor, Outcome};
use arlpipe::pipeline::{Fingerprints, Graph, Pipeline, PlanOptions, StageState, Store, classify, default_registry};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::time::{Duration, Instant};

const SMOKE: &str = "\
name: threads-smoke
benchmarks: [po]
seeds: [1]
defaults: {tasks: 2, task_steps: 150, eval_episodes: 2}
methods:
  ddqn-er:
    kind: ddqn
    params: {replay: er, M: 300}
  arl:
    kind: arl
    params: {K: 64, C: 60, babble_steps: 120, babble_max_steps: 200, sleep_max_steps: 40}
";

/// run id → (output file → bytes).
type Outputs = BTreeMap<String, BTreeMap<String, Vec<u8>>>;
/// run id → (seconds, sequential share).
type Times = BTreeMap<String, (f64, Option<f64>)>;

fn run(graph: &Graph, cache: &Path, jobs: usize, lend_cores: bool) -> (f64, Outputs, Times) {
    let store = Store::open(cache).expect("open the temp cache");
    let registry = default_registry();
    let opts = PlanOptions { verify: true, reasons: false, force: BTreeSet::new(), lease_ttl: Duration::from_secs(30) };
    let states = classify(graph, &store, &opts);
    let todo: Vec<usize> = (0..states.len()).filter(|&i| states[i] != StageState::Cached).collect();
    let force = BTreeSet::new();
    let job = Job { graph, store: &store, registry: &registry, todo: &todo, force: &force, lease_ttl: Duration::from_secs(30) };
    let clock = Instant::now();
    let report = LocalExecutor { jobs, keep_going: false, progress: false, lend_cores, interrupt: None }.execute(&job).expect("run");
    let wall = clock.elapsed().as_secs_f64();
    assert!(report.outcomes.iter().all(|o| matches!(o, Outcome::Computed(_))), "a stage failed: {:?}", report.outcomes);
    let (mut outputs, mut shares) = (Outputs::new(), BTreeMap::new());
    for &i in &todo {
        let s = &graph.stages[i];
        let dir = store.object_dir(&s.key);
        let mut files = BTreeMap::new();
        let mut stack = vec![dir.clone()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).expect("read an entry") {
                let p = e.expect("entry").path();
                if p.is_dir() {
                    stack.push(p);
                } else if p.file_name().is_some_and(|n| n != "manifest.json") {
                    files.insert(p.strip_prefix(&dir).expect("inside").display().to_string(), std::fs::read(&p).expect("read"));
                }
            }
        }
        outputs.insert(s.run_id.clone(), files);
        if let Ok(Some(m)) = store.manifest(&s.key) {
            shares.insert(s.run_id.clone(), (m.timing.seconds, m.timing.sequential_share()));
        }
    }
    (wall, outputs, shares)
}

fn main() {
    let mut args = std::env::args().skip(1).filter(|a| a != "--bench");
    let (mut file, mut jobs) = (None, std::thread::available_parallelism().map(|n| n.get()).unwrap_or(2));
    while let Some(a) = args.next() {
        match a.as_str() {
            "--jobs" | "-j" => jobs = args.next().and_then(|j| j.parse().ok()).expect("--jobs N"),
            _ => file = Some(a),
        }
    }
    let (name, text) = match &file {
        Some(f) => (f.clone(), std::fs::read_to_string(f).unwrap_or_else(|e| panic!("cannot read {f}: {e}"))),
        None => ("(smoke)".to_string(), SMOKE.to_string()),
    };
    let pipeline = Pipeline::parse(&name, &text).unwrap_or_else(|e| panic!("{e}"));
    let graph = Graph::build(&pipeline, &default_registry(), &Fingerprints::default()).unwrap_or_else(|e| panic!("{e}"));
    let dir = tempfile::tempdir().expect("temp dir");
    let (one, one_out, _) = run(&graph, &dir.path().join("one"), jobs, false);
    let (lent, lent_out, shares) = run(&graph, &dir.path().join("lent"), jobs, true);
    for (id, files) in &one_out {
        assert!(files == &lent_out[id], "{id}: the threaded run wrote other bytes");
    }
    let files: usize = one_out.values().map(|f| f.len()).sum();
    println!("{name} on {jobs} cores: one thread per stage {one:.2} s, idle cores lent {lent:.2} s: {:.2}× faster", one / lent);
    println!("every output byte-identical ({} stages, {files} files)", one_out.len());
    println!("threaded run, per stage: seconds, sequential share (time on one thread outside the split passes)");
    for (id, (secs, share)) in &shares {
        let share = share.map(|s| format!("{:.0} %", 100.0 * s)).unwrap_or_else(|| "-".into());
        println!("  {id:<60} {secs:>9.2} s  {share:>5}");
    }
}
