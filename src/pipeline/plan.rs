//! What a run would do: each stage cached, to run (with its [`StaleReason`]s) or running
//! elsewhere (a live lease); and the field-by-field explanation of a miss
//! against the closest cached stage.

use super::graph::Graph;
use super::key::{KeyRecord, StaleReason, compare};
use super::lease::{self, LeaseInfo};
use super::store::{Manifest, Presence, Store};
use std::collections::{BTreeSet, HashMap};
use std::time::Duration;

/// The state of one stage before a run.
#[derive(Debug, Clone, PartialEq)]
pub enum StageState {
    /// Published in the cache.
    Cached,
    /// Must be computed, for these reasons (empty when reasons were not asked for).
    ToRun(Vec<StaleReason>),
    /// Another process holds its lease.
    Running(LeaseInfo),
}

impl StageState {
    /// `cached`, `to run` or `running`.
    pub fn label(&self) -> &'static str {
        match self {
            StageState::Cached => "cached",
            StageState::ToRun(_) => "to run",
            StageState::Running(_) => "running",
        }
    }
}

/// How [`classify`] looks at the cache.
#[derive(Debug, Clone)]
pub struct PlanOptions {
    /// Check every cached entry's digests (a corrupt one is to run); else only its presence.
    pub verify: bool,
    /// Compute the reasons of stages to run (reads every manifest of the cache).
    pub reasons: bool,
    /// Stages to run even when cached.
    pub force: BTreeSet<usize>,
    /// Lease time-to-live.
    pub lease_ttl: Duration,
}

/// The state of every stage of `graph` in `store`.
pub fn classify(graph: &Graph, store: &Store, opts: &PlanOptions) -> Vec<StageState> {
    use rayon::prelude::*;
    let mut states: Vec<StageState> = graph
        .stages
        .par_iter()
        .enumerate()
        .map(|(i, s)| {
            if opts.force.contains(&i) {
                return StageState::ToRun(vec![StaleReason::Forced]);
            }
            match store.presence(&s.key) {
                Presence::Present if !opts.verify => StageState::Cached,
                Presence::Present => match store.verify(&s.key) {
                    Ok(_) => StageState::Cached,
                    Err(detail) => StageState::ToRun(vec![StaleReason::Corrupt { detail }]),
                },
                Presence::Missing => match lease::holder(&store.lease_dir(), &s.key, opts.lease_ttl) {
                    Some(info) => StageState::Running(info),
                    None => StageState::ToRun(Vec::new()),
                },
            }
        })
        .collect();
    if opts.reasons {
        let missing: Vec<usize> =
            (0..states.len()).filter(|&i| matches!(&states[i], StageState::ToRun(r) if r.is_empty())).collect();
        if !missing.is_empty() {
            let index = CacheIndex::load(store);
            for i in missing {
                let s = &graph.stages[i];
                states[i] = StageState::ToRun(index.explain(&s.slot, &s.run_id, &s.record).1);
            }
        }
    }
    states
}

/// The key records of a cache, by slot, to find the closest cached stage of a missing one.
#[derive(Debug, Default)]
pub struct CacheIndex {
    manifests: Vec<Manifest>,
    by_slot: HashMap<String, Vec<usize>>,
    /// By slot without the method name (a renamed method still finds its old stages).
    by_loose: HashMap<String, Vec<usize>>,
}

/// A slot (`train/toy/1/sum/2`) without its method segment (`train/toy/1/*/2`).
fn loose(slot: &str) -> String {
    let mut parts: Vec<&str> = slot.split('/').collect();
    if parts.len() > 3 {
        parts[3] = "*";
    }
    parts.join("/")
}

impl CacheIndex {
    /// Reads every manifest of `store`.
    pub fn load(store: &Store) -> CacheIndex {
        let manifests = store.manifests();
        let (mut by_slot, mut by_loose) = (HashMap::<String, Vec<usize>>::new(), HashMap::<String, Vec<usize>>::new());
        for (i, m) in manifests.iter().enumerate() {
            by_slot.entry(m.slot.clone()).or_default().push(i);
            by_loose.entry(loose(&m.slot)).or_default().push(i);
        }
        CacheIndex { manifests, by_slot, by_loose }
    }

    /// The cached stage at `slot` whose record differs least from `record`, and the
    /// differences (`[New]` when there is none). A cached stage of the same configuration
    /// (the same run id up to its `@key`: older code, or changed inputs) comes first; then
    /// any at `slot` (ties: the most recently computed); then the same place under another
    /// method name.
    pub fn explain(&self, slot: &str, run_id: &str, record: &KeyRecord) -> (Option<&Manifest>, Vec<StaleReason>) {
        let base = |id: &str| id.split('@').next().unwrap_or(id).to_string();
        let same_config: Vec<usize> =
            self.by_slot.get(slot).into_iter().flatten().copied().filter(|&i| base(&self.manifests[i].run_id) == base(run_id)).collect();
        let closest = |candidates: Option<&Vec<usize>>| {
            candidates
                .into_iter()
                .flatten()
                .map(|&i| (compare(&self.manifests[i].record, record), &self.manifests[i]))
                .filter(|(d, _)| !d.is_empty())
                // Fewest differences; among equals, the most recently computed (then by key).
                .min_by_key(|(d, m)| (d.len(), std::cmp::Reverse(m.timing.started_unix_ms), m.key.clone()))
        };
        let best = closest(Some(&same_config))
            .or_else(|| closest(self.by_slot.get(slot)))
            .or_else(|| closest(self.by_loose.get(&loose(slot))));
        match best {
            Some((d, m)) => (Some(m), d),
            None => (None, vec![StaleReason::New]),
        }
    }
}
