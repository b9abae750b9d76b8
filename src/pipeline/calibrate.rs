//! The machine's yardstick: how fast one thread runs the f32 product the learners are made
//! of, so that a stage's FLOP rate can be read as a share of what this machine can do.
//!
//! The product is the learn bench's reference (`benches/learn.rs`, `bench_reference`): 64
//! rows × 1200 inputs × 256 units, PO's first layer, through the learners' own
//! `compute::gemm`, timed on the calling thread's CPU clock (so other load on the machine
//! slows it less than a wall clock would). `arlpipe calibrate` measures it and keeps it per
//! host under `CACHE/calibration/HOST.json`.
//!
//! Beside it, the memory bandwidth ([`Bandwidth`]): a streaming pass a ← b + s·c over
//! arrays far larger than the caches, on one thread (CPU clock) and on every core (wall
//! clock), and on one thread over each working set of `compute::WORKING_SETS` (one that
//! stays in a core's cache, one in the last-level cache, one beyond). With both, a stage's
//! *roofline* is its products' FLOPs at the yardstick plus its memory-bound passes' bytes
//! (`compute::bytes_by_working_set`) each at one thread's bandwidth over their working
//! set: the least CPU time the stage could take on this host.

use crate::host::{host_name, now_ms};
use std::path::{Path, PathBuf};

/// One measurement of the yardstick on one host.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Yardstick {
    /// The host it was measured on.
    pub host: String,
    /// Single-thread f32 product speed (GFLOP/s).
    pub gflops: f64,
    /// The product's shape, rows × inner × columns.
    pub shape: [usize; 3],
    /// Products timed.
    pub repeats: usize,
    /// When, milliseconds since the Unix epoch.
    pub measured_unix_ms: u64,
    /// The memory bandwidth, where measured (files of before 2027-01 have none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bandwidth: Option<Bandwidth>,
}

/// Streaming memory bandwidth of a host: bytes read plus written per second by the pass
/// a ← b + s·c (12 bytes per element; the write-allocate reads of a are not counted).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Bandwidth {
    /// One thread, on its CPU clock (GB/s, 1e9 bytes).
    pub one_thread_gbs: f64,
    /// Every core at once (`threads` threads, each its own part), on the wall clock (GB/s).
    pub all_cores_gbs: f64,
    /// The threads of `all_cores_gbs`.
    pub threads: usize,
    /// Bytes of the three arrays together.
    pub bytes: usize,
    /// One thread's bandwidth (GB/s) over the working sets of `compute::WORKING_SETS`,
    /// where measured (not before 2026-12-17's fourth session).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub by_working_set_gbs: Option<[f64; 3]>,
}

impl Yardstick {
    /// The least CPU seconds `flops` of products and the memory-bound passes' `bytes` take
    /// on this host: FLOPs at the yardstick plus [`Yardstick::memory_seconds`] (None without
    /// a measured bandwidth).
    pub fn roofline_seconds(&self, flops: u64, bytes: &Bytes) -> Option<f64> {
        Some(flops as f64 / (self.gflops * 1e9) + self.memory_seconds(bytes)?)
    }

    /// The least CPU seconds of the memory-bound passes' `bytes`: by working set at one
    /// thread's bandwidth over it where both were recorded, else all at the streaming
    /// bandwidth (None without a measured bandwidth).
    pub fn memory_seconds(&self, bytes: &Bytes) -> Option<f64> {
        let bw = self.bandwidth?;
        Some(match (bytes.by_working_set, bw.by_working_set_gbs) {
            (Some(levels), Some(gbs)) => levels.iter().zip(gbs).map(|(&b, g)| b as f64 / (g * 1e9)).sum(),
            _ => bytes.total as f64 / (bw.one_thread_gbs * 1e9),
        })
    }
}

/// A stage's memory-bound bytes as its manifest records them (`Timing`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bytes {
    /// All of them.
    pub total: u64,
    /// By the working set of their passes (`compute::WORKING_SETS`), where recorded.
    pub by_working_set: Option<[u64; 3]>,
}

/// Elements of each array of the streaming pass: three of them fill the largest working set
/// of `compute::WORKING_SETS` (3 × 64 MiB), beyond any last-level cache of the machines
/// this runs on, so one thread's pass over them is also that working set's bandwidth.
const STREAM_ELEMENTS: usize = crate::compute::WORKING_SETS[2] / 12;

/// The pass a ← b + s·c over equal slices.
fn stream(a: &mut [f32], b: &[f32], c: &[f32], s: f32) {
    crate::compute::wide_pass(|| {
        for ((a, b), c) in a.iter_mut().zip(b).zip(c) {
            *a = b + s * c;
        }
    });
}

/// GB/s of `round` (which runs passes of `bytes_per_pass` and returns its seconds and
/// passes): the best of 5 rounds, since a round can only be slowed down by the rest of the
/// machine.
fn best_of_5(bytes_per_pass: f64, mut round: impl FnMut() -> (f64, usize)) -> f64 {
    let mut best = 0.0f64;
    for _ in 0..5 {
        let (secs, passes) = round();
        best = best.max(passes as f64 * bytes_per_pass / secs.max(1e-9) / 1e9);
    }
    best
}

/// One thread's bandwidth of the pass over `a`, `b`, `c` on its CPU clock, rounds of
/// `round_seconds` ([`best_of_5`]).
fn one_thread_gbs(a: &mut [f32], b: &[f32], c: &[f32], round_seconds: f64) -> f64 {
    stream(a, b, c, 0.5);
    let gbs = best_of_5(12.0 * a.len() as f64, || {
        let start = thread_cpu_seconds();
        let mut passes = 0;
        while thread_cpu_seconds() - start < round_seconds || passes == 0 {
            stream(a, b, c, 0.5);
            passes += 1;
        }
        (thread_cpu_seconds() - start, passes)
    });
    std::hint::black_box(&a);
    gbs
}

/// Measures the bandwidth for about `seconds`: a third on one thread over the two smaller
/// working sets of `compute::WORKING_SETS`, a third on one thread over the streaming
/// arrays (the largest working set), a third on every core; the best of 5 rounds each.
pub fn measure_bandwidth(seconds: f64) -> Bandwidth {
    let round = seconds / 3.0 / 5.0;
    let mut by_working_set = [0.0; 3];
    for (level, ws) in crate::compute::WORKING_SETS[..2].iter().enumerate() {
        let n = ws / 12;
        let (mut a, b, c) = (vec![0.0f32; n], vec![1.0f32; n], vec![2.0f32; n]);
        by_working_set[level] = one_thread_gbs(&mut a, &b, &c, round / 2.0);
    }
    let n = STREAM_ELEMENTS;
    let (mut a, b, c) = (vec![0.0f32; n], vec![1.0f32; n], vec![2.0f32; n]);
    let one = one_thread_gbs(&mut a, &b, &c, round);
    by_working_set[2] = one;
    let threads = std::thread::available_parallelism().map(|t| t.get()).unwrap_or(1);
    let part = n.div_ceil(threads);
    let all = best_of_5(12.0 * n as f64, || {
        let start = std::time::Instant::now();
        let mut passes = 0;
        while start.elapsed().as_secs_f64() < round || passes == 0 {
            std::thread::scope(|s| {
                for ((a, b), c) in a.chunks_mut(part).zip(b.chunks(part)).zip(c.chunks(part)) {
                    s.spawn(move || stream(a, b, c, 0.5));
                }
            });
            passes += 1;
        }
        (start.elapsed().as_secs_f64(), passes)
    });
    std::hint::black_box(&a);
    Bandwidth { one_thread_gbs: one, all_cores_gbs: all, threads, bytes: 3 * 4 * n, by_working_set_gbs: Some(by_working_set) }
}

pub use crate::compute::thread_cpu_seconds;

/// Times the product for about `seconds` of CPU time (after a short warm-up); the best of
/// 5 rounds, since a round can only be slowed down by the rest of the machine; then the
/// bandwidth for a third of that again ([`measure_bandwidth`]).
pub fn measure(seconds: f64) -> Yardstick {
    let (m, k, n) = (64, 1200, 256);
    let a: Vec<f32> = (0..m * k).map(|i| ((i * 7919) % 1000) as f32 / 1000.0).collect();
    let b: Vec<f32> = (0..k * n).map(|i| ((i * 104_729) % 1000) as f32 / 1000.0 - 0.5).collect();
    let mut c = vec![0.0f32; m * n];
    let flops = 2.0 * (m * k * n) as f64;
    let mut product = || crate::compute::gemm(m, k, n, 1.0, &a, false, &b, false, 0.0, &mut c);
    for _ in 0..20 {
        product();
    }
    let (mut best, mut repeats) = (0.0f64, 0usize);
    for _ in 0..5 {
        let start = thread_cpu_seconds();
        let mut done = 0usize;
        while thread_cpu_seconds() - start < seconds / 5.0 || done == 0 {
            product();
            done += 1;
        }
        best = best.max(done as f64 * flops / (thread_cpu_seconds() - start).max(1e-9) / 1e9);
        repeats += done;
    }
    std::hint::black_box(&c);
    let bandwidth = Some(measure_bandwidth(seconds / 3.0));
    Yardstick { host: host_name(), gflops: best, shape: [m, k, n], repeats, measured_unix_ms: now_ms(), bandwidth }
}

/// Where a host's yardstick is kept in cache `root`.
pub fn path(root: &Path, host: &str) -> PathBuf {
    root.join("calibration").join(format!("{host}.json"))
}

/// Writes `y` for its host (atomically: a reader never sees half a file).
pub fn save(root: &Path, y: &Yardstick) -> std::io::Result<PathBuf> {
    let p = path(root, &y.host);
    let dir = p.parent().unwrap_or(root);
    std::fs::create_dir_all(dir)?;
    let tmp = dir.join(format!(".{}.{}", y.host, std::process::id()));
    std::fs::write(&tmp, serde_json::to_vec_pretty(y).map_err(std::io::Error::other)?)?;
    std::fs::rename(&tmp, &p)?;
    Ok(p)
}

/// The yardstick of `host` kept in cache `root`, if it was measured.
pub fn load(root: &Path, host: &str) -> Option<Yardstick> {
    serde_json::from_slice(&std::fs::read(path(root, host)).ok()?).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_measurement_is_positive_and_survives_a_save_and_load() {
        let y = measure(0.05);
        assert!(y.gflops > 0.1 && y.repeats >= 5, "{y:?}");
        let bw = y.bandwidth.expect("measured");
        assert!(bw.one_thread_gbs > 0.1 && bw.all_cores_gbs > 0.1 && bw.threads >= 1, "{bw:?}");
        // A yardstick of 100 GFLOP/s and 10 GB/s: 1e11 FLOPs take 1 s, 1e10 bytes 1 s.
        let levels = bw.by_working_set_gbs.expect("measured by working set");
        assert!(levels.iter().all(|&g| g > 0.1), "{levels:?}");
        let r = Yardstick { gflops: 100.0, bandwidth: Some(Bandwidth { one_thread_gbs: 10.0, by_working_set_gbs: None, ..bw }), ..y.clone() };
        let all = Bytes { total: 10_000_000_000, by_working_set: None };
        assert!((r.roofline_seconds(100_000_000_000, &all).unwrap() - 2.0).abs() < 1e-9);
        assert_eq!(Yardstick { bandwidth: None, ..y.clone() }.roofline_seconds(1, &all), None);
        // By working set: 40 GB/s in a core's cache, 20 in the last level, 10 beyond; 4 GB
        // at each level take 0.1 + 0.2 + 0.4 s. Without levels recorded, all 12 GB stream.
        let r = Yardstick { bandwidth: Some(Bandwidth { by_working_set_gbs: Some([40.0, 20.0, 10.0]), ..r.bandwidth.unwrap() }), ..r };
        let levels = Bytes { total: 12_000_000_000, by_working_set: Some([4_000_000_000; 3]) };
        assert!((r.memory_seconds(&levels).unwrap() - 0.7).abs() < 1e-9);
        assert!((r.memory_seconds(&Bytes { by_working_set: None, ..levels }).unwrap() - 1.2).abs() < 1e-9);
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(load(dir.path(), &y.host), None);
        save(dir.path(), &y).unwrap();
        assert_eq!(load(dir.path(), &y.host), Some(y));
    }
}
