//! Random numbers: one explicit generator per stage, seeded from what the stage means.
//!
//! Every random number in arlpipe comes from a [`StageRng`] that is passed explicitly
//! (never `thread_rng`). The engine seeds it with the stage's stream key (kind, resolved
//! parameters and what its inputs mean; `pipeline::key`), never with a code fingerprint, so
//! the same stage key always yields the same bytes and a pure refactor yields them too.
//! ChaCha8 is portable (same stream on every platform) and cheap enough for simulation and
//! SGD.

use rand::SeedableRng;

/// The generator every stage, env and agent draws from.
pub type StageRng = rand_chacha::ChaCha8Rng;

/// A generator seeded by 32 bytes (a stage's stream key).
pub fn rng_from_key(key: &[u8; 32]) -> StageRng {
    StageRng::from_seed(*key)
}

/// A generator seeded by a small integer (tests, `arlpipe sim --seed`).
pub fn rng_from_seed(seed: u64) -> StageRng {
    StageRng::seed_from_u64(seed)
}

/// An independent sub-stream of `key` named `label` (e.g. "env", "agent"), so two consumers
/// of one stage never share a stream and adding draws to one does not shift the other.
pub fn derive_rng(key: &[u8; 32], label: &str) -> StageRng {
    let mut hasher = blake3::Hasher::new_keyed(key);
    hasher.update(label.as_bytes());
    StageRng::from_seed(*hasher.finalize().as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn same_key_same_stream_and_labels_differ() {
        let key = [7u8; 32];
        let a: Vec<u32> = (0..4).map(|_| rng_from_key(&key).random()).collect();
        let b: Vec<u32> = (0..4).map(|_| rng_from_key(&key).random()).collect();
        assert_eq!(a, b);
        let x: u64 = derive_rng(&key, "env").random();
        let y: u64 = derive_rng(&key, "agent").random();
        assert_ne!(x, y);
    }
}
