//! The machine's yardstick: how fast one thread runs the f32 product the learners are made
//! of, so that a stage's FLOP rate can be read as a share of what this machine can do.
//!
//! The product is the learn bench's reference (`benches/learn.rs`, `bench_reference`): 64
//! rows × 1200 inputs × 256 units, PO's first layer, through the learners' own
//! `learn::nn::gemm`, timed on the calling thread's CPU clock (so other load on the machine
//! slows it less than a wall clock would). `arlpipe calibrate` measures it and keeps it per
//! host under `CACHE/calibration/HOST.json`.
//!
//! Beside it, the memory bandwidth ([`Bandwidth`]): a streaming pass a ← b + s·c over
//! arrays far larger than the caches, on one thread (CPU clock) and on every core (wall
//! clock). With both, a stage's *roofline* is its products' FLOPs at the yardstick plus its
//! memory-bound passes' bytes (`learn::nn::bytes_done`) at one thread's bandwidth: the
//! least CPU time the stage could take on this host.

use super::store::{host_name, now_ms};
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
}

impl Yardstick {
    /// The least CPU seconds `flops` of products and `bytes` of memory-bound passes take on
    /// this host: FLOPs at the yardstick plus bytes at one thread's bandwidth (None without
    /// a measured bandwidth).
    pub fn roofline_seconds(&self, flops: u64, bytes: u64) -> Option<f64> {
        let bw = self.bandwidth?;
        Some(flops as f64 / (self.gflops * 1e9) + bytes as f64 / (bw.one_thread_gbs * 1e9))
    }
}

/// Arrays of the bandwidth pass: 3 × 64 MiB, beyond any last-level cache of the machines
/// this runs on.
const STREAM_ELEMENTS: usize = 16 << 20;

/// The pass a ← b + s·c over equal slices.
fn stream(a: &mut [f32], b: &[f32], c: &[f32], s: f32) {
    crate::learn::nn::wide_pass(|| {
        for ((a, b), c) in a.iter_mut().zip(b).zip(c) {
            *a = b + s * c;
        }
    });
}

/// Measures the bandwidth for about `seconds` (half on one thread, half on every core),
/// the best of 5 rounds each.
pub fn measure_bandwidth(seconds: f64) -> Bandwidth {
    let n = STREAM_ELEMENTS;
    let (mut a, b, c) = (vec![0.0f32; n], vec![1.0f32; n], vec![2.0f32; n]);
    let bytes_per_pass = 12.0 * n as f64;
    let best_of = |round: &mut dyn FnMut() -> (f64, usize)| {
        let mut best = 0.0f64;
        for _ in 0..5 {
            let (secs, passes) = round();
            best = best.max(passes as f64 * bytes_per_pass / secs.max(1e-9) / 1e9);
        }
        best
    };
    stream(&mut a, &b, &c, 0.5);
    let one = best_of(&mut || {
        let start = thread_cpu_seconds();
        let mut passes = 0;
        while thread_cpu_seconds() - start < seconds / 10.0 || passes == 0 {
            stream(&mut a, &b, &c, 0.5);
            passes += 1;
        }
        (thread_cpu_seconds() - start, passes)
    });
    let threads = std::thread::available_parallelism().map(|t| t.get()).unwrap_or(1);
    let part = n.div_ceil(threads);
    let all = best_of(&mut || {
        let start = std::time::Instant::now();
        let mut passes = 0;
        while start.elapsed().as_secs_f64() < seconds / 10.0 || passes == 0 {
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
    Bandwidth { one_thread_gbs: one, all_cores_gbs: all, threads, bytes: 3 * 4 * n }
}

pub use crate::learn::threads::thread_cpu_seconds;

/// Times the product for about `seconds` of CPU time (after a short warm-up); the best of
/// 5 rounds, since a round can only be slowed down by the rest of the machine; then the
/// bandwidth for a third of that again ([`measure_bandwidth`]).
pub fn measure(seconds: f64) -> Yardstick {
    let (m, k, n) = (64, 1200, 256);
    let a: Vec<f32> = (0..m * k).map(|i| ((i * 7919) % 1000) as f32 / 1000.0).collect();
    let b: Vec<f32> = (0..k * n).map(|i| ((i * 104_729) % 1000) as f32 / 1000.0 - 0.5).collect();
    let mut c = vec![0.0f32; m * n];
    let flops = 2.0 * (m * k * n) as f64;
    let mut product = || crate::learn::nn::gemm(m, k, n, 1.0, &a, false, &b, false, 0.0, &mut c);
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
        let r = Yardstick { gflops: 100.0, bandwidth: Some(Bandwidth { one_thread_gbs: 10.0, ..bw }), ..y.clone() };
        assert!((r.roofline_seconds(100_000_000_000, 10_000_000_000).unwrap() - 2.0).abs() < 1e-9);
        assert_eq!(Yardstick { bandwidth: None, ..y.clone() }.roofline_seconds(1, 1), None);
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(load(dir.path(), &y.host), None);
        save(dir.path(), &y).unwrap();
        assert_eq!(load(dir.path(), &y.host), Some(y));
    }
}
