//! The engine's summaries through the library, in one process (no binary): a run on the toy
//! benchmark, then `status`, `gc` and `accept` as the CLI calls them.

use arlpipe::pipeline::accept;
use arlpipe::pipeline::exec::{Executor, Job, LocalExecutor, Outcome};
use arlpipe::pipeline::{
    Fingerprints, Graph, Pipeline, PlanOptions, StageState, Store, apply_gc, classify, default_registry, plan_gc, status,
};
use std::collections::BTreeSet;
use std::time::Duration;

fn toy(lr2: &str, fail_task: u32) -> Pipeline {
    let text = format!(
        "name: inproc\nbenchmarks: [toy]\nseeds: [1]\ndefaults: {{tasks: 2, task_steps: 10, eval_episodes: 2}}\n\
         bench: {{toy: {{fail_task: {fail_task}}}}}\n\
         methods:\n  sum:\n    kind: toy_sum\n    grid: {{lr: [0.1, {lr2}]}}\n  max:\n    kind: toy_max\n"
    );
    Pipeline::parse("inproc.yaml", &text).unwrap()
}

fn opts() -> PlanOptions {
    PlanOptions { verify: true, reasons: false, force: BTreeSet::new(), lease_ttl: Duration::from_secs(30) }
}

/// Runs every stage of `graph` that is not cached; returns the outcomes.
fn run(graph: &Graph, store: &Store) -> Vec<Outcome> {
    let registry = default_registry();
    let states = classify(graph, store, &opts());
    let todo: Vec<usize> = (0..states.len()).filter(|&i| states[i] != StageState::Cached).collect();
    let force = BTreeSet::new();
    let job = Job { graph, store, registry: &registry, todo: &todo, force: &force, lease_ttl: Duration::from_secs(30) };
    LocalExecutor { jobs: 2, keep_going: true, progress: false, lend_cores: true, interrupt: None }.execute(&job).unwrap().outcomes
}

#[test]
fn status_counts_cached_failed_and_missing_stages_by_kind() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("cache")).unwrap();
    let graph = Graph::build(&toy("0.2", 2), &default_registry(), &Fingerprints::default()).unwrap();
    let outcomes = run(&graph, &store);
    assert_eq!(outcomes.iter().filter(|o| matches!(o, Outcome::Failed(_))).count(), 3, "train2 of 3 chains");
    let st = status(&graph, &store, &classify(&graph, &store, &opts()), None);
    let train = st.by_kind["train"];
    assert_eq!((train.cached, train.failed, train.missing), (3, 3, 0));
    let eval = st.by_kind["eval"];
    assert_eq!((eval.cached, eval.missing), (3, 6), "evals of task 1 ran; those after train2 did not");
    assert_eq!(st.failures.len(), 3);
    assert!(st.failures.iter().all(|f| f.contains("toy: training task 2 fails")), "{:?}", st.failures);
}

#[test]
fn gc_plans_what_no_kept_pipeline_reaches_and_counts_what_other_pipelines_lose() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("cache")).unwrap();
    let registry = default_registry();
    let (a, b) = (
        Graph::build(&toy("0.2", 0), &registry, &Fingerprints::default()).unwrap(),
        Graph::build(&toy("0.3", 0), &registry, &Fingerprints::default()).unwrap(),
    );
    run(&a, &store);
    run(&b, &store);
    let keys = |g: &Graph| g.stages.iter().map(|s| s.key).collect::<BTreeSet<_>>();
    let plan = plan_gc(&store, &keys(&a), &[("b.yaml".to_string(), keys(&b))]);
    // b's lr = 0.3 chain: init, 2 trains, 3 evals.
    assert_eq!(plan.remove.len(), 6);
    assert_eq!(plan.of_others["b.yaml"], 6);
    assert!(plan.remove.iter().all(|e| e.run_id.contains("lr=0.3") && e.bytes > 0));
    apply_gc(&store, &plan).unwrap();
    assert_eq!(store.keys().len(), keys(&a).len());
    assert!(plan_gc(&store, &keys(&a), &[]).remove.is_empty());
}

#[test]
fn accept_carries_a_pure_change_over_and_refuses_nothing_else() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("cache")).unwrap();
    let registry = default_registry();
    let old = Graph::build(&toy("0.2", 0), &registry, &Fingerprints::default()).unwrap();
    run(&old, &store);
    let mut fp = Fingerprints::default();
    fp.set_file("src/pipeline/toy/sum.rs", "a refactor");
    let new = Graph::build(&toy("0.2", 0), &registry, &fp).unwrap();
    let cands = accept::candidates(&new, &store, None, true);
    assert_eq!(cands.len(), 2 * 6, "both sum chains");
    let sampled = accept::sample(&new, &store, &cands, 1).unwrap();
    let report = accept::accept(&new, &store, &registry, &cands, &sampled, 2, &|_, _| {}).unwrap();
    assert_eq!((report.accepted, report.verified.len()), (12, 3));
    assert!(classify(&new, &store, &opts()).iter().all(|s| *s == StageState::Cached));
    assert!(accept::candidates(&new, &store, None, true).is_empty());
}

/// The toy pipeline's graph on an empty cache (the folder lives as long as the first value).
fn cold_toy() -> (tempfile::TempDir, Store, Graph) {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("cache")).unwrap();
    let graph = Graph::build(&toy("0.2", 0), &default_registry(), &Fingerprints::default()).unwrap();
    (dir, store, graph)
}

/// On a cold cache one stage of each kind without history starts before the longest path,
/// once per kind; a kind with history is not probed.
#[test]
fn a_stage_of_each_kind_without_history_starts_first_once() {
    use arlpipe::pipeline::exec::schedule::{Durations, pop_next, remaining_paths};
    let (_dir, store, graph) = cold_toy();
    let todo: Vec<usize> = (0..graph.stages.len()).collect();
    let find = |pat: &str| todo.iter().copied().filter(|&i| graph.stages[i].run_id.contains(pat)).collect::<Vec<_>>();
    let (train1, train2) = (find("train1@"), find("train2@"));
    let evals: Vec<usize> = todo.iter().copied().filter(|&i| graph.stages[i].kind.name() == "eval").collect();
    assert!(train1.len() >= 2 && evals.len() >= 2, "{} trains, {} evals", train1.len(), evals.len());
    let cold = Durations::from_store(&graph, &store, &todo);
    let path = remaining_paths(&graph, &graph.dependents(), &todo, &cold);
    let mut probed = BTreeSet::new();
    let mut ready = vec![evals[0], train1[0], train1[1]];
    // the train kind's probe (the longest path of the unknown kinds), then the eval kind's
    // although the other train1 has more work after it, then the longest path
    assert_eq!(pop_next(&mut ready, &path, &graph, &cold, &mut probed), Some(train1[0]));
    assert_eq!(pop_next(&mut ready, &path, &graph, &cold, &mut probed), Some(evals[0]));
    assert_eq!(pop_next(&mut ready, &path, &graph, &cold, &mut probed), Some(train1[1]));
    // with trains known and evaluations not, the evaluation goes first
    let mut trains_known = Durations::default();
    trains_known.add(&graph, train2[0], 5.0);
    let path = remaining_paths(&graph, &graph.dependents(), &todo, &trains_known);
    let mut ready = vec![train1[0], evals[1]];
    assert_eq!(pop_next(&mut ready, &path, &graph, &trains_known, &mut BTreeSet::new()), Some(evals[1]));
    // with both known, nothing is probed: the longest path first
    let mut both_known = trains_known.clone();
    both_known.add(&graph, evals[0], 0.1);
    let path = remaining_paths(&graph, &graph.dependents(), &todo, &both_known);
    let mut ready = vec![evals[1], train1[0]];
    assert_eq!(pop_next(&mut ready, &path, &graph, &both_known, &mut BTreeSet::new()), Some(train1[0]));
}

#[test]
fn the_schedule_starts_the_longest_remaining_path_first_and_plan_estimates_its_wall_time() {
    use arlpipe::pipeline::exec::schedule::{Durations, estimate_wall, pop_next, remaining_paths};
    let (_dir, store, graph) = cold_toy();
    let todo: Vec<usize> = (0..graph.stages.len()).collect();
    // 1 babble + 3 chains × (init, train1, train2, 3 evals); nothing has run: 1 s each
    assert_eq!(todo.len(), 19);
    let d = Durations::from_store(&graph, &store, &todo);
    assert!(d.is_empty());
    let path = remaining_paths(&graph, &graph.dependents(), &todo, &d);
    let kind_of = |i: usize| graph.stages[i].kind.name();
    let babble = todo.iter().copied().find(|&i| kind_of(i) == "babble").unwrap();
    // babble → init → train1 → train2 → eval
    assert_eq!(path[&babble], 5.0);
    let eval = todo.iter().copied().find(|&i| kind_of(i) == "eval").unwrap();
    assert_eq!(path[&eval], 1.0);
    // of a ready train1 and an eval, once both kinds were probed, the train (more work
    // after it) goes first
    let train1 = todo.iter().copied().find(|&i| graph.stages[i].run_id.contains("train1@")).unwrap();
    let mut ready = vec![eval, train1];
    let mut probed = BTreeSet::from(["eval", "train"]);
    assert_eq!(pop_next(&mut ready, &path, &graph, &d, &mut probed), Some(train1));
    let one = estimate_wall(&graph, &todo, &d, 1, true);
    assert_eq!((one.seconds, one.cpu_seconds), (19.0, 19.0));
    assert_eq!(estimate_wall(&graph, &todo, &d, 64, true).seconds, 5.0);
    // Threads: one chain's stages, half of each split over lent cores. Alone on 4 cores a
    // stage of 1 s takes 0.5 + 0.5 / 4 s (less where an eval runs beside a train and they
    // share the cores); one thread per stage lends none.
    let mut d_threads = d.clone();
    for &i in &todo {
        d_threads.add_sequential_share(&graph, i, 0.5);
    }
    let one_chain: Vec<usize> = todo.iter().copied().filter(|&i| kind_of(i) == "babble" || graph.stages[i].run_id.contains("/max~")).collect();
    let lent = estimate_wall(&graph, &one_chain, &d_threads, 4, true).seconds;
    let alone = estimate_wall(&graph, &one_chain, &d_threads, 4, false).seconds;
    assert!(lent >= alone * 0.625 - 1e-9 && lent < alone * 0.8, "one chain on 4 lent cores: {lent} s, on one thread per stage {alone} s");
    assert_eq!(estimate_wall(&graph, &one_chain, &d, 4, true).seconds, alone, "no measured share: no speed-up");
    // after a run, the estimates come from the stages' own classes
    run(&graph, &store);
    let d = Durations::from_store(&graph, &store, &[]);
    let (secs, known) = d.estimate(&graph, train1);
    assert!(known && (0.0..10.0).contains(&secs), "{secs}");
    assert!(estimate_wall(&graph, &todo, &d, 2, true).unknown_classes.is_empty());
    // every computed stage records its on-CPU time beside its wall time
    for s in &graph.stages {
        let t = store.manifest(&s.key).unwrap().unwrap().timing;
        let cpu = t.cpu_seconds.expect("cpu_seconds recorded");
        assert!(cpu >= 0.0 && cpu <= t.seconds + 0.01, "{}: {cpu} s on a CPU in {} s", s.run_id, t.seconds);
    }
}

/// The run orchestration as a library call (what `arlpipe run` and a binding call): a first
/// run computes every stage and writes the reports, a second finds all cached, `only`
/// limits a run to the stages named and their inputs, and a failing stage is in the summary
/// and in `check`'s error.
#[test]
fn a_session_runs_a_pipeline_file_into_its_cache_and_reports() {
    use arlpipe::pipeline::{PipelineError, Quiet, RunOptions, Session};
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("inproc.yaml");
    let text = "name: inproc\nbenchmarks: [toy]\nseeds: [1, 2]\ndefaults: {tasks: 2, task_steps: 10, eval_episodes: 2}\n\
                methods:\n  sum: {kind: toy_sum}\nreports:\n  - {kind: summary_table}\n";
    std::fs::write(&file, text).unwrap();
    let session = Session::new(dir.path().join("cache"), dir.path().join("reports"));
    let mut only = RunOptions::local(2);
    only.only = vec!["toy/seed1*/*".into()];
    let first = session.run_file(&file, &[], &only, &Quiet).unwrap();
    assert_eq!(first.planned.cached, 0);
    assert!(first.computed > 0 && first.computed < first.planned.stages, "only seed 1's stages: {first:?}");
    let all = session.run_file(&file, &[], &RunOptions::local(2), &Quiet).unwrap();
    assert_eq!(all.planned.cached, first.computed, "{all:?}");
    assert_eq!(all.computed, all.planned.stages - first.computed);
    all.check().unwrap();
    let reports = all.reports.expect("the pipeline has a report");
    assert!(reports.files.last().unwrap().ends_with("report.pdf"), "{:?}", reports.files);
    let again = session.run_file(&file, &[], &RunOptions::local(2), &Quiet).unwrap();
    assert_eq!((again.planned.cached, again.computed), (again.planned.stages, 0));

    std::fs::write(&file, text.replace("eval_episodes: 2}", "eval_episodes: 2}\nbench: {toy: {fail_task: 2}}")).unwrap();
    let failing = session.run_file(&file, &[], &RunOptions::local(1), &Quiet).unwrap();
    assert!(!failing.failed.is_empty(), "{failing:?}");
    assert!(matches!(failing.check(), Err(PipelineError::StagesFailed { first: Some(f), .. }) if f.contains("training task 2 fails")));
}

/// A pipeline of one benchmark on a cache that ran another: its classes have no stage of
/// their own, so the estimates come from the same kind and method on the other benchmark
/// (scaled through the work), not from a 1 s guess per stage.
#[test]
fn a_benchmark_never_run_is_estimated_from_the_same_kind_and_method_on_another() {
    use arlpipe::pipeline::exec::schedule::{Durations, estimate_wall};
    let text = |b: &str| {
        format!(
            "name: other-bench\nbenchmarks: [{b}]\nseeds: [1]\ndefaults: {{tasks: 1, task_steps: 40, eval_episodes: 1}}\n\
             methods:\n  er:\n    kind: ddqn\n    params: {{replay: er, M: 50, batch: 4, warmup: 4, hidden: [8]}}\n"
        )
    };
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(dir.path()).unwrap();
    let po = Graph::build(&Pipeline::parse("po.yaml", &text("po")).unwrap(), &default_registry(), &Fingerprints::default()).unwrap();
    run(&po, &store);
    let rp = Graph::build(&Pipeline::parse("rp.yaml", &text("rp")).unwrap(), &default_registry(), &Fingerprints::default()).unwrap();
    let todo: Vec<usize> = (0..rp.stages.len()).collect();
    let d = Durations::from_store(&rp, &store, &todo);
    assert!(!d.is_empty(), "PO's stages count for RP's classes");
    let e = estimate_wall(&rp, &todo, &d, 1, true);
    assert!(e.unmeasured.is_empty(), "every class has its kind and method measured on PO: {:?}", e.unmeasured);
    assert!(!e.unknown_classes.is_empty(), "…and says that it comes from another benchmark");
}
