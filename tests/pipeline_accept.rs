//! `arlpipe accept` through the binary with the toy benchmark: a pure code change is
//! accepted after re-running only a sample and the next run runs nothing; a change that
//! alters a result is refused and leaves the cache untouched.

mod common;

use common::*;

const EDIT: (&str, &str) = ("ARLPIPE_FINGERPRINT_OVERRIDE", "src/pipeline/toy/max.rs=edited");

#[test]
fn a_pure_edit_is_accepted_after_rerunning_only_the_sample_and_the_next_run_runs_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let log = dir.path().join("log");
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 0));
    let logged = ("ARLPIPE_TOY_LOG", log.to_str().unwrap());
    assert_eq!(arlpipe(&cache, &["run", &file], &[logged]).code, 0);
    let before = published(&cache);
    // The edit re-keys `max`'s 20 stages, and plan says accept can carry every one over.
    let plan = plan_json(&cache, &file, &[EDIT]);
    let to_run: Vec<&serde_json::Value> = plan.iter().filter(|r| r["state"] == "to run").collect();
    assert_eq!(to_run.len(), 20);
    assert!(to_run.iter().all(|r| r["accept_from"].is_string()), "{to_run:?}");
    let text = arlpipe(&cache, &["plan", &file], &[EDIT]);
    assert!(text.stdout.contains("20 of those to run acceptable from older code"), "{}", text.stdout);

    let accepted = arlpipe(&cache, &["accept", &file], &[EDIT, logged]);
    assert_eq!(accepted.code, 0, "{}{}", accepted.stdout, accepted.stderr);
    assert!(accepted.stdout.contains("accepted 20 stages (verified 3"), "{}", accepted.stdout);
    // One init, one train and one eval of `max` re-ran (one per kind × benchmark × method).
    assert_eq!(log_lines(&log).len(), TOY_STAGES + 3);
    assert!(temp_entries(&cache).is_empty(), "verification left temp dirs");

    let run = arlpipe(&cache, &["run", &file], &[EDIT, logged]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("0 to run"), "{}", run.stdout);
    assert_eq!(log_lines(&log).len(), TOY_STAGES + 3, "the run after accept computed something");

    // The old entries are still there, and every new one holds the same outputs as the entry
    // it came from, with a manifest that says so.
    let after = published(&cache);
    assert_eq!(after.len(), before.len() + 20);
    let plan = plan_json(&cache, &file, &[EDIT]);
    let eval = plan.iter().find(|r| arlpipe::pipeline::matches_run_id("toy/seed2/max/train3/eval2", r["run_id"].as_str().unwrap())).unwrap();
    let key = eval["key"].as_str().unwrap();
    let shown = arlpipe(&cache, &["show", key, "--json"], &[]);
    let m: serde_json::Value = serde_json::from_str(&shown.stdout).unwrap();
    let from = m["accepted"]["from"].as_str().unwrap();
    assert_ne!(from, key);
    assert_eq!(m["accepted"]["verified"].as_array().unwrap().len(), 3);
    let old_outputs = &before.iter().find(|(k, _)| k == from).unwrap().1;
    assert_eq!(&m["outputs"], old_outputs);
    // Nothing left to accept.
    let again = arlpipe(&cache, &["accept", &file], &[EDIT]);
    assert_eq!(again.code, 0);
    assert!(again.stdout.contains("nothing to do"), "{}", again.stdout);
}

#[test]
fn an_edit_that_changes_a_result_is_refused_and_the_cache_is_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 0));
    assert_eq!(arlpipe(&cache, &["run", &file], &[]).code, 0);
    let before = published(&cache);
    let refused = arlpipe(&cache, &["accept", &file, "--sample", "2"], &[EDIT, ("ARLPIPE_TOY_PERTURB", "toy_max")]);
    assert_eq!(refused.code, 1, "{}{}", refused.stdout, refused.stderr);
    assert!(refused.stderr.contains("refused: toy/seed"), "{}", refused.stderr);
    assert!(refused.stderr.contains("/max~04bf27/train"), "the train stage differs: {}", refused.stderr);
    assert!(refused.stderr.contains("output agent.json differs"), "{}", refused.stderr);
    assert!(refused.stderr.contains("nothing was accepted"), "{}", refused.stderr);
    assert_eq!(published(&cache), before, "a refused accept changed the cache");
    assert!(temp_entries(&cache).is_empty());
    // A pattern that selects only `sum` stages finds nothing to accept under this edit.
    let sum = arlpipe(&cache, &["accept", &file, "toy/*/sum*"], &[EDIT]);
    assert_eq!(sum.code, 0, "{}", sum.stderr);
    assert!(sum.stdout.contains("nothing to do"), "{}", sum.stdout);
}
