//! `arlpipe status` without a file: the pipelines the cache has run (its index,
//! `pipeline::recorded_pipelines`), each with how much of it is cached now.

use super::global::{Failure, Global};
use anyhow::anyhow;
use arlpipe::pipeline::{PlanOptions, StageState, Store, classify, default_registry, recorded_pipelines};
use std::collections::BTreeSet;
use std::io::Write;
use std::time::Duration;

/// `42 s`, `17 min`, `3 h` or `5 days` ago.
fn ago(unix_ms: u64) -> String {
    let s = arlpipe::host::now_ms().saturating_sub(unix_ms) / 1000;
    match s {
        0..120 => format!("{s} s ago"),
        120..7200 => format!("{} min ago", s / 60),
        7200..172800 => format!("{} h ago", s / 3600),
        _ => format!("{} days ago", s / 86400),
    }
}

/// Prints one line per recorded pipeline: name, file, cached stages of its current graph,
/// and when it last ran.
pub fn status_all(g: &Global) -> Result<(), Failure> {
    let store = Store::read_only(&g.cache);
    let records = recorded_pipelines(&store);
    let mut w = std::io::BufWriter::new(std::io::stdout().lock());
    let io = |e: std::io::Error| Failure::run(anyhow!("cannot write: {e}"));
    if records.is_empty() {
        writeln!(
            w,
            "no pipeline has run on the cache {} (every `arlpipe run` records its pipeline in {}/pipelines/; `arlpipe status FILE` shows any pipeline's stages)",
            g.cache.display(),
            g.cache.display()
        )
        .map_err(io)?;
        return w.flush().map_err(io);
    }
    writeln!(w, "pipelines run on the cache {} (the most recent first):", g.cache.display()).map_err(io)?;
    let registry = default_registry();
    let opts = PlanOptions { verify: false, reasons: false, force: BTreeSet::new(), lease_ttl: Duration::from_secs(30) };
    for r in &records {
        let now = match super::session::load(std::path::Path::new(&r.file), &[], &registry) {
            Ok(graph) => {
                let states = classify(&graph, &store, &opts);
                let cached = states.iter().filter(|s| **s == StageState::Cached).count();
                let running = states.iter().filter(|s| matches!(s, StageState::Running(_))).count();
                let running = if running > 0 { format!(", {running} running") } else { String::new() };
                format!("{cached}/{} stages cached{running}", graph.stages.len())
            }
            Err(_) if !std::path::Path::new(&r.file).exists() => "the file is gone".to_string(),
            Err(_) => "the file no longer loads (`arlpipe plan FILE` says why)".to_string(),
        };
        writeln!(w, "  {:<20} {}  {now}; last run {} on {}", r.name, r.file, ago(r.last_run_unix_ms), r.host).map_err(io)?;
    }
    w.flush().map_err(io)
}
