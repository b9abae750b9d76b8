//! End to end through the binary on a temp cache with the toy benchmark: what is cached,
//! what re-runs after an edit, corruption, `--force`, failures, `why`, `show` and `gc`.

mod common;

use arlpipe::pipeline::matches_run_id;
use common::*;

#[test]
fn second_run_of_an_unchanged_pipeline_runs_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let log = dir.path().join("log");
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 0));
    let env = [("ARLPIPE_TOY_LOG", log.to_str().unwrap())];
    let first = arlpipe(&cache, &["run", &file], &env);
    assert_eq!(first.code, 0, "{}", first.stderr);
    assert_eq!(log_lines(&log).len(), TOY_STAGES);
    assert!(first.stdout.contains(&format!("computed {TOY_STAGES},")), "{}", first.stdout);
    let second = arlpipe(&cache, &["run", &file], &env);
    assert_eq!(second.code, 0, "{}", second.stderr);
    assert!(second.stdout.contains(&format!("{TOY_STAGES} cached, 0 to run")), "{}", second.stdout);
    assert_eq!(log_lines(&log).len(), TOY_STAGES, "the second run executed stages");
    let plan = plan_json(&cache, &file, &[]);
    assert!(plan.iter().all(|r| r["state"] == "cached" || r["state"] == "report"));
}

#[test]
fn one_grid_value_changed_runs_only_the_stages_that_depend_on_it() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let log = dir.path().join("log");
    let env = [("ARLPIPE_TOY_LOG", log.to_str().unwrap())];
    let a = write(dir.path(), "a.yaml", &toy_yaml("0.2", 0));
    assert_eq!(arlpipe(&cache, &["run", &a], &env).code, 0);
    let b = write(dir.path(), "b.yaml", &toy_yaml("0.3", 0));
    let plan = plan_json(&cache, &b, &[]);
    let to_run: Vec<&serde_json::Value> = plan.iter().filter(|r| r["state"] == "to run").collect();
    // The lr = 0.3 point: per seed 1 init + 3 train + 6 eval; babbling and the others are shared.
    assert_eq!(to_run.len(), 20);
    assert!(to_run.iter().all(|r| r["run_id"].as_str().unwrap().contains("sum[lr=0.3]")));
    let init = to_run.iter().find(|r| r["kind"] == "init").unwrap();
    // The closest cached init is either other grid point (both differ in lr alone).
    let why = init["why"][0].as_str().unwrap();
    assert!(why == "params changed: method.lr 0.2 → 0.3" || why == "params changed: method.lr 0.1 → 0.3", "{why}");
    let before = log_lines(&log).len();
    let run = arlpipe(&cache, &["run", &b], &env);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let ran: Vec<String> = log_lines(&log)[before..].iter().map(|l| l.split(' ').nth(1).unwrap().to_string()).collect();
    let mut expected: Vec<String> = to_run.iter().map(|r| r["key"].as_str().unwrap().to_string()).collect();
    let mut got = ran.clone();
    expected.sort();
    got.sort();
    assert_eq!(got, expected);
}

#[test]
fn a_learner_fingerprint_change_reruns_that_learners_stages_only() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let log = dir.path().join("log");
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 0));
    let env = [("ARLPIPE_TOY_LOG", log.to_str().unwrap())];
    assert_eq!(arlpipe(&cache, &["run", &file], &env).code, 0);
    let changed = [("ARLPIPE_TOY_LOG", log.to_str().unwrap()), ("ARLPIPE_FINGERPRINT_OVERRIDE", "src/pipeline/toy/max.rs=edited")];
    let plan = plan_json(&cache, &file, &changed);
    let to_run: Vec<&serde_json::Value> = plan.iter().filter(|r| r["state"] == "to run").collect();
    assert_eq!(to_run.len(), 20, "2 seeds × (init + 3 train + 6 eval) of `max`");
    for r in &to_run {
        assert!(matches_run_id("toy/*/max/*", r["run_id"].as_str().unwrap()), "{r}");
        assert!(r["why"].as_array().unwrap().iter().any(|w| w == "code of src/pipeline/toy/max.rs changed"), "{r}");
    }
    let before = log_lines(&log).len();
    assert_eq!(arlpipe(&cache, &["run", &file], &changed).code, 0);
    assert_eq!(log_lines(&log).len() - before, 20);
    // Back to the real code: the old entries are still there, nothing runs.
    let again = arlpipe(&cache, &["run", &file], &env);
    assert!(again.stdout.contains("0 to run"), "{}", again.stdout);
}

#[test]
fn a_flipped_byte_in_a_cached_object_is_detected_and_recomputed() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 0));
    assert_eq!(arlpipe(&cache, &["run", &file], &[]).code, 0);
    let plan = plan_json(&cache, &file, &[]);
    let row = plan.iter().find(|r| matches_run_id("toy/seed2/max/train3/eval2", r["run_id"].as_str().unwrap())).unwrap();
    let key = row["key"].as_str().unwrap();
    let path = cache.join("objects").join(&key[..2]).join(key).join("returns.json");
    let original = std::fs::read(&path).unwrap();
    let mut bytes = original.clone();
    bytes[10] ^= 0x01;
    std::fs::write(&path, &bytes).unwrap();
    let show = arlpipe(&cache, &["show", key], &[]);
    assert!(show.stdout.contains("CORRUPT: returns.json: digest mismatch"), "{}", show.stdout);
    let run = arlpipe(&cache, &["run", &file], &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stderr.contains("cached entry corrupt (returns.json: digest mismatch); recomputing"), "{}", run.stderr);
    assert!(run.stdout.contains("computed 1,"), "{}", run.stdout);
    assert_eq!(std::fs::read(&path).unwrap(), original, "recomputed bytes differ from the first computation");
    assert!(arlpipe(&cache, &["run", &file], &[]).stdout.contains("0 to run"));
}

#[test]
fn force_recomputes_the_matching_stages_with_identical_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let log = dir.path().join("log");
    let env = [("ARLPIPE_TOY_LOG", log.to_str().unwrap())];
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 0));
    assert_eq!(arlpipe(&cache, &["run", &file], &env).code, 0);
    let before = published(&cache);
    let run = arlpipe(&cache, &["run", &file, "--force", "toy/*/train2"], &env);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(log_lines(&log).len(), TOY_STAGES + 6, "3 chains × 2 seeds");
    assert_eq!(published(&cache), before);
    let none = arlpipe(&cache, &["run", &file, "--force", "nothing/like/this"], &env);
    assert_eq!(none.code, 2);
    assert!(none.stderr.contains("--force `nothing/like/this` matches no stage"), "{}", none.stderr);
}

#[test]
fn a_failed_stage_is_not_cached_and_exits_1_and_keep_going_runs_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 0).replace("work_ms: 0", "work_ms: 0, fail_task: 2"));
    let run = arlpipe(&cache, &["run", &file, "--keep-going", "--jobs", "2"], &[]);
    assert_eq!(run.code, 1);
    assert!(run.stderr.contains("toy: training task 2 fails"), "{}", run.stderr);
    let plan = plan_json(&cache, &file, &[]);
    let cached = |pat: &str| plan.iter().filter(|r| r["run_id"].as_str().unwrap().contains(pat) && r["state"] == "cached").count();
    // Everything before task 2 ran (babble 2, init 6, train1 6, eval 6); train2 and below did not.
    assert_eq!(plan.iter().filter(|r| r["state"] == "cached").count(), 20);
    assert_eq!(cached("/train1"), 12);
    assert_eq!(cached("/train2"), 0);
    assert!(temp_entries(&cache).is_empty());
    // status counts the 6 failed train2 stages as failed, with their message, and the rest
    // below them as missing.
    let status = arlpipe(&cache, &["status", &file], &[]);
    assert_eq!(status.code, 0, "{}", status.stderr);
    let train = status.stdout.lines().find(|l| l.starts_with("train")).unwrap().to_string();
    let cols: Vec<&str> = train.split_whitespace().collect();
    assert_eq!(cols, ["train", "6", "0", "0", "6", "6"], "{}", status.stdout);
    assert_eq!(status.stdout.matches("failed: toy/seed").count(), 6, "{}", status.stdout);
    assert!(status.stdout.contains("toy: training task 2 fails"), "{}", status.stdout);
    // Fail-fast: stops starting new stages after the first failure; still exit 1.
    let cache2 = dir.path().join("cache2");
    let run = arlpipe(&cache2, &["run", &file, "--jobs", "1"], &[]);
    assert_eq!(run.code, 1);
    let cached2 = plan_json(&cache2, &file, &[]).iter().filter(|r| r["state"] == "cached").count();
    assert!(cached2 < 20, "fail-fast ran {cached2} stages");
}

#[test]
fn why_names_the_changed_field_and_show_prints_the_manifest() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let a = write(dir.path(), "a.yaml", &toy_yaml("0.2", 0));
    assert_eq!(arlpipe(&cache, &["run", &a], &[]).code, 0);
    let cached = arlpipe(&cache, &["why", &a, "toy/seed1/sum[lr=0.2]/train1"], &[]);
    assert_eq!(cached.code, 0);
    assert!(cached.stdout.contains("cached (key"), "{}", cached.stdout);
    // Only lr = 0.2 is changed to 0.25; lr = 0.1 and `max` stay. To make the closest
    // cached stage unique, the pipeline `c` has one grid point, and only it was computed.
    let c = write(dir.path(), "c.yaml", &toy_yaml("0.2", 0).replace("[0.1, 0.2]", "[0.2]"));
    let cache_c = dir.path().join("cache_c");
    assert_eq!(arlpipe(&cache_c, &["run", &c], &[]).code, 0);
    let b = write(dir.path(), "b.yaml", &toy_yaml("0.25", 0));
    let why = arlpipe(&cache_c, &["why", &b, "toy/seed1/sum[lr=0.25]/train1"], &[]);
    assert_eq!(why.code, 0, "{}", why.stderr);
    // Grid values are in the method's label; the rest of the toy run's configuration
    // (task_steps 50, eval_episodes 4) is in its tag, which both grid points share.
    assert!(why.stdout.contains("closest cached: toy/seed1/sum[lr=0.2]~16b246/train1@"), "{}", why.stdout);
    assert!(why.stdout.contains("  - params changed: method.lr 0.2 → 0.25"), "{}", why.stdout);
    assert!(why.stdout.contains("  - input changed: init "), "{}", why.stdout);
    // A glob that names several stages explains each (2 seeds × 3 methods).
    let several = arlpipe(&cache, &["why", &b, "toy/*/init"], &[]);
    assert_eq!(several.code, 0, "{}", several.stderr);
    assert_eq!(several.stdout.lines().filter(|l| l.starts_with("toy/seed")).count(), 6, "{}", several.stdout);
    assert_eq!(arlpipe(&cache, &["why", &b, "toy/*/nothing"], &[]).code, 2);
    let show = arlpipe(&cache, &["show", "toy/seed1/babble20"], &[]);
    assert_eq!(show.code, 0, "{}", show.stderr);
    assert!(show.stdout.contains("digests  ok") && show.stdout.contains("output   babble.json"), "{}", show.stdout);
    let status = arlpipe(&cache, &["status", &a], &[]);
    assert!(status.stdout.contains("train          18        0        0"), "{}", status.stdout);
}

#[test]
fn gc_keeps_what_the_named_pipelines_reach_and_dry_run_removes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let a = write(dir.path(), "a.yaml", &toy_yaml("0.2", 0));
    let b = write(dir.path(), "b.yaml", &toy_yaml("0.3", 0));
    assert_eq!(arlpipe(&cache, &["run", &a], &[]).code, 0);
    assert_eq!(arlpipe(&cache, &["run", &b], &[]).code, 0);
    assert_eq!(published(&cache).len(), TOY_STAGES + 20);
    let dry = arlpipe(&cache, &["gc", &b, "--dry-run"], &[]);
    assert!(dry.stdout.contains("would remove 20 entries"), "{}", dry.stdout);
    assert_eq!(published(&cache).len(), TOY_STAGES + 20);
    let gc = arlpipe(&cache, &["gc", &b], &[]);
    assert!(gc.stdout.contains("removed 20 entries"), "{}", gc.stdout);
    assert!(arlpipe(&cache, &["run", &b], &[]).stdout.contains("0 to run"));
    assert!(arlpipe(&cache, &["plan", &a], &[]).stdout.contains("20 to run"));
    assert_eq!(arlpipe(&cache, &["gc"], &[]).code, 2, "gc without pipelines or pins would remove everything");
}

#[test]
fn worker_computes_one_stage_whose_inputs_are_cached() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 0));
    // A worker computes into an existing cache only (see pipeline_slurm.rs).
    std::fs::create_dir_all(cache.join("objects")).unwrap();
    let early = arlpipe(&cache, &["worker", &file, "--stage", "toy/seed1/max/train1"], &[]);
    assert_eq!(early.code, 1);
    assert!(early.stderr.contains("its input toy/seed1/max~04bf27/init@"), "{}", early.stderr);
    let init = arlpipe(&cache, &["worker", &file, "--stage", "toy/seed1/max/init"], &[]);
    assert!(init.code == 0 && init.stdout.contains("computed"), "{}", init.stderr);
    let train = arlpipe(&cache, &["worker", &file, "--stage", "toy/seed1/max/train1"], &[]);
    assert!(train.code == 0 && train.stdout.contains("computed"), "{}", train.stderr);
    let again = arlpipe(&cache, &["worker", &file, "--stage", "toy/seed1/max/train1"], &[]);
    assert!(again.stdout.contains(": cached"), "{}", again.stdout);
    let run = arlpipe(&cache, &["run", &file], &[]);
    assert!(run.stdout.contains("2 cached, 60 to run"), "{}", run.stdout);
}

#[test]
fn gc_refuses_to_remove_what_a_project_pipeline_still_reaches_without_yes() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    std::fs::create_dir_all(dir.path().join("pipelines")).unwrap();
    let quick = write(&dir.path().join("pipelines"), "quick.yaml", &toy_yaml("0.3", 0).replace("toy-test", "quick"));
    let a = write(dir.path(), "a.yaml", &toy_yaml("0.2", 0));
    assert_eq!(arlpipe(&cache, &["run", &quick], &[]).code, 0);
    assert_eq!(arlpipe(&cache, &["run", &a], &[]).code, 0);
    let before = published(&cache);
    // Keeping only a.yaml would remove the lr = 0.3 stages of pipelines/quick.yaml.
    let gc = arlpipe(&cache, &["gc", &a], &[]);
    assert_eq!(gc.code, 2, "{}{}", gc.stdout, gc.stderr);
    assert!(gc.stderr.contains("pipelines/quick.yaml still reaches"), "{}", gc.stderr);
    assert!(gc.stderr.contains("--yes") && gc.stderr.contains("nothing was removed"), "{}", gc.stderr);
    assert_eq!(published(&cache), before);
    let dry = arlpipe(&cache, &["gc", &a, "--dry-run"], &[]);
    assert!(dry.stdout.contains("would remove 20 entries of pipelines/quick.yaml"), "{}", dry.stdout);
    // The dry run says that the real gc would refuse, and why; with --yes it would not.
    assert_eq!(dry.code, 0, "{}", dry.stderr);
    assert!(
        dry.stdout.contains("without --dry-run, gc would refuse and remove nothing: gc would remove entries that pipelines/quick.yaml still reaches"),
        "{}",
        dry.stdout
    );
    let dry_yes = arlpipe(&cache, &["gc", &a, "--dry-run", "--yes"], &[]);
    assert!(dry_yes.code == 0 && !dry_yes.stdout.contains("refuse"), "{}", dry_yes.stdout);
    assert_eq!(published(&cache), before);
    let yes = arlpipe(&cache, &["gc", &a, "--yes"], &[]);
    assert_eq!(yes.code, 0, "{}", yes.stderr);
    assert!(yes.stdout.contains("removed 20 entries"), "{}", yes.stdout);
    // Both named: nothing to remove, nothing refused.
    assert_eq!(arlpipe(&cache, &["run", &quick], &[]).code, 0);
    let both = arlpipe(&cache, &["gc", &a, &quick], &[]);
    assert!(both.code == 0 && both.stdout.contains("removed 0 entries"), "{}{}", both.stdout, both.stderr);
}

#[test]
fn gc_keeps_pinned_keys() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let a = write(dir.path(), "a.yaml", &toy_yaml("0.2", 0));
    assert_eq!(arlpipe(&cache, &["run", &a], &[]).code, 0);
    let keys: Vec<String> = published(&cache).into_iter().map(|(k, _)| k).collect();
    std::fs::create_dir_all(cache.join("pins")).unwrap();
    std::fs::write(cache.join("pins/keep.txt"), format!("# kept\n{}\n{}\n", keys[0], keys[1])).unwrap();
    let gc = arlpipe(&cache, &["gc"], &[]);
    assert_eq!(gc.code, 0, "{}", gc.stderr);
    let left: Vec<String> = published(&cache).into_iter().map(|(k, _)| k).collect();
    assert_eq!(left, keys[..2].to_vec());
}

#[test]
fn plan_shows_a_stage_whose_lease_a_live_process_holds_as_running() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 0));
    let plan = plan_json(&cache, &file, &[]);
    let key = plan.iter().find(|r| r["kind"] == "babble").unwrap()["key"].as_str().unwrap().to_string();
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").map(|h| h.trim().to_string()).unwrap_or_default();
    // This test process is alive: its lease is live.
    std::fs::create_dir_all(cache.join("leases")).unwrap();
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_millis() as u64;
    let lease = serde_json::json!({"host": host, "pid": std::process::id(), "job_id": null, "started_unix_ms": now, "beat_unix_ms": now});
    std::fs::write(cache.join("leases").join(format!("{key}.lease")), lease.to_string()).unwrap();
    let plan = plan_json(&cache, &file, &[]);
    let row = plan.iter().find(|r| r["key"] == key.as_str()).unwrap();
    assert_eq!(row["state"], "running", "{row}");
    let status = arlpipe(&cache, &["status", &file], &[]);
    // kind, cached, queued, running, failed, missing
    let row = format!("{:<8} {:>8} {:>8} {:>8} {:>8} {:>8}", "babble", 0, 0, 1, 0, 1);
    assert!(status.stdout.contains(&row), "{}", status.stdout);
}

#[test]
fn a_panicking_stage_fails_the_run_instead_of_hanging_it() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 0).replace("work_ms: 0", "work_ms: 0, panic_task: 3"));
    let run = arlpipe(&cache, &["run", &file, "--keep-going"], &[]);
    assert_eq!(run.code, 1);
    assert!(run.stderr.contains("the stage panicked: toy: training task 3 panics"), "{}", run.stderr);
    assert!(run.stdout.contains("failed 6, not run 18"), "{}", run.stdout);
    assert!(temp_entries(&cache).is_empty());
}

#[test]
fn renaming_a_method_reruns_nothing_and_why_still_finds_its_old_stages() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let a = write(dir.path(), "a.yaml", &toy_yaml("0.2", 0));
    assert_eq!(arlpipe(&cache, &["run", &a], &[]).code, 0);
    let renamed = write(dir.path(), "r.yaml", &toy_yaml("0.2", 0).replace("  max:\n", "  maxi:\n"));
    let run = arlpipe(&cache, &["run", &renamed], &[]);
    assert!(run.stdout.contains("0 to run"), "method names are not part of keys: {}", run.stdout);
    let changed = write(dir.path(), "c.yaml", &toy_yaml("0.2", 0).replace("  max:\n    kind: toy_max\n", "  maxi:\n    kind: toy_max\n    params: {lr: 0.6}\n"));
    let why = arlpipe(&cache, &["why", &changed, "toy/seed1/maxi/init"], &[]);
    assert!(why.stdout.contains("closest cached: toy/seed1/max~04bf27/init@"), "{}", why.stdout);
    assert!(why.stdout.contains("  - params changed: method.lr 0.5 → 0.6"), "{}", why.stdout);
}

#[test]
fn only_runs_the_matching_stages_and_their_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 0));
    // Seed 1's half of the grid: its babbling stage and 3 points × (init + 3 train + 6 eval).
    let run = arlpipe(&cache, &["run", &file, "--only", "toy/seed1/*"], &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("0 cached, 31 to run"), "{}", run.stdout);
    // One eval stage pulls in its train chain and init (`max` does not babble): 4 stages.
    let one = arlpipe(&cache, &["run", &file, "--only", "toy/seed2/max/train2/eval1"], &[]);
    assert_eq!(one.code, 0, "{}", one.stderr);
    assert!(one.stdout.contains("31 cached, 4 to run"), "{}", one.stdout);
    let rest = arlpipe(&cache, &["run", &file], &[]);
    assert!(rest.stdout.contains(&format!("35 cached, {} to run", TOY_STAGES - 35)), "{}", rest.stdout);
    let bad = arlpipe(&cache, &["run", &file, "--only", "toy/seed9/*"], &[]);
    assert_eq!(bad.code, 2);
    assert!(bad.stderr.contains("--only `toy/seed9/*` matches no stage"), "{}", bad.stderr);
}

#[test]
fn reports_cover_the_whole_declared_grid_after_a_partial_run_and_say_when_nothing_ran() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let reports = dir.path().join("reports");
    let with_summary = |lr2: &str| toy_yaml(lr2, 0) + "  - {kind: summary_table, metrics: [P, F]}\n";
    let file = write(dir.path(), "p.yaml", &with_summary("0.2"));
    let r = reports.to_str().unwrap();
    // Before any run: a clear word, and no report.
    let before = arlpipe(&cache, &["report", &file, "--reports", r], &[]);
    assert_eq!(before.code, 1);
    assert!(before.stderr.contains("nothing of pipeline `toy-test` is computed yet") && before.stderr.contains("run it first"), "{}", before.stderr);
    assert!(!reports.join("toy-test").exists());
    // Only `max` ran: the run succeeds and its report has every `sum` cell as missing.
    let only = arlpipe(&cache, &["run", &file, "--only", "toy/*/max/*", "--reports", r], &[]);
    assert_eq!(only.code, 0, "{}{}", only.stdout, only.stderr);
    assert!(!only.stderr.contains("warning"), "{}", only.stderr);
    let summary = std::fs::read_to_string(reports.join("toy-test/summary.md")).unwrap();
    for series in ["sum (lr=0.1)", "sum (lr=0.2)"] {
        let row = summary.lines().find(|l| l.contains(series)).unwrap_or_else(|| panic!("{series} missing from\n{summary}"));
        assert!(row.contains("*missing*"), "{row}");
    }
    assert!(summary.lines().any(|l| l.starts_with("| max") && !l.contains("missing")), "{summary}");
    // A grid value added later shows as missing too, instead of vanishing.
    let more = write(dir.path(), "p.yaml", &with_summary("0.2, 0.3"));
    let again = arlpipe(&cache, &["report", &more, "--reports", r], &[]);
    assert_eq!(again.code, 0, "{}", again.stderr);
    let summary = std::fs::read_to_string(reports.join("toy-test/summary.md")).unwrap();
    assert!(summary.lines().any(|l| l.contains("sum (lr=0.3)") && l.contains("*missing*")), "{summary}");
}

#[test]
fn why_explains_every_stage_a_glob_names_and_a_copied_pipeline_is_told_it_shares_the_report_folder() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let reports = dir.path().join("reports");
    let r = reports.to_str().unwrap();
    let a = write(dir.path(), "a.yaml", &toy_yaml("0.2", 0));
    assert_eq!(arlpipe(&cache, &["run", &a, "--reports", r], &[]).code, 0);
    let b = write(dir.path(), "b.yaml", &toy_yaml("0.3", 0));
    let why = arlpipe(&cache, &["why", &b, "toy/*/sum[lr=0.3]/train2"], &[]);
    assert_eq!(why.code, 0, "{}", why.stderr);
    assert_eq!(why.stdout.matches(": to run; closest cached:").count(), 2, "one per seed: {}", why.stdout);
    // b.yaml has the same `name:` as a.yaml: its report goes to the same folder, and the run says so.
    let run = arlpipe(&cache, &["run", &b, "--reports", r], &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("this folder held the report of") && run.stdout.contains("a.yaml"), "{}", run.stdout);
    let again = arlpipe(&cache, &["run", &b, "--reports", r], &[]);
    assert!(!again.stdout.contains("this folder held"), "{}", again.stdout);
    // status on a cache that is not there warns.
    let st = arlpipe(&dir.path().join("nowhere"), &["status", &a], &[]);
    assert!(st.stderr.contains("warning: there is no cache at"), "{}", st.stderr);
}

/// Issue 25: a stage's key holds only what changes its bytes. The run's total task count is
/// not among them, so extending `tasks: 2` to `tasks: 3` computes the third task's stages
/// only; adding a seed or a method then computes that seed's or method's stages only.
#[test]
fn extending_tasks_seeds_or_methods_reuses_every_stage_already_computed() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let log = dir.path().join("log");
    let env = [("ARLPIPE_TOY_LOG", log.to_str().unwrap())];
    let two = write(dir.path(), "two.yaml", &toy_yaml("0.2", 0).replace("tasks: 3", "tasks: 2"));
    let first = arlpipe(&cache, &["run", &two], &env);
    assert_eq!(first.code, 0, "{}", first.stderr);
    // 2 babble + 3 grid points × 2 seeds × (init + 2 train + 3 eval)
    let computed: std::collections::BTreeSet<String> = log_lines(&log).iter().map(|l| l.split(' ').nth(1).unwrap().to_string()).collect();
    assert_eq!(computed.len(), 38);
    let three = write(dir.path(), "three.yaml", &toy_yaml("0.2", 0));
    let plan = plan_json(&cache, &three, &[]);
    let cached: std::collections::BTreeSet<String> =
        plan.iter().filter(|r| r["state"] == "cached").map(|r| r["key"].as_str().unwrap().to_string()).collect();
    let to_run: Vec<&serde_json::Value> = plan.iter().filter(|r| r["state"] == "to run").collect();
    let hits = computed.iter().filter(|k| cached.contains(*k)).count();
    assert_eq!(hits, computed.len(), "{hits} of the 2-task run's {} stages are cache hits, {} to run", computed.len(), to_run.len());
    assert_eq!(cached, computed);
    // Per chain: train3 and its evals of tasks 1..3.
    assert_eq!(to_run.len(), 6 * 4);
    assert!(to_run.iter().all(|r| r["run_id"].as_str().unwrap().contains("/train3")), "{to_run:?}");
    let before = log_lines(&log).len();
    let second = arlpipe(&cache, &["run", &three], &env);
    assert_eq!(second.code, 0, "{}", second.stderr);
    assert!(second.stdout.contains("38 cached, 24 to run"), "{}", second.stdout);
    assert_eq!(log_lines(&log).len() - before, 24, "only the third task's stages ran");
    // One more seed and one more method: the 62 stages so far are all cache hits.
    let more = toy_yaml("0.2", 0)
        .replace("seeds: [1, 2]", "seeds: [1, 2, 3]")
        .replace("  max:\n    kind: toy_max\n", "  max:\n    kind: toy_max\n  max2:\n    kind: toy_max\n    params: {lr: 0.7}\n");
    let more = write(dir.path(), "more.yaml", &more);
    let third = arlpipe(&cache, &["run", &more], &env);
    assert_eq!(third.code, 0, "{}", third.stderr);
    assert!(third.stdout.contains(&format!("{TOY_STAGES} cached, ")), "{}", third.stdout);
    // More evaluation episodes change the evaluations only: 18 per seed of the 3-task run.
    let episodes = write(dir.path(), "episodes.yaml", &toy_yaml("0.2", 0).replace("eval_episodes: 4", "eval_episodes: 6"));
    let plan = plan_json(&cache, &episodes, &[]);
    let to_run: Vec<&serde_json::Value> = plan.iter().filter(|r| r["state"] == "to run").collect();
    assert_eq!(to_run.len(), 2 * 3 * 6, "{to_run:?}");
    assert!(to_run.iter().all(|r| r["kind"] == "eval"), "{to_run:?}");
}

/// Issue 25: two pipelines whose `max` chains differ in a parameter outside any grid get
/// different run ids in one cache; `show FILE STAGE` scopes a pattern to one pipeline, and
/// `why` explains a stage against its own configuration's older entry first.
#[test]
fn run_ids_tell_configurations_apart_and_show_takes_a_pipeline_file() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let a = write(dir.path(), "a.yaml", &toy_yaml("0.2", 0));
    let b = write(dir.path(), "b.yaml", &toy_yaml("0.2", 0).replace("    kind: toy_max\n", "    kind: toy_max\n    params: {lr: 0.7}\n"));
    // `a` is computed by older code of the `max` learner, `b` by this code, after it.
    let old_code = [("ARLPIPE_FINGERPRINT_OVERRIDE", "src/pipeline/toy/max.rs=older")];
    assert_eq!(arlpipe(&cache, &["run", &a], &old_code).code, 0);
    assert_eq!(arlpipe(&cache, &["run", &b], &[]).code, 0);
    let id = |file: &str| -> String {
        let plan = plan_json(&cache, file, &[]);
        let row = plan.iter().find(|r| matches_run_id("toy/seed1/max/init", r["run_id"].as_str().unwrap())).unwrap();
        row["run_id"].as_str().unwrap().split('@').next().unwrap().to_string()
    };
    let (id_a, id_b) = (id(&a), id(&b));
    assert_ne!(id_a, id_b, "lr 0.5 and lr 0.7 share a run id");
    assert!(id_a.starts_with("toy/seed1/max~") && id_b.starts_with("toy/seed1/max~"), "{id_a} {id_b}");
    // Over the whole cache the plain id names both; the message says how to pick.
    let both = arlpipe(&cache, &["show", "toy/seed1/max/init"], &[]);
    assert_eq!(both.code, 2);
    assert!(both.stderr.contains("matches 2 cached stages") && both.stderr.contains("arlpipe show FILE STAGE"), "{}", both.stderr);
    // The tag names one; so does the pipeline file.
    let tagged = arlpipe(&cache, &["show", &id_b], &[]);
    assert_eq!(tagged.code, 0, "{}", tagged.stderr);
    let scoped = arlpipe(&cache, &["show", &b, "toy/seed1/max/init"], &[]);
    assert_eq!(scoped.code, 0, "{}", scoped.stderr);
    assert!(scoped.stdout.starts_with(&format!("run id   {id_b}@")), "{}", scoped.stdout);
    assert!(scoped.stdout.contains("\"lr\": 0.7") || scoped.stdout.contains("lr: 0.7"), "{}", scoped.stdout);
    // A glob scoped by the file shows every cached stage it names: init, 3 trains, 6 evals.
    let glob = arlpipe(&cache, &["show", &b, "toy/seed1/max/*"], &[]);
    assert_eq!(glob.code, 0, "{}", glob.stderr);
    assert_eq!(glob.stdout.matches("run id   ").count(), 10, "{}", glob.stdout);
    assert_eq!(arlpipe(&cache, &["show", &b, "toy/seed9/*"], &[]).code, 2);
    // `a` under this code: its own older entry explains it (code changed), not `b`'s
    // entry at the same place, which is as close (one parameter) and more recent.
    let why = arlpipe(&cache, &["why", &a, "toy/seed1/max/init"], &[]);
    assert_eq!(why.code, 0, "{}", why.stderr);
    assert!(why.stdout.contains(&format!("closest cached: {id_a}@")), "{}", why.stdout);
    assert!(why.stdout.contains("  - code of src/pipeline/toy/max.rs changed"), "{}", why.stdout);
}

#[test]
fn status_without_a_file_lists_the_pipelines_that_ran_on_the_cache() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let empty = arlpipe(&cache, &["status"], &[]);
    assert!(empty.code == 0 && empty.stdout.contains("no pipeline has run on the cache"), "{}{}", empty.stdout, empty.stderr);
    let a = write(dir.path(), "a.yaml", &toy_yaml("0.2", 0));
    let b = write(dir.path(), "b.yaml", &toy_yaml("0.3", 0).replace("toy-test", "toy-b"));
    assert_eq!(arlpipe(&cache, &["run", &a], &[]).code, 0);
    assert_eq!(arlpipe(&cache, &["run", &b, "--only", "toy/seed1/*"], &[]).code, 0);
    let st = arlpipe(&cache, &["status"], &[]);
    assert_eq!(st.code, 0, "{}", st.stderr);
    let line = |name: &str| st.stdout.lines().find(|l| l.trim_start().starts_with(&format!("{name} "))).unwrap_or_else(|| panic!("no {name}: {}", st.stdout)).to_string();
    assert!(line("toy-test").contains("a.yaml") && line("toy-test").contains("62/62 stages cached"), "{}", st.stdout);
    // b ran only its seed 1: 1 babble + 3 × 10 of its 62 stages; the ones it shares with a
    // (every `max` and lr = 0.1 stage) are cached too
    assert!(line("toy-b").contains("b.yaml") && line("toy-b").contains("/62 stages cached") && !line("toy-b").contains("62/62"), "{}", st.stdout);
    // the most recent run first
    assert!(st.stdout.find("toy-b").unwrap() < st.stdout.find("toy-test").unwrap(), "{}", st.stdout);
    std::fs::remove_file(&b).unwrap();
    assert!(arlpipe(&cache, &["status"], &[]).stdout.contains("the file is gone"));
}
