//! `arlpipe calibrate`: measures the machine's yardstick and keeps it per host in the cache.

use super::{Failure, Global};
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
    if let Some(b) = before {
        println!("before: {:.1} GFLOP/s", b.gflops);
    }
    println!("saved: {}", path.display());
    Ok(())
}
