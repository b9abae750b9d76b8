//! The learners of the paper (sections 2.2-2.3) behind the [`Agent`] trait: DQN/DDQN with
//! experience replay (ER) and prioritized replay (PER), sequential fine-tuning (SFT), and
//! ARL (an SGD-trained GMM generator with a linear readout solver, adiabatic replay and
//! wake/sleep phases).

mod ar;
mod arl;
pub mod checkpoint;
mod config;
mod dqn;
pub mod explore;
mod gmm;
pub mod nn;
pub mod product;
pub mod replay;
pub mod threads;

pub use ar::{ArLearner, Readout};
pub use arl::{ArlAgent, ArlConfig, ReplayCounts};
pub use config::{MethodConfig, MethodKind, load_agent, make_agent};

/// The code every learner runs: networks, replay stores, exploration, checkpoints, and the
/// crates that shape their numbers and files. Each learner's own files are its own
/// component ([`MethodKind::component`]). `mod.rs` (the seam) and `config.rs` (dispatch) key
/// nothing: adding a learner must not re-key the others.
pub const COMPONENT: crate::fingerprint::Component = crate::fingerprint::Component {
    name: "learn",
    sources: &["src/learn/nn.rs", "src/learn/product.rs", "src/learn/replay.rs", "src/learn/explore.rs", "src/learn/checkpoint.rs", "src/learn/threads.rs"],
    crates: &["matrixmultiply", "rand_distr", "safetensors", "zstd", "zstd-sys", "serde_json"],
};
pub use dqn::{DqnAgent, DqnConfig, DqnVariant, ReplayKind};
pub use nn::argmax;
pub use gmm::{Annealer, Gmm, GmmGrad, GmmScratch};
pub use ar::ArScratch;

use crate::rng::StageRng;
use std::path::Path;

/// One transition (o_t, a_t, r_t, o_{t+1}, done) as the protocol hands it to an agent.
#[derive(Debug, Clone, Copy)]
pub struct Transition<'a> {
    /// Observation before the action.
    pub obs: &'a [f32],
    /// The action taken.
    pub action: usize,
    /// The reward received.
    pub reward: f32,
    /// Observation after the action.
    pub next_obs: &'a [f32],
    /// True when `next_obs` is terminal (no bootstrapping from it).
    pub terminal: bool,
}

/// What one call of [`Agent::observe`] reports for the training log (fixed metric names:
/// `loss`, `td_abs`, `sigma`); `None` where the agent did not learn or has no such value.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LearnStats {
    /// Training loss of the update made at this step.
    pub loss: Option<f32>,
    /// |TD error| of the observed transition under the current model.
    pub td_abs: Option<f32>,
    /// ARL: the generator's current adaptation radius σ.
    pub sigma: Option<f32>,
}

/// A learning agent: acts, learns online from each transition, saves and loads itself.
pub trait Agent: Send {
    /// Chooses an action for `obs`: uniformly random with probability `epsilon`, else greedy.
    fn act(&mut self, obs: &[f32], epsilon: f32, rng: &mut StageRng) -> usize;
    /// Learns from one transition (the agent decides what to store and when to update).
    fn observe(&mut self, t: &Transition<'_>, rng: &mut StageRng) -> Result<LearnStats, LearnError>;
    /// Initialises the agent from the babbling phase's random-policy transitions (ARL: the
    /// generator and solver); methods without babbling ignore them.
    fn babble(&mut self, _data: &replay::Store, _rng: &mut StageRng) -> Result<(), LearnError> {
        Ok(())
    }
    /// Told at a task onset, only for methods the protocol informs (never ARL).
    fn on_task_start(&mut self, _task: usize) {}
    /// Told the protocol's task length T before training, every agent alike: a fixed clock
    /// known before the run, not a task onset (ARL's `sleeps_per_task` cuts it into cycles,
    /// as the authors' `cycles_per_task` does).
    fn set_task_length(&mut self, _task_steps: usize) {}
    /// The greedy action (no exploration) for `obs`.
    fn greedy(&mut self, obs: &[f32]) -> usize;
    /// Writes everything needed to continue bit-exactly into directory `dir`.
    fn save(&self, dir: &Path) -> Result<(), LearnError>;
    /// Bytes of memory the agent holds (weights, optimiser state, buffers).
    fn memory_bytes(&self) -> usize;
    /// The generator's K centroids as observation vectors (ARL; paper Fig. 6), in grid order.
    fn centroids(&self) -> Option<Vec<Vec<f32>>> {
        None
    }
    /// The observations of highest |TD error| of the last wake phase, highest first, at most
    /// 64 (ARL; paper Fig. 7).
    fn top_td_observations(&self) -> Option<Vec<Vec<f32>>> {
        None
    }
}

/// An [`LearnError::InvalidParam`] for parameter `name` with `value` and its valid range.
pub(crate) fn invalid(name: &'static str, value: impl std::fmt::Display, expected: impl Into<String>) -> LearnError {
    LearnError::InvalidParam { name, value: value.to_string(), expected: expected.into() }
}

/// Rejects a transition whose observations or action do not fit the agent.
pub(crate) fn check_transition(t: &Transition<'_>, obs_len: usize, n_actions: usize) -> Result<(), LearnError> {
    if t.obs.len() != obs_len || t.next_obs.len() != obs_len || t.action >= n_actions {
        return Err(invalid(
            "transition",
            format!("obs {} / action {}", t.obs.len(), t.action),
            format!("observations of {obs_len} values, actions < {n_actions}"),
        ));
    }
    Ok(())
}

/// Errors of the learners: invalid parameters, diverged training, unreadable checkpoints.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    /// A parameter outside its valid range.
    #[error("invalid parameter `{name}` = {value}: {expected}")]
    InvalidParam {
        /// The parameter's name as in the YAML/paper.
        name: &'static str,
        /// The value given.
        value: String,
        /// The valid range or choices.
        expected: String,
    },
    /// A method kind that does not exist.
    #[error("unknown method kind `{kind}`; valid kinds: dqn, ddqn, sft, arl")]
    UnknownKind {
        /// The kind given.
        kind: String,
    },
    /// Parameters that do not parse for the kind (unknown name, wrong type).
    #[error("parameters of `{kind}`: {message}")]
    Params {
        /// The method kind.
        kind: String,
        /// What is wrong, listing the valid parameter names where one is unknown.
        message: String,
    },
    /// Training produced a NaN or infinite value.
    #[error("training diverged at step {step}: {what} is {value}")]
    Diverged {
        /// The agent's step counter when it happened.
        step: u64,
        /// What became non-finite (e.g. "TD loss").
        what: &'static str,
        /// The value (NaN or inf).
        value: f32,
    },
    /// A checkpoint could not be read or written.
    #[error("checkpoint {path}: {message}")]
    Checkpoint {
        /// The file or directory.
        path: String,
        /// What went wrong.
        message: String,
    },
}
