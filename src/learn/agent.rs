//! The seam between the learners and the protocol: the [`Agent`] trait, the transition it
//! learns from and what it reports of each step.

use super::error::{LearnError, invalid};
use super::replay;
use super::transition::{LearnStats, Transition};
use crate::rng::StageRng;
use std::path::Path;

/// A learning agent: acts, learns online from each transition, saves and loads itself.
pub trait Agent: Send {
    /// Chooses an action for `obs`: uniformly random with probability `epsilon`, else greedy.
    /// Native learners never fail here; a Python agent's worker may (its traceback).
    fn act(&mut self, obs: &[f32], epsilon: f32, rng: &mut StageRng) -> Result<usize, LearnError>;
    /// Learns from one transition (the agent decides what to store and when to update).
    fn observe(&mut self, t: &Transition<'_>, rng: &mut StageRng) -> Result<LearnStats, LearnError>;
    /// Learns from `t`, then acts on its `next_obs` with `next_epsilon`: what the protocol
    /// calls for a step whose episode goes on. The default is those two calls, in that order
    /// (so a native learner draws from `rng` exactly as before); a Python agent makes them one
    /// round trip to its worker.
    fn observe_and_act(&mut self, t: &Transition<'_>, next_epsilon: f32, rng: &mut StageRng) -> Result<(LearnStats, usize), LearnError> {
        let stats = self.observe(t, rng)?;
        let action = self.act(t.next_obs, next_epsilon, rng)?;
        Ok((stats, action))
    }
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
    fn greedy(&mut self, obs: &[f32]) -> Result<usize, LearnError>;
    /// The observation length and number of actions it was built for, where it knows them
    /// (a checkpoint used on another env must fail with a message, not a panic).
    fn shape(&self) -> Option<(usize, usize)> {
        None
    }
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
