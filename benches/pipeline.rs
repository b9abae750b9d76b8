//! Engine overhead through the binary (criterion): `arlpipe plan` and a fully cached
//! `arlpipe run` of a 10,220-stage toy pipeline (target: each < 1 s), and a run that computes
//! 992 toy stages on a fresh cache (per-stage scheduler overhead = time / 992; target < 1 ms).
//! Toy stages compute in microseconds, so these times are the engine's: spec, graph, keys,
//! cache look-ups and digests, leases, staging, publishing.
//!
//! `cargo bench --bench pipeline`

use criterion::{Criterion, criterion_group, criterion_main};
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// A toy pipeline: `seeds` seeds × `points` grid points × (init + 4 train + 10 eval) + a
/// babble per seed.
fn toy_pipeline(seeds: usize, points: usize) -> String {
    let seeds: Vec<String> = (1..=seeds).map(|s| s.to_string()).collect();
    let lrs: Vec<String> = (1..=points).map(|i| format!("{:.3}", i as f64 * 0.01)).collect();
    format!(
        "name: bench\nbenchmarks: [toy]\nseeds: [{}]\ndefaults: {{tasks: 4, task_steps: 10, eval_episodes: 2}}\n\
         methods:\n  sum:\n    kind: toy_sum\n    params: {{babble_steps: 10}}\n    grid: {{lr: [{}]}}\n",
        seeds.join(", "),
        lrs.join(", ")
    )
}

fn arlpipe(cache: &Path, args: &[&str]) -> Duration {
    let t = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_arlpipe")).arg("--cache").arg(cache).args(args).output().unwrap();
    let elapsed = t.elapsed();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    elapsed
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.yaml");
    std::fs::write(&big, toy_pipeline(20, 34)).unwrap();
    let big = big.to_str().unwrap();
    let small = dir.path().join("small.yaml");
    std::fs::write(&small, toy_pipeline(2, 33)).unwrap();
    let small = small.to_str().unwrap();
    let cache = dir.path().join("cache");

    let mut g = c.benchmark_group("pipeline");
    g.sample_size(10).measurement_time(Duration::from_secs(8)).warm_up_time(Duration::from_secs(1));
    g.bench_function("plan_10220_stages_empty_cache", |b| {
        b.iter_custom(|n| (0..n).map(|_| arlpipe(&cache, &["plan", big])).sum())
    });
    arlpipe(&cache, &["run", big]);
    g.bench_function("plan_10220_stages_all_cached", |b| {
        b.iter_custom(|n| (0..n).map(|_| arlpipe(&cache, &["plan", big])).sum())
    });
    g.bench_function("run_10220_stages_all_cached_verified", |b| {
        b.iter_custom(|n| (0..n).map(|_| arlpipe(&cache, &["run", big])).sum())
    });
    let mut fresh = 0;
    g.bench_function("run_992_stages_fresh_cache", |b| {
        b.iter_custom(|n| {
            (0..n)
                .map(|_| {
                    fresh += 1;
                    let c = dir.path().join(format!("fresh{fresh}"));
                    let t = arlpipe(&c, &["run", small]);
                    let _ = std::fs::remove_dir_all(&c);
                    t
                })
                .sum()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
