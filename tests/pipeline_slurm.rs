//! The Slurm executor against a real cluster. These tests install nothing: they run when
//! `sbatch` is on PATH and the controller answers (`.ci/run` starts a one-node cluster with
//! `scripts/slurm-test-cluster.sh` and sets `ARLPIPE_REQUIRE_SLURM=1`, which turns a missing
//! cluster into a failure); elsewhere they print why they skip. The bad-input tests that need
//! no cluster always run.

mod common;

use common::{arlpipe, command, published, write};
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// Whether a Slurm controller answers; panics when CI promised one.
fn cluster_up() -> bool {
    let ok = Command::new("sinfo").arg("-h").output().is_ok_and(|o| o.status.success());
    if !ok {
        assert!(std::env::var("ARLPIPE_REQUIRE_SLURM").is_err(), "ARLPIPE_REQUIRE_SLURM is set but no Slurm controller answers `sinfo`");
        eprintln!("skipped: no Slurm cluster (sbatch/sinfo not on PATH or no controller); scripts/slurm-test-cluster.sh starts one");
    }
    ok
}

/// A small toy pipeline of 7 stages (babble, init, 2 trains, 3 evals) in 5 levels.
fn toy(name: &str, work_ms: u64, slurm: &str) -> String {
    format!(
        "name: {name}\nbenchmarks: [toy]\nseeds: [1]\ndefaults: {{tasks: 2, task_steps: 50, eval_episodes: 4}}\n\
         bench: {{toy: {{work_ms: {work_ms}}}}}\nmethods:\n  sum: {{kind: toy_sum, params: {{babble_steps: 20}}}}\n{slurm}"
    )
}

fn squeue(name: &str, state: &str) -> Vec<String> {
    let o = Command::new("squeue").args(["-h", "-r", "-t", state, &format!("--name=arlpipe-{name}"), "-o", "%i"]).output().unwrap();
    String::from_utf8_lossy(&o.stdout).lines().map(|l| l.trim().to_string()).filter(|l| !l.is_empty()).collect()
}

fn outputs(cache: &Path) -> Vec<(String, serde_json::Value)> {
    published(cache)
}

#[test]
fn quickstart_through_slurm_gives_the_bytes_of_a_local_run() {
    if !cluster_up() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("pipelines/quickstart.yaml");
    let file = file.to_str().unwrap();
    let (local, cluster) = (dir.path().join("local"), dir.path().join("cluster"));
    let reports = dir.path().join("reports");
    let a = arlpipe(&local, &["--reports", reports.to_str().unwrap(), "run", file], &[]);
    assert_eq!(a.code, 0, "local run: {}", a.stderr);
    let b = arlpipe(&cluster, &["--reports", reports.to_str().unwrap(), "run", file, "--executor", "slurm", "--poll-max", "2"], &[]);
    assert_eq!(b.code, 0, "slurm run: {}\n{}", b.stdout, b.stderr);
    assert!(b.stderr.contains("slurm: submitted"), "{}", b.stderr);
    assert!(b.stdout.contains("report: "), "a slurm run ends with its report like a local one: {}", b.stdout);
    let (x, y) = (outputs(&local), outputs(&cluster));
    assert!(x.len() > 20, "quickstart has its stages: {}", x.len());
    assert_eq!(x, y, "every stage's outputs are byte-identical (same digests) wherever it ran");
}

#[test]
fn a_stage_killed_by_scancel_is_reported_failed_and_retried() {
    if !cluster_up() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let file = write(dir.path(), "p.yaml", &toy("slurm-kill", 3000, "slurm: {retries: 1}\n"));
    let child = command(&cache, &["run", &file, "--executor", "slurm", "--poll-max", "1"], &[])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Cancel the first task that starts running (the babbling stage).
    let clock = Instant::now();
    let victim = loop {
        if let Some(id) = squeue("slurm-kill", "RUNNING").into_iter().next() {
            break id;
        }
        assert!(clock.elapsed() < Duration::from_secs(60), "no task started within a minute");
        std::thread::sleep(Duration::from_millis(200));
    };
    assert!(Command::new("scancel").arg(&victim).status().unwrap().success());
    let out = child.wait_with_output().unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "the retry succeeds: {stdout}\n{stderr}");
    let line = stderr.lines().find(|l| l.contains(&format!("job {victim} CANCELLED"))).unwrap_or_else(|| panic!("no failure line for {victim}: {stderr}"));
    assert!(line.contains("retrying (attempt 2 of 2)") && line.contains("log /"), "{line}");
    // Only the cancelled task counts as a failure; the stages waiting for it are resubmitted
    // without a failure line of their own.
    assert_eq!(stderr.matches("retrying").count(), 1, "{stderr}");
    assert!(stdout.contains("computed 7, published by another run 0, failed 0, not run 0"), "{stdout}");
}

#[test]
fn a_second_run_after_detach_submits_nothing_new_and_status_sees_the_queue() {
    if !cluster_up() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let file = write(dir.path(), "p.yaml", &toy("slurm-detach", 1500, ""));
    let first = arlpipe(&cache, &["run", &file, "--executor", "slurm", "--detach"], &[]);
    assert_eq!(first.code, 0, "{}", first.stderr);
    assert!(first.stderr.contains("slurm: submitted 7 stages"), "{}", first.stderr);
    let ledger = cache.join("slurm/arlpipe-slurm-detach/jobs.jsonl");
    let arrays = std::fs::read_to_string(&ledger).unwrap().lines().count();
    let second = arlpipe(&cache, &["run", &file, "--executor", "slurm", "--detach"], &[]);
    assert_eq!(second.code, 0, "{}", second.stderr);
    assert!(!second.stderr.contains("slurm: submitted"), "nothing new is submitted: {}", second.stderr);
    assert!(second.stderr.contains("7 stages are already queued or running"), "{}", second.stderr);
    assert_eq!(std::fs::read_to_string(&ledger).unwrap().lines().count(), arrays);
    let status = arlpipe(&cache, &["status", &file], &[]);
    assert_eq!(status.code, 0, "{}", status.stderr);
    let queued_or_running: usize = status
        .stdout
        .lines()
        .skip(2)
        .map(|l| l.split_whitespace().skip(2).take(2).map(|n| n.parse::<usize>().unwrap()).sum::<usize>())
        .sum();
    assert!(queued_or_running > 0, "status sees the queued stages: {}", status.stdout);
    // An attached run collects what the detached one queued.
    let last = arlpipe(&cache, &["run", &file, "--executor", "slurm", "--poll-max", "1"], &[]);
    assert_eq!(last.code, 0, "{}", last.stderr);
    assert!(!last.stderr.contains("slurm: submitted"), "{}", last.stderr);
    assert_eq!(std::fs::read_to_string(&ledger).unwrap().lines().count(), arrays);
    let done = arlpipe(&cache, &["status", &file], &[]);
    for l in done.stdout.lines().skip(2) {
        let n: Vec<usize> = l.split_whitespace().skip(1).map(|n| n.parse().unwrap()).collect();
        assert_eq!(n[1..], [0, 0, 0, 0], "everything cached: {}", done.stdout);
    }
}

#[test]
fn a_partition_that_does_not_exist_is_a_usage_error_naming_the_real_ones() {
    if !cluster_up() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "p.yaml", &toy("slurm-partition", 0, "slurm: {partition: nosuchpart}\n"));
    let out = arlpipe(&dir.path().join("cache"), &["run", &file, "--executor", "slurm"], &[]);
    assert_eq!(out.code, 2, "{}", out.stderr);
    assert!(out.stderr.contains("slurm partition `nosuchpart` does not exist on this cluster (it has: "), "{}", out.stderr);
    assert!(out.stderr.contains("slurm.partition"), "says what to fix: {}", out.stderr);
}

#[test]
fn no_sbatch_on_path_is_a_usage_error_that_says_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let empty = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "p.yaml", &toy("slurm-nopath", 0, ""));
    let out = arlpipe(&dir.path().join("cache"), &["run", &file, "--executor", "slurm"], &[("PATH", empty.path().to_str().unwrap())]);
    assert_eq!(out.code, 2, "{}", out.stderr);
    assert!(out.stderr.contains("`sbatch` is not on PATH"), "{}", out.stderr);
}

#[test]
fn a_worker_whose_cache_is_not_there_says_the_cache_must_be_shared() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "p.yaml", &toy("slurm-worker", 0, ""));
    let plan = common::plan_json(&dir.path().join("planned"), &file, &[]);
    let key = plan[0]["key"].as_str().unwrap().to_string();
    let out = arlpipe(&dir.path().join("not-mounted"), &["worker", &file, "--stage", &key], &[]);
    assert_eq!(out.code, 2, "{}", out.stderr);
    assert!(out.stderr.contains("has no objects/ directory") && out.stderr.contains("shared"), "{}", out.stderr);
    assert!(!dir.path().join("not-mounted").exists(), "the worker creates no cache of its own");
    // A key this build does not know (another binary or pipeline file submitted it).
    std::fs::create_dir_all(dir.path().join("planned/objects")).unwrap();
    let other = "ab".repeat(32);
    let out = arlpipe(&dir.path().join("planned"), &["worker", &file, "--stage", &other], &[]);
    assert_eq!(out.code, 2, "{}", out.stderr);
    assert!(out.stderr.contains("differs from the ones that submitted it"), "{}", out.stderr);
}

#[test]
fn slurm_section_errors_point_at_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "p.yaml", &toy("slurm-spec", 0, "slurm:\n  retries: 2\n  kinds:\n    trian: {time: \"01:00:00\"}\n"));
    let out = arlpipe(&dir.path().join("cache"), &["plan", &file], &[]);
    assert_eq!(out.code, 2, "{}", out.stderr);
    assert!(out.stderr.contains("p.yaml:11:") && out.stderr.contains("`slurm.kinds.trian` is not a stage kind (valid: babble, init, train, eval, score, curve, reference)"), "{}", out.stderr);
    let file = write(dir.path(), "q.yaml", &toy("slurm-spec", 0, "slurm: {mem: lots}\n"));
    let out = arlpipe(&dir.path().join("cache"), &["plan", &file], &[]);
    assert_eq!(out.code, 2, "{}", out.stderr);
    assert!(out.stderr.contains("`slurm.mem` = `lots` is not a Slurm size"), "{}", out.stderr);
}
