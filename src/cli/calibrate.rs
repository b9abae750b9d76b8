//! `arlpipe calibrate`: measures the machine's yardstick and keeps it per host in the cache.

use super::global::{Failure, Global};
use anyhow::anyhow;
use arlpipe::pipeline::calibrate;

/// Arguments of `arlpipe calibrate`.
#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {
    #[command(flatten)]
    pub places: super::Places,
    /// CPU seconds to spend measuring (0.1 ..= 600).
    #[arg(long, default_value_t = 3.0)]
    pub seconds: f64,
}

/// Runs `arlpipe calibrate`.
pub fn calibrate(g: &Global, a: CalibrateArgs) -> Result<(), Failure> {
    if !(0.1..=600.0).contains(&a.seconds) {
        return Err(Failure::usage(anyhow!("--seconds {} is out of range (valid: 0.1 ..= 600)", a.seconds)));
    }
    let y = calibrate::measure(a.seconds);
    let before = calibrate::load(&g.cache, &y.host);
    let path = calibrate::save(&g.cache, &y).map_err(|e| Failure::run(anyhow!("cannot write the yardstick into {}: {e}", g.cache.display())))?;
    let [m, k, n] = y.shape;
    println!(
        "yardstick of {}: {:.1} GFLOP/s (one thread, f32 product {m}×{k}×{n} through the learners' gemm, best of 5 rounds, {} products)",
        y.host, y.gflops, y.repeats
    );
    if let Some(bw) = y.bandwidth {
        println!(
            "memory bandwidth: {:.1} GB/s on one thread, {:.1} GB/s on {} threads (a ← b + s·c over {} MB)",
            bw.one_thread_gbs,
            bw.all_cores_gbs,
            bw.threads,
            bw.bytes / 1_000_000
        );
        if let Some(levels) = bw.by_working_set_gbs {
            let w = arlpipe::compute::WORKING_SETS;
            let each: Vec<String> = levels.iter().zip(w).map(|(g, w)| format!("{g:.1} GB/s over {:.2} MiB", w as f64 / (1 << 20) as f64)).collect();
            println!("by working set (one thread; the roofline counts each pass at its own): {}", each.join(", "));
        }
    }
    if let Some(b) = before {
        let bw = b.bandwidth.map(|bw| format!(", {:.1} GB/s on one thread", bw.one_thread_gbs)).unwrap_or_default();
        println!("before: {:.1} GFLOP/s{bw}", b.gflops);
    }
    println!("saved: {}", path.display());
    Ok(())
}
