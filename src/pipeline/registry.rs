//! Which [`StageRunner`] computes the stages of which benchmark. The binary's dispatch by
//! benchmark name happens here and nowhere else ([`default_registry`]).

use super::toy::ToyRunner;
use crate::fingerprint::Component;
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

/// The runners of the `arlpipe` binary: the paper's benchmarks (lf, po, rp) and Gymnasium
/// task sequences (`gymnasium`) computed by [`PaperStages`], and `toy`, the engine's own cheap
/// test benchmark.
pub fn default_registry() -> Registry {
    let mut paper: Vec<&'static str> = crate::bench::BenchmarkId::ALL.iter().map(|b| b.name()).collect();
    // a benchmark of kind gymnasium, whatever the pipeline names it (`bench.<name>.kind`)
    paper.push(crate::protocol::GYMNASIUM);
    Registry::new().with(&paper, Box::new(PaperStages)).with(&["toy"], Box::new(ToyRunner))
}

/// Every component of the code: the shared ones, each benchmark's and each learner's, and the
/// toy runner's. The engine is the one place that knows them all (each module defines its
/// own); the tests below check the list against every file under `src/`.
pub fn all_components() -> Vec<&'static Component> {
    let mut v = vec![
        &crate::fingerprint::RNG,
        &crate::compute::COMPONENT,
        &crate::sim::COMPONENT,
        &crate::bench::COMPONENT,
        &crate::protocol::COMPONENT,
        &crate::protocol::MEASURES,
        &crate::protocol::stage_components::BABBLE,
        &crate::protocol::stage_components::INIT,
        &crate::protocol::stage_components::TRAIN,
        &crate::protocol::stage_components::EVAL,
        &crate::protocol::stage_components::SCORE,
        &crate::protocol::stage_components::CURVE,
        &crate::protocol::stage_components::REFERENCE,
        &crate::learn::COMPONENT,
        &crate::bench::gymnasium::COMPONENT,
        &crate::report::COMPONENT,
        &super::toy::COMPONENT,
    ];
    v.extend(crate::bench::BenchmarkId::ALL.iter().map(|b| b.component()));
    v.extend(crate::learn::MethodKind::ALL.iter().map(|m| m.component()));
    v.extend(super::toy::METHOD_COMPONENTS.iter().copied());
    // dqn, ddqn and sft share one file.
    let mut seen = Vec::new();
    v.retain(|c| if seen.contains(c) { false } else { seen.push(*c); true });
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fingerprint::{SOURCE_FILES, crate_version, file_hash, is_unkeyed, UNKEYED};
    use std::collections::BTreeSet;

    #[test]
    fn every_source_file_is_keyed_by_a_component_or_listed_as_unkeyed() {
        let keyed: BTreeSet<&str> = all_components().iter().flat_map(|c| c.sources.iter().copied()).collect();
        let orphans: Vec<&str> =
            SOURCE_FILES.iter().map(|(p, _)| *p).filter(|p| !keyed.contains(p) && !is_unkeyed(p)).collect();
        assert!(orphans.is_empty(), "files in no component and not in UNKEYED (say which): {orphans:?}");
        let both: Vec<&&str> = keyed.iter().filter(|p| is_unkeyed(p)).collect();
        assert!(both.is_empty(), "files both keyed and listed as unkeyed: {both:?}");
    }


    #[test]
    fn every_named_source_and_crate_exists() {
        for c in all_components() {
            for s in c.sources {
                assert!(file_hash(s).is_some(), "component {} names {s}, which is not under src/", c.name);
            }
            for k in c.crates {
                assert!(crate_version(k).is_some(), "component {} names crate {k}, which is not in Cargo.lock", c.name);
            }
        }
        for (p, _) in UNKEYED.iter().filter(|(p, _)| !p.ends_with('/')) {
            assert!(file_hash(p).is_some(), "UNKEYED names {p}, which does not exist");
        }
    }


    #[test]
    fn components_have_distinct_names() {
        let names: Vec<&str> = all_components().iter().map(|c| c.name).collect();
        let set: BTreeSet<&str> = names.iter().copied().collect();
        assert_eq!(set.len(), names.len(), "{names:?}");
    }
}
