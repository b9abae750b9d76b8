//! Code fingerprints: blake3 of every source file under `src/`, computed by `build.rs`.
//!
//! A stage key includes the fingerprints of the code the stage runs (design.md, "Keys"), so
//! editing the ARL learner re-runs ARL stages only. A component is a set of path prefixes
//! (`src/sim`, `src/bench` for the simulator; `src/learn/arl.rs` for one learner); its
//! fingerprint is blake3 over the (path, file hash) pairs under those prefixes, in path order.

include!(concat!(env!("OUT_DIR"), "/fingerprints.rs"));

/// The fingerprint of the source files whose paths start with any of `prefixes`
/// (relative to the crate root, `/`-separated, e.g. `"src/learn/dqn.rs"`), as 64 hex digits.
///
/// Files are taken in path order, so the result does not depend on the order of `prefixes`.
pub fn component(prefixes: &[&str]) -> String {
    let mut hasher = blake3::Hasher::new();
    for (path, hash) in SOURCE_FILES {
        if prefixes.iter().any(|p| path.starts_with(p)) {
            hasher.update(path.as_bytes());
            hasher.update(&[0]);
            hasher.update(hash.as_bytes());
            hasher.update(&[0]);
        }
    }
    hasher.finalize().to_hex().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_differ_and_are_stable() {
        let sim = component(&["src/sim", "src/bench"]);
        let rng = component(&["src/rng.rs"]);
        assert_eq!(sim.len(), 64);
        assert_ne!(sim, rng);
        assert_eq!(sim, component(&["src/bench", "src/sim"]));
        assert!(SOURCE_FILES.iter().any(|(p, _)| *p == "src/fingerprint.rs"));
    }
}
