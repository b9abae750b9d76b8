//! Crash safety and concurrency, end to end through the binary: `kill -9` of a run at random
//! moments followed by a new run gives the results of an uninterrupted run with no corrupt
//! entry, and two runs on one cache compute each stage exactly once.

mod common;

use common::*;
use rand::{Rng, SeedableRng};
use std::collections::BTreeSet;
use std::time::Duration;

#[test]
fn kill_9_at_random_moments_then_a_new_run_matches_an_uninterrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    // ~62 stages of 8 ms on 2 jobs: an uninterrupted run takes ~0.3 s.
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 8));
    let reference = dir.path().join("reference");
    // One job here, two below: the results do not depend on the schedule either.
    assert_eq!(arlpipe(&reference, &["run", &file, "--jobs", "1"], &[]).code, 0);
    let expected = published(&reference);
    assert_eq!(expected.len(), TOY_STAGES);

    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    for round in 0..3 {
        let cache = dir.path().join(format!("killed{round}"));
        // Kill it several times at random moments, each time resuming the same cache.
        for _ in 0..3 {
            let mut child = command(&cache, &["run", &file, "--jobs", "2"], &[]).stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null()).spawn().unwrap();
            std::thread::sleep(Duration::from_millis(rng.random_range(5..200)));
            child.kill().unwrap(); // SIGKILL on Unix
            child.wait().unwrap();
        }
        let resumed = arlpipe(&cache, &["run", &file, "--jobs", "2"], &[]);
        assert_eq!(resumed.code, 0, "{}", resumed.stderr);
        assert!(!resumed.stderr.contains("corrupt"), "a killed run left a corrupt entry: {}", resumed.stderr);
        assert_eq!(published(&cache), expected, "round {round}: results differ from the uninterrupted run");
        assert!(temp_entries(&cache).is_empty(), "temp dirs of killed runs are left: {:?}", temp_entries(&cache));
        let leases: Vec<_> = std::fs::read_dir(cache.join("leases")).unwrap().collect();
        assert!(leases.is_empty(), "leases are left behind");
    }
}

#[test]
fn two_concurrent_runs_on_one_cache_execute_each_stage_once() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let log = dir.path().join("log");
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 5));
    let env = [("ARLPIPE_TOY_LOG", log.to_str().unwrap())];
    let spawn = || command(&cache, &["run", &file, "--jobs", "2"], &env).output();
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(spawn);
        let b = s.spawn(spawn);
        (a.join().unwrap().unwrap(), b.join().unwrap().unwrap())
    });
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    assert!(b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
    let lines = log_lines(&log);
    let keys: BTreeSet<&str> = lines.iter().map(|l| l.split(' ').nth(1).unwrap()).collect();
    assert_eq!(keys.len(), TOY_STAGES, "some stage was not computed");
    assert_eq!(lines.len(), TOY_STAGES, "some stage was computed twice");
    let by_other = |o: &std::process::Output| String::from_utf8_lossy(&o.stdout).to_string();
    // Both runs report every stage as theirs or the other's, and none failed.
    for o in [&a, &b] {
        assert!(by_other(o).contains("failed 0, not run 0"), "{}", by_other(o));
    }
    assert_eq!(published(&cache).len(), TOY_STAGES);
}

/// Ctrl-C (SIGINT) of a running `arlpipe run`: one line says what finished, what was
/// interrupted and that the next run resumes; the run's leases and temp folders are gone
/// before it exits with 130; the same command then completes the pipeline.
#[test]
fn ctrl_c_says_what_finished_releases_leases_and_temp_folders_and_exits_130() {
    let dir = tempfile::tempdir().unwrap();
    // stages of 400 ms on 2 jobs: the run would take ~13 s; the interrupt comes in the first
    // second or two
    let file = write(dir.path(), "p.yaml", &toy_yaml("0.2", 400));
    let cache = dir.path().join("cache");
    let child = command(&cache, &["run", &file, "--jobs", "2"], &[])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until a stage has been published and another one is being computed (holds a lease).
    let clock = std::time::Instant::now();
    let leases = |c: &std::path::Path| std::fs::read_dir(c.join("leases")).map(|d| d.count()).unwrap_or(0);
    while published(&cache).is_empty() || leases(&cache) == 0 {
        assert!(clock.elapsed() < Duration::from_secs(30), "the run never got going");
        std::thread::sleep(Duration::from_millis(10));
    }
    // SAFETY: kill(2) on the pid of a child this test spawned and has not yet waited for.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    let line = stderr.lines().find(|l| l.starts_with("interrupted: ")).unwrap_or_else(|| panic!("no interrupted line: {stderr}"));
    let finished: usize = line["interrupted: ".len()..].split(' ').next().unwrap().parse().unwrap();
    assert!((1..TOY_STAGES).contains(&finished), "{line}");
    // The stages running when the signal came are named; under load both may have finished
    // (and been published) before the run handled it: then none is interrupted.
    assert!(line.contains("interrupted (toy/") || line.contains(", 0 interrupted"), "{line}");
    assert!(line.contains("not started") && line.contains("resume"), "{line}");
    assert!(temp_entries(&cache).is_empty(), "temp folders left: {:?}", temp_entries(&cache));
    assert_eq!(leases(&cache), 0, "leases left behind");
    assert!(published(&cache).len() >= finished);
    let resumed = arlpipe(&cache, &["run", &file, "--jobs", "2"], &[]);
    assert_eq!(resumed.code, 0, "{}", resumed.stderr);
    assert_eq!(published(&cache).len(), TOY_STAGES);
}
