//! Threads inside a stage change no byte: a tiny pushing-objects pipeline (a DDQN+ER chain
//! and an ARL chain) run with `-j 1` (every pass on its stage's thread) and with `-j 4`
//! (idle cores lent to the running stages) gives the same bytes in every output file, and
//! the second run did split passes over helper threads.

mod common;

use common::*;

const TINY: &str = "\
name: tiny-threads
benchmarks: [po]
seeds: [5]
defaults: {tasks: 2, task_steps: 150, eval_episodes: 2}
methods:
  ddqn-er:
    kind: ddqn
    params: {replay: er, M: 300}
  arl:
    kind: arl
    params: {K: 64, C: 60, babble_steps: 120, babble_max_steps: 200, sleep_max_steps: 40}
";

/// Mean threads of the split passes of every computed stage whose run id contains `part`.
fn split_threads(cache: &std::path::Path, part: &str) -> Vec<f64> {
    published(cache)
        .into_iter()
        .filter_map(|(key, _)| {
            let m: serde_json::Value = serde_json::from_str(&arlpipe(cache, &["show", &key, "--json"], &[]).stdout).ok()?;
            let split = &m["timing"]["split"];
            (m["run_id"].as_str()?.contains(part) && split["seconds"].as_f64()? > 0.0)
                .then(|| split["thread_seconds"].as_f64().unwrap_or(0.0) / split["seconds"].as_f64().unwrap_or(1.0))
        })
        .collect()
}

#[test]
fn one_thread_and_four_give_the_same_bytes_in_every_output_file() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "tiny.yaml", TINY);
    let (one, four) = (dir.path().join("one"), dir.path().join("four"));
    for (cache, jobs) in [(&one, "1"), (&four, "4")] {
        let run = arlpipe(cache, &["run", &file, "-j", jobs], &[]);
        assert_eq!(run.code, 0, "-j {jobs}: {}{}", run.stdout, run.stderr);
    }
    let (a, b) = (outputs(&one), outputs(&four));
    assert!(a.len() >= 10, "{} stages", a.len());
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (id, files) in &a {
        assert_eq!(files, &b[id], "stage {id}: -j 1 and -j 4 wrote different bytes");
    }
    // The bytes were the same although passes did run on helpers: in the DDQN's training
    // (its layers' products, Adam) and in ARL's (the GMM's moments and component pass).
    for method in ["ddqn-er", "arl"] {
        let alone = split_threads(&one, &format!("{method}~"));
        assert!(!alone.is_empty() && alone.iter().all(|&t| (t - 1.0).abs() < 1e-9), "{method} with -j 1: {alone:?}");
        let lent = split_threads(&four, &format!("{method}~"));
        assert!(lent.iter().any(|&t| t > 1.2), "{method} with -j 4 never split a pass: {lent:?}");
    }
}
