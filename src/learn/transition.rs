//! One transition as the protocol hands it to an agent, and what an agent reports of the step
//! it learned from it.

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
