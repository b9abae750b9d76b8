//! arlpipe: declarative pipelines for continual reinforcement learning experiments.
//!
//! Data flows one way: `pipeline` reads a spec, builds the stage graph, asks its
//! store what is cached and runs the missing stages; a stage calls `protocol`, which drives
//! `bench` envs (built on `sim`) and `learn` agents; `report` reads only the store.
#![warn(missing_docs)]
// Every unsafe block says why it is sound (`// SAFETY:`), every unsafe fn what its caller
// must uphold (`# Safety`; `tests/architecture.rs` checks the private ones too).
#![warn(clippy::undocumented_unsafe_blocks, clippy::missing_safety_doc)]

pub mod bench;
pub mod compute;
pub mod docs;
pub mod fingerprint;
pub mod gym;
pub mod host;
pub mod learn;
pub mod pipeline;
pub mod protocol;
pub mod pybridge;
pub mod report;
pub mod rng;
pub mod sim;

/// `0.1.0 (1a2b3c4)`: the crate version and the commit it was built from (`-dirty` when
/// tracked files differed from it, `unknown` outside a git checkout; see `build.rs`).
pub const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (", env!("ARLPIPE_COMMIT"), ")");
