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
    fp.set_file("src/learn/gmm.rs", "edited");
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
    // The BLAS kernel: every stage that runs a learner; babbling does not.
    let mut fp = Fingerprints::default();
    fp.set_crate("matrixmultiply", "0.4.0");
    let changed = rekeyed(&fp);
    assert!(changed.iter().all(|(_, k, _)| k != "babble"), "{changed:?}");
    let learners = all.values().filter(|(k, ..)| k == "init" || k == "train" || k == "eval").count();
    assert_eq!(changed.len(), learners);
    // A crate no component names re-keys nothing.
    let mut fp = Fingerprints::default();
    fp.set_crate("indicatif", "9.9.9");
    assert_eq!(rekeyed(&fp), vec![]);
}

#[test]
fn every_stage_records_the_crates_its_code_uses() {
    let p = Pipeline::parse("keys.yaml", PAPER).unwrap();
    let g = Graph::build(&p, &default_registry(), &Fingerprints::default()).unwrap();
    for s in &g.stages {
        let crates = &s.record.crates;
        for c in ["rapier3d", "parry3d", "rand_chacha", "polars"] {
            assert!(crates.contains_key(c), "{}: {c} missing", s.run_id);
        }
        assert_eq!(crates.contains_key("matrixmultiply"), s.kind.name() != "babble", "{}", s.run_id);
        assert!(!crates.contains_key("plotters"), "{}: the report's crates key no stage", s.run_id);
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
        run_ids(&pipeline("replay: er, M: 5000", "tasks: 2", "bench: {po: {supersample: 2}}\n")),
    ];
    let mut seen = std::collections::BTreeSet::new();
    for ids in &others {
        let train2 = ids.iter().find(|id| id.ends_with("/train2")).unwrap();
        assert!(train2.starts_with("po/seed1/ddqn-er~"), "{train2}");
        assert!(!default.contains(train2), "{train2} is also the default run's id");
        assert!(seen.insert(train2.clone()), "{train2} names two configurations");
    }
    let longer = run_ids(&pipeline("replay: er, M: 5000", "tasks: 3", ""));
    assert!(default.iter().all(|id| longer.contains(id)), "tasks: 3 renamed a stage of tasks: 2");
}
