//! Bad input through the binary: each a clear one-line error with its location, exit code 2
//! for usage errors and 1 for run failures, nothing half-written left in the cache.

mod common;

use common::*;

const GOOD_HEAD: &str = "name: x\nbenchmarks: [toy]\nseeds: [1]\n";

/// Runs `plan` on `text` and returns the exit code and the first stderr line.
fn plan_error(text: &str) -> (i32, String) {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "bad.yaml", text);
    let o = arlpipe(&dir.path().join("cache"), &["plan", &file], &[]);
    let lines: Vec<&str> = o.stderr.lines().collect();
    assert_eq!(lines.len(), 1, "not a one-line error: {}", o.stderr);
    (o.code, lines[0].replace(&file, "bad.yaml"))
}

#[test]
fn malformed_yaml_is_a_usage_error_with_line_and_column() {
    let (code, msg) = plan_error("name: x\nbenchmarks: [toy\nseeds: [1]\n");
    assert_eq!(code, 2);
    assert!(msg.starts_with("error: bad.yaml:3:"), "{msg}");
}

#[test]
fn unknown_keys_name_the_key_its_place_and_the_valid_keys() {
    let (code, msg) = plan_error(&format!("{GOOD_HEAD}methods: {{a: {{kind: toy_sum}}}}\ncolour: red\n"));
    assert_eq!(code, 2);
    assert!(msg.starts_with("error: bad.yaml:5:1: unknown field `colour`"), "{msg}");
    assert!(msg.contains("`benchmarks`"), "{msg}");
    let (_, msg) = plan_error(&format!("{GOOD_HEAD}methods:\n  a:\n    kind: toy_sum\n    parms: {{lr: 1}}\n"));
    assert!(msg.starts_with("error: bad.yaml:7:5: unknown field `parms`"), "{msg}");
}

#[test]
fn wrong_types_are_located() {
    let (code, msg) = plan_error("name: x\nbenchmarks: [toy]\nseeds: [one]\nmethods: {a: {kind: toy_sum}}\n");
    assert_eq!(code, 2);
    assert!(msg.starts_with("error: bad.yaml:3:9:"), "{msg}");
    let (_, msg) = plan_error(&format!("{GOOD_HEAD}defaults: {{tasks: many}}\nmethods: {{a: {{kind: toy_sum}}}}\n"));
    assert!(msg.starts_with("error: bad.yaml:4:19:"), "{msg}");
}

#[test]
fn an_empty_grid_axis_or_a_grid_emptied_by_exclude_is_an_error() {
    let (code, msg) = plan_error(&format!("{GOOD_HEAD}methods:\n  a:\n    kind: toy_sum\n    grid: {{lr: []}}\n"));
    assert_eq!(code, 2);
    assert_eq!(msg, "error: bad.yaml:7:16: method `a`: grid axis `lr` is empty (give at least one value)");
    let (_, msg) = plan_error(&format!("{GOOD_HEAD}methods:\n  a:\n    kind: toy_sum\n    grid: {{lr: [0.1]}}\n    exclude: [{{lr: 0.1}}]\n"));
    assert!(msg.contains("method `a`: `exclude` removes every grid point"), "{msg}");
}

#[test]
fn unknown_method_kind_or_benchmark_lists_the_valid_choices() {
    let (code, msg) = plan_error(&format!("{GOOD_HEAD}methods:\n  a:\n    kind: toy_nope\n"));
    assert_eq!(code, 2);
    assert!(msg.starts_with("error: bad.yaml:6:5: method `a` on benchmark `toy`: unknown method kind `toy_nope`"), "{msg}");
    assert!(msg.contains("(valid: toy_sum, toy_max)"), "{msg}");
    let (code, msg) = plan_error("name: x\nbenchmarks: [toy, lf2]\nseeds: [1]\nmethods: {a: {kind: toy_sum}}\n");
    assert_eq!(code, 2);
    assert!(msg.starts_with("error: bad.yaml:2:19: unknown benchmark `lf2` (valid: "), "{msg}");
    assert!(msg.contains("po") && msg.contains("toy"), "{msg}");
    // `run` of a bad pipeline stops before it touches the cache.
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "bad.yaml", "name: x\nbenchmarks: [lf2]\nseeds: [1]\nmethods: {a: {kind: toy_sum}}\n");
    let o = arlpipe(&dir.path().join("cache"), &["run", &file], &[]);
    assert_eq!(o.code, 2);
    assert!(!dir.path().join("cache").exists(), "a failed parse created the cache");
    let (_, msg) = plan_error(&format!("{GOOD_HEAD}methods:\n  a:\n    kind: toy_sum\n    params: {{lr: 99}}\n"));
    assert!(msg.contains("invalid parameter `lr` = 99: expected a number in 0..=10"), "{msg}");
    let (_, msg) = plan_error(&format!("{GOOD_HEAD}defaults: {{tasks: 0}}\nmethods: {{a: {{kind: toy_sum}}}}\n"));
    assert!(msg.contains("bad.yaml:4:19: `defaults.tasks` = 0: a run needs at least 1 task"), "{msg}");
    // More tasks than a benchmark has is caught by plan, not hours later by its train stage.
    let (code, msg) = plan_error("name: x\nbenchmarks: [po]\nseeds: [1]\ndefaults: {tasks: 5}\nmethods: {a: {kind: dqn}}\n");
    assert_eq!(code, 2);
    assert!(msg.ends_with("bad.yaml:4:19: `defaults.tasks` = 5, but benchmark `po` has tasks 1..=4"), "{msg}");
    // PO has one task per cube colour: five colours allow five tasks, and plan lists them.
    let five = "name: x\nbenchmarks: [po]\nseeds: [1]\ndefaults: {tasks: 5}\n\
                bench: {po: {cube_colors: [[0.9, 0.1, 0.1], [0.1, 0.2, 0.9], [0.1, 0.8, 0.1], [0.9, 0.8, 0.1], [0.6, 0.1, 0.9]]}}\n\
                methods: {a: {kind: dqn}}\n";
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "five.yaml", five);
    let o = arlpipe(&dir.path().join("cache"), &["plan", &file], &[]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    // (the colours are not PO's defaults: the run ids carry the configuration's tag)
    assert!(o.stdout.contains("po/seed1/a~") && o.stdout.contains("/train5@") && o.stdout.contains("/train5/eval5@"), "{}", o.stdout);
    let (_, msg) = plan_error(&five.replace("tasks: 5", "tasks: 6"));
    assert!(msg.contains("`defaults.tasks` = 6, but benchmark `po` has tasks 1..=5"), "{msg}");
}

#[test]
fn a_parameter_of_another_benchmark_is_an_error_naming_the_owned_ones() {
    let (code, msg) = plan_error("name: x\nbenchmarks: [po, lf]\nseeds: [1]\nbench:\n  po: {track_radius: 1}\nmethods: {a: {kind: dqn}}\n");
    assert_eq!(code, 2);
    assert!(msg.starts_with("error: bad.yaml:5:7: benchmark `po`: parameter `track_radius` does not belong to benchmark po"), "{msg}");
    assert!(msg.contains("cube_size") && msg.contains("speed_scale") && !msg.contains("runner_size"), "{msg}");
    // The same parameter where it belongs is fine.
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "ok.yaml", "name: x\nbenchmarks: [lf]\nseeds: [1]\nbench:\n  lf: {track_radius: 1}\nmethods: {a: {kind: dqn}}\n");
    assert_eq!(arlpipe(&dir.path().join("cache"), &["plan", &file], &[]).code, 0);
}

#[test]
fn a_report_cycle_or_a_missing_report_input_is_an_error() {
    let methods = "methods:\n  a:\n    kind: toy_sum\n";
    let (code, msg) = plan_error(&format!(
        "{GOOD_HEAD}{methods}reports:\n  - {{kind: curves, name: r1, inputs: [r2]}}\n  - {{kind: curves, name: r2, inputs: [r1]}}\n"
    ));
    assert_eq!(code, 2);
    assert_eq!(msg, "error: bad.yaml:8:5: reports form a cycle: r1 → r2 → r1");
    let (code, msg) = plan_error(&format!("{GOOD_HEAD}{methods}reports:\n  - {{kind: curves, inputs: [zzz]}}\n"));
    assert_eq!(code, 2);
    assert!(msg.contains("input `zzz` is neither a method nor a report (valid: a, curves)"), "{msg}");
    let (_, msg) = plan_error(&format!("{GOOD_HEAD}{methods}reports:\n  - {{kind: pie}}\n"));
    assert!(msg.contains("unknown kind \"pie\" (valid: pnm_table, summary_table, curves"), "{msg}");
    let grid = "methods:\n  a:\n    kind: toy_sum\n    grid: {lr: [0.1]}\n";
    let (_, msg) = plan_error(&format!("{GOOD_HEAD}{grid}reports:\n  - {{kind: curves, group_by: [colour]}}\n"));
    assert!(msg.contains("`group_by` axis \"colour\" is unknown (valid: benchmark, lr, method, seed, task)"), "{msg}");
}

#[test]
fn an_unknown_metric_or_an_interval_level_outside_0_1_is_an_error_at_its_key() {
    let methods = "methods:\n  a:\n    kind: toy_sum\n";
    let (code, msg) = plan_error(&format!("{GOOD_HEAD}{methods}reports:\n  - {{kind: summary_table, metrics: [P, ROC]}}\n"));
    assert_eq!(code, 2);
    assert!(msg.starts_with("error: bad.yaml:8:36:") && msg.contains("metric `ROC`") && msg.contains("P, F, BWT, FWT, INT, FT, AUC"), "{msg}");
    // FWT needs the protocol to evaluate tasks before training them and the initial agent.
    let (code, msg) = plan_error(&format!("{GOOD_HEAD}{methods}reports:\n  - {{kind: summary_table, metrics: [P, FWT]}}\n"));
    assert_eq!(code, 2);
    assert!(msg.starts_with("error: bad.yaml:8:5:") && msg.contains("`defaults.eval_initial: true`") && msg.contains("`defaults.eval_tasks: all`"), "{msg}");
    for level in ["1.5", "0", "-0.2"] {
        let (code, msg) =
            plan_error(&format!("{GOOD_HEAD}{methods}reports:\n  - {{kind: pnm_table, interval: {{method: t, level: {level}}}}}\n"));
        assert_eq!(code, 2);
        assert!(msg.starts_with("error: bad.yaml:8:33:") && msg.contains(&format!("interval.level = {level}")) && msg.contains("(0, 1)"), "{msg}");
    }
    let (_, msg) = plan_error(&format!("{GOOD_HEAD}{methods}reports:\n  - {{kind: summary_table, interval: {{method: normal}}}}\n"));
    assert!(msg.contains("unknown variant `normal`, expected `t` or `bootstrap`"), "{msg}");
}

#[test]
fn a_missing_pipeline_file_or_an_unwritable_cache_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let o = arlpipe(&dir.path().join("cache"), &["plan", "/nonexistent/p.yaml"], &[]);
    assert_eq!(o.code, 2);
    assert_eq!(o.stderr.trim(), "error: cannot read pipeline /nonexistent/p.yaml: No such file or directory (os error 2)");
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 0));
    // A cache path below a regular file cannot be created, even by root.
    let blocker = dir.path().join("blocker");
    std::fs::write(&blocker, b"").unwrap();
    let o = arlpipe(&blocker.join("cache"), &["run", &file], &[]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.trim().ends_with("is not usable: Not a directory (os error 20)"), "{}", o.stderr);
    assert_eq!(o.stderr.lines().count(), 1);
}

#[test]
fn a_full_disk_fails_the_run_with_exit_1_and_leaves_nothing_half_written() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 0));
    // Simulated: publishing fails as on a full disk.
    let cache = dir.path().join("cache");
    let o = arlpipe(&cache, &["run", &file], &[("ARLPIPE_TEST_DISK_FULL", "1")]);
    assert_eq!(o.code, 1);
    assert!(o.stderr.contains("No space left on device"), "{}", o.stderr);
    assert!(published(&cache).is_empty());
    assert!(temp_entries(&cache).is_empty(), "{:?}", temp_entries(&cache));
    // Real, where this process may mount a small tmpfs (root on Linux).
    let mnt = dir.path().join("small");
    std::fs::create_dir(&mnt).unwrap();
    let mounted = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=1m", "tmpfs"])
        .arg(&mnt)
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("note: cannot mount a tmpfs here; only the simulated full disk was checked");
        return;
    }
    let big = write(dir.path(), "big.yaml", &toy_yaml("0.2", 0).replace("work_ms: 0", "work_ms: 0, pad_bytes: 2000000"));
    let cache = mnt.join("cache");
    // One job: the babble that fills the disk is cleaned up before the next stage writes.
    let o = arlpipe(&cache, &["run", &big, "--keep-going", "--jobs", "1"], &[]);
    let plan = arlpipe(&cache, &["plan", &big, "--json"], &[]);
    let temps = temp_entries(&cache);
    let _ = std::process::Command::new("umount").arg(&mnt).status();
    assert_eq!(o.code, 1, "{}", o.stdout);
    assert!(o.stderr.contains("No space left on device"), "{}", o.stderr);
    assert!(temps.is_empty(), "{temps:?}");
    // The 2 MB babbles cannot fit in 1 MB: they and everything below them are not cached;
    // the `max` chains, which do not babble, are complete.
    let rows: Vec<serde_json::Value> = serde_json::from_str(&plan.stdout).unwrap();
    for r in rows.iter().filter(|r| r["kind"] != "report") {
        let id = r["run_id"].as_str().unwrap();
        let expect = if arlpipe::pipeline::matches_run_id("toy/*/max/*", id) { "cached" } else { "to run" };
        assert_eq!(r["state"], expect, "{id}");
    }
}

#[test]
fn zero_jobs_is_a_usage_error_and_a_closed_pipe_ends_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 0));
    let o = arlpipe(&cache, &["run", &file, "-j", "0"], &[]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains("0 is not in 1..=4096"), "{}", o.stderr);
    assert_eq!(arlpipe(&cache, &["run", &file], &[]).code, 0);
    // `gc --dry-run | head -1` on a cache with many entries: no panic, no message.
    let other = write(dir.path(), "q.yaml", &toy_yaml("0.3", 0));
    let bin = env!("CARGO_BIN_EXE_arlpipe");
    let script = format!("'{bin}' --cache '{}' gc '{other}' --dry-run | head -1", cache.display());
    let out = std::process::Command::new("sh").arg("-c").arg(&script).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked") && !stderr.contains("Broken pipe"), "{stderr}");
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("would remove "), "{}", String::from_utf8_lossy(&out.stdout));
}

#[test]
fn a_run_logging_to_a_file_prints_one_line_per_finished_stage() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 0));
    let o = arlpipe(&cache, &["run", &file, "-j", "2"], &[]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let lines: Vec<&str> = o.stderr.lines().filter(|l| l.contains(" done toy/")).collect();
    assert_eq!(lines.len(), TOY_STAGES, "{}", o.stderr);
    let last = lines.iter().find(|l| l.contains(&format!("· {TOY_STAGES}/{TOY_STAGES}"))).expect("a line says all are done");
    assert!(last.as_bytes()[2] == b':' && last.as_bytes()[5] == b':', "starts with the time: {last}");
    assert!(lines.iter().all(|l| l.contains(" in ") && l.contains(" s · ")), "{}", o.stderr);
}

#[test]
fn an_ablation_plot_against_an_axis_the_grid_lacks_is_an_error_listing_the_axes() {
    let grid = "methods:\n  a:\n    kind: toy_sum\n    grid: {lr: [0.1, 0.2]}\n";
    let (code, msg) = plan_error(&format!("{GOOD_HEAD}{grid}reports:\n  - {{kind: ablation_plot, axes: [colour]}}\n"));
    assert_eq!(code, 2);
    assert!(msg.starts_with("error: bad.yaml:9:5:") && msg.contains("parameter `colour`") && msg.contains("lr"), "{msg}");
}
