//! The learners of the paper (sections 2.2-2.3) behind the [`Agent`] trait: DQN/DDQN with
//! experience replay (ER) and prioritized replay (PER), sequential fine-tuning (SFT), and
//! ARL (an SGD-trained GMM generator with a linear readout solver, adiabatic replay and
//! wake/sleep phases).

mod agent;
mod ar;
mod arl;
pub mod checkpoint;
mod config;
mod dqn;
mod error;
pub mod explore;
mod gmm;
pub mod nn;
pub mod python;
pub mod replay;
mod transition;

pub use agent::Agent;
pub(crate) use agent::check_transition;
pub use ar::{ArLearner, Readout};
pub use error::LearnError;
pub use transition::{LearnStats, Transition};
pub(crate) use error::invalid;
pub use arl::{ArlAgent, ArlConfig, ReplayCounts};
pub use config::{MethodConfig, MethodKind, load_agent, make_agent};

/// The code every learner runs: networks, replay stores, exploration, checkpoints, and the
/// crates that shape their numbers and files. Each learner's own files are its own
/// component ([`MethodKind::component`]). `mod.rs` (the seam) and `config.rs` (dispatch) key
/// nothing: adding a learner must not re-key the others.
pub const COMPONENT: crate::fingerprint::Component = crate::fingerprint::Component {
    name: "learn",
    sources: &["src/learn/nn.rs", "src/learn/replay.rs", "src/learn/explore.rs", "src/learn/checkpoint.rs"],
    crates: &["rand_distr", "safetensors", "zstd", "zstd-sys", "serde_json"],
};
pub use dqn::{DqnAgent, DqnConfig, DqnVariant, ReplayKind};
pub use nn::argmax;
pub use gmm::{Annealer, Gmm, GmmGrad, GmmScratch};
pub use ar::ArScratch;

