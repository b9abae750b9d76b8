//! Which code keys which stage, through the library on the paper's benchmarks: dispatch
//! edits and new learner files re-key nothing, a learner edit re-keys that learner's stages
//! only, the P/F measures and report code key no stage, dependency versions key the stages of the
//! components that use them, and random streams never depend on code.

use arlpipe::pipeline::{Fingerprints, Graph, Pipeline, StageKey, StreamKey, default_registry};
use std::collections::BTreeMap;

const PAPER: &str = "name: keys\n\
benchmarks: [lf, po, rp]\n\
seeds: [1]\n\
defaults: {tasks: 2, task_steps: 100, eval_episodes: 2}\n\
methods:\n  \
  arl:\n    kind: arl\n    params: {babble_steps: 50}\n  \
  ddqn-er:\n    kind: ddqn\n    params: {replay: er, M: 1000}\n  \
  dqn:\n    kind: dqn\n  \
  sft:\n    kind: sft\n\
reports:\n  - {kind: summary_table, metrics: [P, F]}\n";

/// (run id without `@key`, kind, method kind) → (key, stream) of every stage.
fn keys(fp: &Fingerprints) -> BTreeMap<String, (String, Option<String>, StageKey, StreamKey)> {
    let p = Pipeline::parse("keys.yaml", PAPER).unwrap();
    let g = Graph::build(&p, &default_registry(), fp).unwrap();
    g.stages
        .iter()
        .map(|s| {
            let id = s.run_id.split('@').next().unwrap().to_string();
            (id, (s.kind.name().to_string(), s.method_kind.clone(), s.key, s.stream))
        })
        .collect()
}

/// The run ids whose key differs between `fp` and this build's own fingerprints; asserts
/// that no stream differs.
fn rekeyed(fp: &Fingerprints) -> Vec<(String, String, Option<String>)> {
    let (a, b) = (keys(&Fingerprints::default()), keys(fp));
    assert_eq!(a.len(), b.len());
    let mut out = Vec::new();
    for (id, (kind, mk, key, stream)) in &a {
        let (_, _, key2, stream2) = &b[id];
        assert_eq!(stream, stream2, "{id}: a code change moved the random stream");
        if key != key2 {
            out.push((id.clone(), kind.clone(), mk.clone()));
        }
    }
    out
}

#[test]
fn a_new_learner_file_and_dispatch_edits_rekey_nothing() {
    let mut fp = Fingerprints::default();
    fp.set_file("src/learn/ppo.rs", "a-new-learner");
    for dispatch in ["src/learn/config.rs", "src/learn/mod.rs", "src/pipeline/registry.rs", "src/protocol/mod.rs", "src/cli/mod.rs"] {
        fp.set_file(dispatch, "edited");
    }
    assert_eq!(rekeyed(&fp), vec![]);
}

#[test]
fn a_learner_edit_rekeys_that_learners_stages_only() {
    let mut fp = Fingerprints::default();
    fp.set_file("src/learn/gmm/mod.rs", "edited");
    let changed = rekeyed(&fp);
    assert!(!changed.is_empty());
    for (id, kind, mk) in &changed {
        assert!(mk.as_deref() == Some("arl") && kind != "babble", "{id} re-keyed by an ARL edit");
    }
    // Every ARL init, train and eval stage: 3 benchmarks × (1 + 2 + 3).
    assert_eq!(changed.len(), 3 * 6);
    let mut fp = Fingerprints::default();
    fp.set_file("src/learn/dqn.rs", "edited");
    for (id, kind, mk) in rekeyed(&fp) {
        assert!(matches!(mk.as_deref(), Some("dqn" | "ddqn" | "sft")) && kind != "babble", "{id} re-keyed by a DQN edit");
    }
}

#[test]
fn editing_the_measures_or_the_report_fonts_reruns_no_stage() {
    // Reports are rendered from the cache after every run; no stage computes with them.
    for file in ["src/protocol/measures.rs", "src/report/fonts/DejaVuSans.ttf", "src/report/pnm.rs"] {
        let mut fp = Fingerprints::default();
        fp.set_file(file, "edited");
        assert_eq!(rekeyed(&fp), vec![], "{file}");
    }
}

#[test]
fn dependency_versions_rekey_the_stages_of_the_components_that_use_them() {
    let all = keys(&Fingerprints::default());
    let compute = all.len();
    // The physics engine: every stage that simulates (all computing stages).
    let mut fp = Fingerprints::default();
    fp.set_crate("rapier3d", "0.99.0");
    let changed = rekeyed(&fp);
    assert_eq!(changed.len(), compute);
    // Crates no component names but the named ones link: `wide` (SIMD, under simba under
    // nalgebra under rapier3d) and the BLAS kernel under nalgebra key every stage that
    // simulates (issue 25: `cargo install` compiled wide 1.8.0 and no key said so).
    for (linked, version) in [("wide", "9.0.0"), ("simba", "0.99.0"), ("matrixmultiply", "0.4.0")] {
        let mut fp = Fingerprints::default();
        fp.set_crate(linked, version);
        assert_eq!(rekeyed(&fp).len(), compute, "{linked}");
    }
    // A crate only the front end or the reports link re-keys nothing.
    for unlinked in ["indicatif", "clap", "plotters", "krilla"] {
        let mut fp = Fingerprints::default();
        fp.set_crate(unlinked, "9.9.9");
        assert_eq!(rekeyed(&fp), vec![], "{unlinked}");
    }
}

/// The version of `name` in the source tree's Cargo.lock, read here independently of build.rs.
fn lock_version(name: &str) -> String {
    let lock = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.lock")).unwrap();
    let versions: Vec<&str> = lock
        .split("[[package]]")
        .filter(|p| p.contains(&format!("\nname = \"{name}\"\n")))
        .filter_map(|p| p.lines().find_map(|l| l.strip_prefix("version = ")))
        .map(|v| v.trim_matches('"'))
        .collect();
    assert!(!versions.is_empty(), "{name} not in Cargo.lock");
    versions.join("+")
}

/// Issue 25: a key record lists every crate the stage's code links, by the lock's dependency
/// graph, with the lock's version: `wide` and `simba` (under rapier3d's nalgebra) were keyed
/// nowhere.
#[test]
fn every_stage_records_the_crates_its_code_links_with_the_locks_versions() {
    let p = Pipeline::parse("keys.yaml", PAPER).unwrap();
    let g = Graph::build(&p, &default_registry(), &Fingerprints::default()).unwrap();
    for s in &g.stages {
        let crates = &s.record.crates;
        for c in ["rapier3d", "parry3d", "rand_chacha", "polars", "nalgebra", "simba", "wide", "matrixmultiply", "safetensors", "zstd"] {
            assert_eq!(crates.get(c), Some(&lock_version(c)), "{}: {c}", s.run_id);
        }
        // glam has four versions in the lock: the ones rapier3d links, each the lock's.
        let glam = crates.get("glam").unwrap_or_else(|| panic!("{}: glam", s.run_id));
        assert!(glam.split('+').all(|v| lock_version("glam").split('+').any(|l| l == v)), "{glam}");
        assert!(!crates.contains_key("plotters"), "{}: the report's crates key no stage", s.run_id);
        assert!(!crates.contains_key("clap"), "{}: the front end's crates key no stage", s.run_id);
        assert!(s.record.code.keys().all(|f| !f.starts_with("src/pipeline/") && !f.starts_with("src/cli/")), "{}", s.run_id);
    }
}

fn run_ids(text: &str) -> Vec<String> {
    let p = Pipeline::parse("ids.yaml", text).unwrap();
    let g = Graph::build(&p, &default_registry(), &Fingerprints::default()).unwrap();
    g.stages.iter().map(|s| s.run_id.split('@').next().unwrap().to_string()).collect()
}

/// Issue 25: `M: 5000` (the default) and `M: 2000` outside any grid gave both chains the run
/// id `po/seed1/ddqn-er/train2`. A run at the defaults keeps its plain ids; one that differs
/// anywhere but its grid (method, benchmark, task steps, episodes) carries a tag; the number
/// of tasks changes no id of the stages both runs have.
#[test]
fn run_ids_differ_for_different_configurations_and_stay_plain_at_the_defaults() {
    let pipeline = |params: &str, defaults: &str, bench: &str| {
        format!(
            "name: ids\nbenchmarks: [po]\nseeds: [1]\ndefaults: {{{defaults}}}\n{bench}methods:\n  ddqn-er:\n    kind: ddqn\n    params: {{{params}}}\nreports: []\n"
        )
    };
    let default = run_ids(&pipeline("replay: er, M: 5000", "tasks: 2", ""));
    assert!(default.contains(&"po/seed1/ddqn-er/train2".to_string()), "{default:?}");
    assert!(default.contains(&"po/seed1/ddqn-er/train2/eval1".to_string()), "{default:?}");
    let others = [
        run_ids(&pipeline("replay: er, M: 2000", "tasks: 2", "")),
        run_ids(&pipeline("replay: er, M: 5000", "tasks: 2, task_steps: 1000", "")),
        run_ids(&pipeline("replay: er, M: 5000", "tasks: 2, eval_episodes: 10", "")),
        run_ids(&pipeline("replay: er, M: 5000", "tasks: 2", "bench: {po: {supersample: 3}}\n")),
    ];
    let mut seen = std::collections::BTreeSet::new();
    for ids in &others {
        let train2 = ids.iter().find(|id| id.ends_with("/train2")).unwrap();
        assert!(train2.starts_with("po/seed1/ddqn-er~"), "{train2}");
        assert!(!default.contains(train2), "{train2} is also the default run's id");
        assert!(seen.insert(train2.clone()), "{train2} names two configurations");
    }
    // Naming a default changes nothing: PO's supersample is 2.
    assert_eq!(run_ids(&pipeline("replay: er, M: 5000", "tasks: 2", "bench: {po: {supersample: 2}}\n")), default);
    let longer = run_ids(&pipeline("replay: er, M: 5000", "tasks: 3", ""));
    assert!(default.iter().all(|id| longer.contains(id)), "tasks: 3 renamed a stage of tasks: 2");
}

/// Issue 25: a train stage's `tasks` is the benchmark's number of tasks whatever the run's,
/// which is what the paper's 4-task runs keyed, so their random streams did not move when
/// the run's count left the key.
#[test]
fn a_train_stage_keys_the_benchmarks_task_count_not_the_runs() {
    let p = Pipeline::parse("keys.yaml", PAPER).unwrap();
    assert_eq!(p.defaults.tasks, 2);
    let g = Graph::build(&p, &default_registry(), &Fingerprints::default()).unwrap();
    let trains: Vec<_> = g.stages.iter().filter(|s| s.kind.name() == "train").collect();
    assert!(!trains.is_empty());
    for s in trains {
        assert_eq!(s.record.params["tasks"], serde_json::json!(4), "{}", s.run_id);
    }
}

#[test]
fn display_labels_of_methods_and_benchmarks_rekey_no_stage_and_reach_the_report() {
    let fp = Fingerprints::default();
    let stage_keys = |text: &str| -> Vec<(String, StageKey)> {
        let p = Pipeline::parse("keys.yaml", text).unwrap();
        Graph::build(&p, &default_registry(), &fp).unwrap().stages.iter().map(|s| (s.run_id.clone(), s.key)).collect()
    };
    let labelled = PAPER
        .replace("    kind: arl\n", "    kind: arl\n    label: \"ARL (ours)\"\n")
        .replace("    kind: ddqn\n", "    kind: ddqn\n    label: DDQN+ER\n")
        .replace("methods:\n", "bench: {po: {label: Pushing objects, supersample: 2}, lf: {label: Line following}}\nmethods:\n");
    let supersampled = PAPER.replace("methods:\n", "bench: {po: {supersample: 2}}\nmethods:\n");
    assert_eq!(stage_keys(&labelled), stage_keys(&supersampled), "a label changed a stage key or run id");
    let p = Pipeline::parse("keys.yaml", &labelled).unwrap();
    assert_eq!(p.labels.method("arl"), "ARL (ours)");
    assert_eq!(p.labels.method("ddqn-er"), "DDQN+ER");
    assert_eq!(p.labels.method("sft"), "sft", "a method without a label shows its name");
    assert_eq!(p.labels.benchmark("po"), "Pushing objects");
    assert_eq!(p.labels.benchmark("rp"), "rp");
    let bad = PAPER.replace("    kind: sft\n", "    kind: sft\n    label: \"\"\n");
    let err = Pipeline::parse("keys.yaml", &bad).unwrap_err().to_string();
    assert!(err.contains("keys.yaml:") && err.contains("methods.sft.label"), "{err}");
}

#[test]
fn a_stage_kinds_own_file_rekeys_that_kind_and_what_reads_it_and_a_new_kind_or_the_dispatch_nothing() {
    // A key holds its inputs' keys, so an edit re-keys that kind's stages and those downstream
    // of them, never a kind upstream (babble → init → train → eval).
    let flow = ["babble", "init", "train", "eval"];
    for (i, kind) in flow.iter().enumerate() {
        let mut fp = Fingerprints::default();
        fp.set_file(&format!("src/protocol/stages/{kind}.rs"), "edited");
        let changed = rekeyed(&fp);
        let upstream: Vec<_> = changed.iter().filter(|(_, k, _)| flow[..i].contains(&k.as_str())).collect();
        assert!(upstream.is_empty(), "{kind}.rs re-keyed stages upstream of it: {upstream:?}");
        let of_kind = keys(&Fingerprints::default()).values().filter(|v| v.0 == *kind).count();
        assert_eq!(changed.iter().filter(|(_, k, _)| k == kind).count(), of_kind, "{kind}.rs: every {kind} stage");
    }
    let mut fp = Fingerprints::default();
    fp.set_file("src/protocol/stages/eval.rs", "edited");
    assert!(rekeyed(&fp).iter().all(|(_, k, _)| k == "eval"), "an eval edit re-keys eval stages only");
    // A new stage kind's file and the runner's dispatch key no existing stage; the shared
    // stage code keys them all.
    let mut fp = Fingerprints::default();
    fp.set_file("src/protocol/stages/baseline.rs", "a-new-kind");
    fp.set_file("src/protocol/paper_stages.rs", "edited");
    fp.set_file("src/protocol/stages/mod.rs", "edited");
    assert_eq!(rekeyed(&fp), vec![]);
    let mut fp = Fingerprints::default();
    fp.set_file("src/protocol/stages/files.rs", "edited");
    assert_eq!(rekeyed(&fp).len(), keys(&Fingerprints::default()).len());
}

/// `eval_initial` (FWT's column n = 0) adds an eval of the initial agent per task and chain,
/// and re-keys no stage of the pipeline without it.
#[test]
fn evaluating_the_initial_agent_adds_stages_and_rekeys_none() {
    let build = |text: &str| {
        let p = Pipeline::parse("keys.yaml", text).unwrap();
        let g = Graph::build(&p, &default_registry(), &Fingerprints::default()).unwrap();
        g.stages.iter().map(|s| (s.run_id.clone(), s.key)).collect::<BTreeMap<String, StageKey>>()
    };
    let plain = build(PAPER);
    let with = build(&PAPER.replace("eval_episodes: 2}", "eval_episodes: 2, eval_initial: true}"));
    for (id, key) in &plain {
        assert_eq!(with.get(id), Some(key), "{id} re-keyed or gone");
    }
    let added: Vec<&String> = with.keys().filter(|id| !plain.contains_key(*id)).collect();
    // 3 benchmarks × 4 methods × 4 tasks of each benchmark
    assert_eq!(added.len(), 3 * 4 * 4, "{added:?}");
    assert!(added.iter().all(|id| id.contains("/init/eval")), "{added:?}");
}
