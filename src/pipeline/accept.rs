//! `arlpipe accept`: carries the cache across a code change its author believes pure.
//!
//! A refactor gives every stage whose code changed (and every stage below it) a new key,
//! but not a new [`StreamKey`](super::key::StreamKey): the stage means what it meant. For
//! each stage of the pipeline that is missing under its new key, [`candidates`] finds the
//! entry of older code with the same stream key and key format (a *candidate*). [`accept`]
//! then
//! 1. re-runs a sample of the candidates with this build (at least one per stage kind ×
//!    benchmark × method kind, `sample` per group, spread evenly over the group), reading
//!    their inputs from the old entries, into temp dirs that are never published;
//! 2. compares every output file's digest with the old entry's;
//! 3. only when every sampled output is identical, publishes every candidate's old outputs
//!    under its new key (hard links where the file system allows, copies otherwise), with a
//!    manifest whose `accepted` field says from which key and after verifying which stages.
//!
//! The first difference refuses: [`AcceptError::Differs`] names the stage and the file, and
//! nothing in the cache is changed. The rest of the pipeline is never recomputed.

use super::PipelineError;
use super::exec::run_stage;
use super::graph::Graph;
use super::key::KEY_FORMAT;
use super::registry::Registry;
use super::store::{Accepted, Manifest, OutputDigest, Presence, Store, digest_dir};
use crate::host::now_ms;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

/// A stage missing under its key whose meaning an entry of older code already holds.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// The stage's index in the graph.
    pub stage: usize,
    /// The manifest of the older entry (its `key` is where the outputs are).
    pub from: Manifest,
}

/// The stages of `graph` that `accept` could carry over, in graph order: compute stages
/// that are not published under their key, for which the store holds an entry with the same
/// stream key and key format (the most recently computed one when there are several) that
/// verifies when `verify` is set (`accept` sets it; `plan` only looks, without reading every
/// output of the cache). `only`, when given, restricts the answer to those stages. A stage
/// of a Python agent that does not claim determinism is never a candidate: a re-run of it
/// proves nothing, so `run` recomputes it instead.
pub fn candidates(graph: &Graph, store: &Store, only: Option<&BTreeSet<usize>>, verify: bool) -> Vec<Candidate> {
    let missing: Vec<usize> = (0..graph.stages.len())
        .filter(|i| only.is_none_or(|o| o.contains(i)))
        .filter(|&i| !graph.stages[i].nondeterministic)
        .filter(|&i| store.presence(&graph.stages[i].key) == Presence::Missing)
        .collect();
    if missing.is_empty() {
        return Vec::new();
    }
    let mut by_stream: HashMap<String, Manifest> = HashMap::new();
    for m in store.manifests() {
        let Some(stream) = m.stream.clone() else { continue };
        if m.record.format != KEY_FORMAT {
            continue;
        }
        let newer = by_stream
            .get(&stream)
            .is_none_or(|o| (m.timing.started_unix_ms, &m.key) > (o.timing.started_unix_ms, &o.key));
        if newer {
            by_stream.insert(stream, m);
        }
    }
    missing
        .into_iter()
        .filter_map(|i| {
            let s = &graph.stages[i];
            let m = by_stream.get(&s.stream.hex())?;
            (m.record.kind == s.kind.name()).then(|| Candidate { stage: i, from: m.clone() })
        })
        .filter(|c| !verify || super::key::StageKey::from_hex(&c.from.key).is_some_and(|k| store.verify(&k).is_ok()))
        .collect()
}

/// Why `accept` refused (nothing was changed).
#[derive(Debug, thiserror::Error)]
pub enum AcceptError {
    /// A re-run stage's outputs differ from the older entry's.
    #[error("{run_id}: {what} (the older entry is {from}); nothing was accepted")]
    Differs {
        /// The stage that differs (the first in graph order).
        run_id: String,
        /// The older entry's key (short).
        from: String,
        /// Which output differs and how.
        what: String,
    },
    /// No candidate of a group could be re-run (its inputs are neither cached nor candidates).
    #[error("no stage of {group} can be re-run to verify it (its inputs are gone); nothing was accepted")]
    Unverifiable {
        /// `kind benchmark method`.
        group: String,
    },
    /// The engine failed (a sampled stage failed to run, or publishing failed).
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
}

/// What `accept` did.
#[derive(Debug, Clone, Default)]
pub struct AcceptReport {
    /// Candidates found.
    pub candidates: usize,
    /// The stages re-run to verify (graph indices), each with its seconds.
    pub verified: Vec<(usize, f64)>,
    /// Entries published under new keys.
    pub accepted: usize,
}

/// Where a stage's outputs can be read: its own entry when published, else its candidate's.
fn readable_dir(graph: &Graph, store: &Store, from: &HashMap<usize, &Manifest>, i: usize) -> Option<PathBuf> {
    let s = &graph.stages[i];
    if store.presence(&s.key) == Presence::Present {
        return Some(store.object_dir(&s.key));
    }
    let m = from.get(&i)?;
    Some(store.object_dir(&super::key::StageKey::from_hex(&m.key)?))
}

/// The sample of `cands` to re-run: per group, `per_group` stages spread evenly over the
/// group's runnable candidates, in graph order.
pub fn sample(graph: &Graph, store: &Store, cands: &[Candidate], per_group: usize) -> Result<Vec<usize>, AcceptError> {
    let from: HashMap<usize, &Manifest> = cands.iter().map(|c| (c.stage, &c.from)).collect();
    let mut groups: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    let mut order: Vec<String> = Vec::new();
    for c in cands {
        let g = graph.stages[c.stage].class();
        if !groups.contains_key(&g) {
            order.push(g.clone());
        }
        let runnable = graph.stages[c.stage].inputs.iter().all(|&j| readable_dir(graph, store, &from, j).is_some());
        let entry = groups.entry(g).or_default();
        if runnable {
            entry.push(c.stage);
        }
    }
    let mut out = Vec::new();
    for g in order {
        let members = &groups[&g];
        if members.is_empty() {
            return Err(AcceptError::Unverifiable { group: g });
        }
        let n = per_group.max(1).min(members.len());
        out.extend((0..n).map(|k| members[(2 * k + 1) * members.len() / (2 * n)]));
    }
    out.sort();
    out.dedup();
    Ok(out)
}

/// The first difference between `old` and `new` output lists, as a sentence.
fn first_difference(old: &[OutputDigest], new: &[OutputDigest]) -> Option<String> {
    let o: BTreeMap<&str, &OutputDigest> = old.iter().map(|d| (d.path.as_str(), d)).collect();
    let n: BTreeMap<&str, &OutputDigest> = new.iter().map(|d| (d.path.as_str(), d)).collect();
    let paths: BTreeSet<&str> = o.keys().chain(n.keys()).copied().collect();
    for p in paths {
        match (o.get(p), n.get(p)) {
            (Some(a), Some(b)) if a.blake3 != b.blake3 => {
                return Some(format!(
                    "output {p} differs ({} bytes, blake3 {} before; {} bytes, blake3 {} now)",
                    a.bytes,
                    &a.blake3[..12],
                    b.bytes,
                    &b.blake3[..12]
                ));
            }
            (Some(_), None) => return Some(format!("output {p} is no longer written")),
            (None, Some(_)) => return Some(format!("output {p} is new")),
            _ => {}
        }
    }
    None
}

/// Re-runs `sampled` (graph indices, sorted) on `jobs` threads and checks each against its
/// candidate; returns the seconds of each, or the first difference in graph order.
fn verify(
    graph: &Graph,
    store: &Store,
    registry: &Registry,
    cands: &[Candidate],
    sampled: &[usize],
    jobs: usize,
    on_verified: &(dyn Fn(usize, f64) + Sync),
) -> Result<Vec<(usize, f64)>, AcceptError> {
    use rayon::prelude::*;
    let from: HashMap<usize, &Manifest> = cands.iter().map(|c| (c.stage, &c.from)).collect();
    let check = |i: usize| -> Result<f64, AcceptError> {
        let s = &graph.stages[i];
        let inputs: Vec<PathBuf> = s.inputs.iter().filter_map(|&j| readable_dir(graph, store, &from, j)).collect();
        let staging = store.staging(&s.key)?;
        let result = (|| {
            let seconds = run_stage(graph, registry, i, &inputs, &staging)?.seconds;
            let outputs = digest_dir(&staging)?;
            match first_difference(&from[&i].outputs, &outputs) {
                None => Ok(seconds),
                Some(what) => Err(AcceptError::Differs { run_id: s.run_id.clone(), from: from[&i].key[..8].to_string(), what }),
            }
        })();
        let _ = std::fs::remove_dir_all(&staging);
        if let Ok(seconds) = &result {
            on_verified(i, *seconds);
        }
        result
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|e| PipelineError::io("start threads for", store.root(), std::io::Error::other(e)))?;
    let results: Vec<Result<f64, AcceptError>> = pool.install(|| sampled.par_iter().map(|&i| check(i)).collect());
    let mut out = Vec::with_capacity(sampled.len());
    for (&i, r) in sampled.iter().zip(results) {
        out.push((i, r?));
    }
    Ok(out)
}

/// Links (or copies) every output file of `from_dir` into `to_dir`, keeping sub-folders.
fn link_outputs(outputs: &[OutputDigest], from_dir: &Path, to_dir: &Path) -> Result<(), PipelineError> {
    for o in outputs {
        let (src, dst) = (from_dir.join(&o.path), to_dir.join(&o.path));
        if let Some(parent) = dst.parent() {
            std::fs::create_dir_all(parent).map_err(|e| PipelineError::io("create", parent, e))?;
        }
        if std::fs::hard_link(&src, &dst).is_err() {
            std::fs::copy(&src, &dst).map_err(|e| PipelineError::io("copy", &src, e))?;
        }
    }
    Ok(())
}

/// Re-runs `sampled` (from [`sample`]) and, when every re-run output is identical, publishes
/// all of `cands` under their new keys (see the module doc). `on_verified` is told of each
/// verified stage as it finishes.
pub fn accept(
    graph: &Graph,
    store: &Store,
    registry: &Registry,
    cands: &[Candidate],
    sampled: &[usize],
    jobs: usize,
    on_verified: &(dyn Fn(usize, f64) + Sync),
) -> Result<AcceptReport, AcceptError> {
    let mut report = AcceptReport { candidates: cands.len(), ..AcceptReport::default() };
    if cands.is_empty() {
        return Ok(report);
    }
    report.verified = verify(graph, store, registry, cands, sampled, jobs, on_verified)?;
    let verified: Vec<String> = report.verified.iter().map(|&(i, _)| graph.stages[i].run_id.clone()).collect();
    let at = now_ms();
    for c in cands {
        let s = &graph.stages[c.stage];
        let old_key = super::key::StageKey::from_hex(&c.from.key)
            .ok_or_else(|| PipelineError::NoSuchStage(format!("entry {} has no valid key", c.from.key)))?;
        let staging = store.staging(&s.key)?;
        if let Err(e) = link_outputs(&c.from.outputs, &store.object_dir(&old_key), &staging) {
            let _ = std::fs::remove_dir_all(&staging);
            return Err(e.into());
        }
        let manifest = Manifest {
            key: s.key.hex(),
            run_id: s.run_id.clone(),
            slot: s.slot.clone(),
            record: s.record.clone(),
            stream: Some(s.stream.hex()),
            accepted: Some(Accepted { from: c.from.key.clone(), at_unix_ms: at, verified: verified.clone() }),
            outputs: Vec::new(),
            timing: c.from.timing.clone(),
            host: c.from.host.clone(),
            pid: c.from.pid,
            version: c.from.version.clone(),
            nondeterministic: s.nondeterministic,
        };
        store.publish(&s.key, &staging, manifest, false)?;
        report.accepted += 1;
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn d(path: &str, h: &str) -> OutputDigest {
        OutputDigest { path: path.into(), bytes: 1, blake3: h.repeat(16) }
    }

    #[test]
    fn first_difference_names_the_file() {
        let a = vec![d("agent/w.bin", "aa"), d("log.json", "bb")];
        assert_eq!(first_difference(&a, &a), None);
        let b = vec![d("agent/w.bin", "aa"), d("log.json", "cc")];
        assert!(first_difference(&a, &b).unwrap().starts_with("output log.json differs"));
        assert_eq!(first_difference(&a, &a[..1]).unwrap(), "output log.json is no longer written");
        assert_eq!(first_difference(&a[..1], &a).unwrap(), "output log.json is new");
    }
}
