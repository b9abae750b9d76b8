//! `arlpipe gc`: which cache entries no named pipeline reaches, and their removal.
//!
//! [`plan_gc`] decides and [`apply_gc`] removes, so the CLI only prints. An entry that a
//! pipeline file of the project (one not named, say `pipelines/quickstart.yaml`) still
//! reaches is listed under that file's name: the CLI refuses to remove such entries without
//! `--yes`, so `gc pipelines/toy.yaml` cannot silently delete the quickstart's results.

use super::PipelineError;
use super::key::StageKey;
use super::store::Store;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// One entry `gc` would remove.
#[derive(Debug, Clone, PartialEq)]
pub struct GcEntry {
    /// Its key.
    pub key: StageKey,
    /// Its run id (the key's hex when the manifest is unreadable).
    pub run_id: String,
    /// Bytes on disk.
    pub bytes: u64,
}

/// What `gc` would do.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GcPlan {
    /// Entries to remove, in key order.
    pub remove: Vec<GcEntry>,
    /// Keys kept (reachable from the named pipelines or pinned).
    pub kept: usize,
    /// Of `remove`: how many each other pipeline (by its label) still reaches.
    pub of_others: BTreeMap<String, usize>,
}

impl GcPlan {
    /// Bytes of every entry to remove.
    pub fn bytes(&self) -> u64 {
        self.remove.iter().map(|e| e.bytes).sum()
    }
}

/// The entries of `store` that neither `keep` nor the pins hold; `others` are the keys of
/// pipelines that were not named (label, keys), to count what of theirs would go.
pub fn plan_gc(store: &Store, keep: &BTreeSet<StageKey>, others: &[(String, BTreeSet<StageKey>)]) -> GcPlan {
    let mut keep = keep.clone();
    keep.extend(store.pinned());
    let mut plan = GcPlan { kept: keep.len(), ..GcPlan::default() };
    for key in store.keys() {
        if keep.contains(&key) {
            continue;
        }
        for (label, keys) in others {
            if keys.contains(&key) {
                *plan.of_others.entry(label.clone()).or_default() += 1;
            }
        }
        let run_id = store.manifest(&key).ok().flatten().map(|m| m.run_id).unwrap_or_else(|| key.hex());
        plan.remove.push(GcEntry { key, run_id, bytes: dir_size(&store.object_dir(&key)) });
    }
    plan
}

/// Removes the entries of `plan` (each moved aside, then deleted) and the temp dirs of dead
/// processes.
pub fn apply_gc(store: &Store, plan: &GcPlan) -> Result<(), PipelineError> {
    for e in &plan.remove {
        store.quarantine(&e.key)?;
    }
    store.clean_stale_temps();
    Ok(())
}

fn dir_size(dir: &Path) -> u64 {
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| if e.path().is_dir() { dir_size(&e.path()) } else { e.metadata().map(|m| m.len()).unwrap_or(0) })
        .sum()
}
