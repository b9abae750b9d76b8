//! The machine's yardstick: how fast one thread runs the f32 product the learners are made
//! of, so that a stage's FLOP rate can be read as a share of what this machine can do.
//!
//! The product is the learn bench's reference (`benches/learn.rs`, `bench_reference`): 64
//! rows × 1200 inputs × 256 units, PO's first layer, through the learners' own
//! `learn::nn::gemm`, timed on the calling thread's CPU clock (so other load on the machine
//! slows it less than a wall clock would). `arlpipe calibrate` measures it and keeps it per
//! host under `CACHE/calibration/HOST.json`.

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
}

/// CPU time of the calling thread (seconds; 0 where the clock cannot be read).
pub fn thread_cpu_seconds() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `t` is a valid timespec for clock_gettime to write.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    if rc == 0 { t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9 } else { 0.0 }
}

/// Times the product for about `seconds` of CPU time (after a short warm-up); the best of
/// 5 rounds, since a round can only be slowed down by the rest of the machine.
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
    Yardstick { host: host_name(), gflops: best, shape: [m, k, n], repeats, measured_unix_ms: now_ms() }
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
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(load(dir.path(), &y.host), None);
        save(dir.path(), &y).unwrap();
        assert_eq!(load(dir.path(), &y.host), Some(y));
    }
}
