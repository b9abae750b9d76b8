//! Code fingerprints: which source files and which dependency versions shape a stage's
//! outputs.
//!
//! `build.rs` hashes every file under `src/` ([`SOURCE_FILES`]) and reads every package
//! of `Cargo.lock`: its version(s) ([`CRATE_VERSIONS`]) and its dependencies
//! ([`LOCK_PACKAGES`]). A [`Component`] is a named unit of code that stages run (the simulator,
//! one benchmark, one learner, the protocol, the reports): it lists its own files, each
//! module naming itself with `file!()` beside its code, and the crates it calls whose
//! versions can change its output bytes. A stage's key holds the hash of every file of the
//! components it runs and the version of every crate those crates link, transitively by the
//! lock's dependency graph ([`linked_crates`]: `rapier3d` brings `nalgebra`, `simba`, `wide`,
//! …), and nothing else of the code, so:
//! - editing `src/learn/arl/mod.rs` re-keys ARL stages only;
//! - adding a learner file, or a match arm in a dispatch-only file ([`UNKEYED`]), re-keys
//!   nothing that exists;
//! - a new rapier3d, or a new `wide` under it, in `Cargo.lock` re-keys every stage that
//!   simulates, and only those.
//!
//! This file knows no component but [`RNG`]: the list of all of them lives above every
//! module that defines one, in the engine's registry (`pipeline::all_components`), whose
//! tests check that every file under `src/` is either in a component or listed in
//! [`UNKEYED`] with the reason it cannot change a result, and that every crate a component
//! names is in the lock file.

include!(concat!(env!("OUT_DIR"), "/fingerprints.rs"));

/// A unit of code whose files and dependency versions key the stages that run it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Component {
    /// A short name (`sim`, `learn/arl`), for messages.
    pub name: &'static str,
    /// Its files, relative to the crate root (`src/learn/arl/mod.rs`), as `file!()` gives them.
    pub sources: &'static [&'static str],
    /// Crates (Cargo.lock package names) it calls whose version can change what it
    /// computes; the crates they depend on are keyed with them ([`linked_crates`]).
    pub crates: &'static [&'static str],
}

/// The components of the stages' shared plumbing: the random streams (every stage draws
/// from `rng.rs`).
pub const RNG: Component = Component { name: "rng", sources: &["src/rng.rs"], crates: &["rand", "rand_chacha", "rand_core"] };

/// Files under `src/` that no stage key includes, each with the reason it cannot change a
/// computed result (a path ending in `/` covers the whole folder).
pub const UNKEYED: &[(&str, &str)] = &[
    ("src/main.rs", "front end"),
    ("src/lib.rs", "module declarations"),
    ("src/fingerprint.rs", "computes keys, not results"),
    ("src/compute/mod.rs", "module declarations and re-exports, and the compute component"),
    ("src/host.rs", "host name, clocks and process liveness for leases and manifests; no stage reads them"),
    ("src/docs.rs", "parameter docs for `arlpipe list`"),
    ("src/gym.rs", "front ends' env handle and evaluation (the Python package); no stage runs it"),
    ("src/cli/", "front end: parses arguments and prints"),
    ("src/pipeline/exec/", "the engine schedules stages; where and when a stage runs does not change its bytes"),
    ("src/pipeline/calibrate.rs", "measures the machine's yardstick; keys nothing"),
    ("src/pipeline/ending.rs", "whether an interrupted run is releasing its leases and temp folders"),
    ("src/pipeline/error.rs", "engine errors"),
    ("src/pipeline/gather.rs", "reads the store for reports"),
    ("src/pipeline/gc.rs", "removes cache entries"),
    ("src/pipeline/status.rs", "counts stages"),
    ("src/pipeline/profile.rs", "lays a profile's parameters over a pipeline; they reach the keys as parameters"),
    ("src/pipeline/graph.rs", "builds the DAG; what a stage computes is in its parameters"),
    ("src/pipeline/key.rs", "computes keys; a change of the encoding bumps KEY_FORMAT"),
    ("src/pipeline/lease.rs", "engine locking"),
    ("src/pipeline/mod.rs", "module declarations"),
    ("src/pipeline/plan.rs", "classifies stages"),
    ("src/pipeline/position.rs", "positions in a pipeline file and the errors at them"),
    ("src/pipeline/method_point.rs", "a grid point's unresolved parameters, which are keyed once resolved"),
    ("src/pipeline/accept.rs", "carries entries over verified refactors"),
    ("src/pipeline/registry.rs", "dispatch by benchmark name, and the list of every component"),
    ("src/pipeline/reports.rs", "calls the report renderer"),
    ("src/pipeline/spec.rs", "parses YAML into parameters, which are keyed themselves"),
    ("src/pipeline/store.rs", "the cache"),
    ("src/pipeline/compare.rs", "reads P/F tables of several pipelines from the cache (`arlpipe compare`)"),
    ("src/pipeline/overrides.rs", "edits the pipeline text before it is parsed; the parameters it yields are keyed themselves"),
    ("src/pipeline/run.rs", "orchestrates a run (plan, execute, reports); where and when a stage runs does not change its bytes"),
    ("src/pipeline/runs.rs", "records which pipelines ran on a cache (`arlpipe status` without a file)"),
    ("src/pipeline/yaml_errors.rs", "error messages"),
    ("src/bench/error.rs", "error messages"),
    ("src/bench/map.rs", "top-down maps for `arlpipe sim`"),
    ("src/bench/policy.rs", "scripted controllers for `arlpipe sim` and the tests"),
    ("src/learn/mod.rs", "module declarations and re-exports"),
    ("src/learn/agent.rs", "the Agent seam: a trait, and the check of a transition's shape"),
    ("src/learn/transition.rs", "the seam's types: a transition and a step's statistics"),
    ("src/learn/error.rs", "error messages"),
    ("src/learn/python/mod.rs", "module declarations, re-exports and the component"),
    ("src/pybridge/mod.rs", "module declarations and re-exports"),
    ("src/pybridge/probe.rs", "checks a Python entry or task sequence at plan time; the record it returns is keyed as a parameter"),
    ("src/pybridge/runtime.rs", "which interpreter and folder a stage uses; the probe's record keys what they are"),
    ("src/learn/config.rs", "dispatch by method kind; defaults are keyed as resolved parameters"),
    ("src/protocol/error.rs", "error messages"),
    ("src/protocol/mod.rs", "module declarations and re-exports"),
    ("src/protocol/runner.rs", "the StageRunner seam: a trait"),
    ("src/protocol/paper_stages.rs", "resolves parameters (keyed themselves) and dispatches to the stage kinds' files"),
    ("src/protocol/stages/mod.rs", "module declarations"),
    ("src/protocol/stage.rs", "the seam's types: stage kinds, parameter maps, inputs, errors"),
    ("src/protocol/stage_params.rs", "the seam's parameter types: their serialised form is keyed as the parameters themselves"),
    ("src/report/fonts/LICENSE-DejaVu.txt", "a licence text"),
];

/// The blake3 of file `path` in this build, if it exists.
pub fn file_hash(path: &str) -> Option<&'static str> {
    SOURCE_FILES.binary_search_by(|(p, _)| (*p).cmp(path)).ok().map(|i| SOURCE_FILES[i].1)
}

/// The resolved version(s) of crate `name` in `Cargo.lock`, if it is there.
pub fn crate_version(name: &str) -> Option<&'static str> {
    CRATE_VERSIONS.binary_search_by(|(p, _)| (*p).cmp(name)).ok().map(|i| CRATE_VERSIONS[i].1)
}

/// `roots` and every package they depend on, transitively, by `Cargo.lock`'s dependency
/// graph, as `name → version(s)` (several reached versions of one name joined with `+`):
/// the crates whose code a component that names `roots` links. A root is the version
/// arlpipe itself depends on where it does (`rand` 0.9, not another crate's `rand` 0.10);
/// a root it does not depend on directly (`parry3d`, `glam` under `rapier3d`) is keyed at
/// the versions the direct roots reach, else at every version of the lock. An
/// over-approximation: the lock lists the dependencies
/// of every platform and feature it resolved, and build-time ones such as proc macros
/// (which shape the compiled code too).
pub fn linked_crates(roots: &[&str]) -> std::collections::BTreeMap<&'static str, String> {
    let mut seen = vec![false; LOCK_PACKAGES.len()];
    let close = |seen: &mut Vec<bool>, mut stack: Vec<usize>| {
        while let Some(i) = stack.pop() {
            if !std::mem::replace(&mut seen[i], true) {
                stack.extend(LOCK_PACKAGES[i].2.iter().copied());
            }
        }
    };
    let is_direct = |root: &str| DIRECT_DEPENDENCIES.iter().any(|&i| LOCK_PACKAGES[i].0 == root);
    close(&mut seen, DIRECT_DEPENDENCIES.iter().copied().filter(|&i| roots.contains(&LOCK_PACKAGES[i].0)).collect());
    for root in roots.iter().filter(|r| !is_direct(r)) {
        let versions: Vec<usize> = (0..LOCK_PACKAGES.len()).filter(|&i| LOCK_PACKAGES[i].0 == *root).collect();
        if !versions.iter().any(|&i| seen[i]) {
            close(&mut seen, versions);
        }
    }
    // LOCK_PACKAGES is in the lock's order, so a name's versions join as in CRATE_VERSIONS.
    let mut out: std::collections::BTreeMap<&'static str, String> = std::collections::BTreeMap::new();
    for (name, version, _) in LOCK_PACKAGES.iter().zip(&seen).filter(|(_, s)| **s).map(|(p, _)| p) {
        out.entry(name).and_modify(|v| {
            v.push('+');
            v.push_str(version)
        }).or_insert_with(|| version.to_string());
    }
    out
}

/// Whether `path` is listed in [`UNKEYED`] (exactly, or under a listed folder).
pub fn is_unkeyed(path: &str) -> bool {
    UNKEYED.iter().any(|(p, _)| if p.ends_with('/') { path.starts_with(p) } else { path == *p })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_simulators_crates_link_nalgebra_simba_and_wide_by_the_lock() {
        let linked = linked_crates(crate::sim::COMPONENT.crates);
        for c in ["rapier3d", "parry3d", "nalgebra", "simba", "wide", "matrixmultiply"] {
            assert_eq!(linked.get(c).map(String::as_str), crate_version(c), "{c}: the lock's version(s)");
        }
        assert!(!linked.contains_key("plotters") && !linked.contains_key("clap"), "{linked:?}");
        // A root is the version arlpipe depends on, not every `rand` of the lock; `glam`
        // (four versions in the lock) the one(s) rapier3d reaches.
        let rng = linked_crates(RNG.crates);
        assert!(!rng["rand"].contains('+') && crate_version("rand").is_some_and(|v| v.contains(&rng["rand"])), "{rng:?}");
        let glam = &linked["glam"];
        assert!(glam.split('+').all(|v| crate_version("glam").is_some_and(|all| all.split('+').any(|a| a == v))), "{glam}");
    }

    #[test]
    fn lock_versions_of_the_stack_are_read() {
        assert!(crate_version("rapier3d").is_some_and(|v| v.starts_with("0.")));
        assert!(file_hash("src/fingerprint.rs").is_some());
        assert!(file_hash("src/report/fonts/DejaVuSans.ttf").is_some(), "non-Rust inputs are fingerprinted");
    }
}
