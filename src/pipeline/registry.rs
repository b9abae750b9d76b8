//! Which [`StageRunner`] computes the stages of which benchmark. The binary's dispatch by
//! benchmark name happens here and nowhere else ([`default_registry`]).

use super::toy::ToyRunner;
use crate::protocol::{PaperStages, StageRunner};

/// Stage runners by the benchmark names each serves.
pub struct Registry {
    entries: Vec<(Vec<&'static str>, Box<dyn StageRunner>)>,
}

impl std::fmt::Debug for Registry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Registry").field("benchmarks", &self.benchmarks()).finish()
    }
}

impl Default for Registry {
    fn default() -> Self {
        Registry::new()
    }
}

impl Registry {
    /// A registry without runners.
    pub fn new() -> Registry {
        Registry { entries: Vec::new() }
    }

    /// Adds `runner` for the benchmarks `names`.
    pub fn with(mut self, names: &[&'static str], runner: Box<dyn StageRunner>) -> Registry {
        self.entries.push((names.to_vec(), runner));
        self
    }

    /// Every benchmark name served, in registration order.
    pub fn benchmarks(&self) -> Vec<&'static str> {
        self.entries.iter().flat_map(|(n, _)| n.iter().copied()).collect()
    }

    /// The index of the runner of `benchmark`, or an error listing the valid names.
    pub fn lookup(&self, benchmark: &str) -> Result<usize, String> {
        self.entries
            .iter()
            .position(|(names, _)| names.contains(&benchmark))
            .ok_or_else(|| format!("unknown benchmark `{benchmark}` (valid: {})", self.benchmarks().join(", ")))
    }

    /// The runner at `index` (from [`Registry::lookup`]).
    pub fn get(&self, index: usize) -> &dyn StageRunner {
        self.entries[index].1.as_ref()
    }
}

/// The runners of the `arlpipe` binary: the paper's benchmarks (lf, po, rp) computed by
/// [`PaperStages`], and `toy`, the engine's own cheap test benchmark.
pub fn default_registry() -> Registry {
    let paper: Vec<&'static str> = crate::bench::BenchmarkId::ALL.iter().map(|b| b.name()).collect();
    Registry::new().with(&paper, Box::new(PaperStages)).with(&["toy"], Box::new(ToyRunner))
}
