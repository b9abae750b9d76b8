//! Exploration schedules: the ε of ε-greedy as a function of the step.
//!
//! Baselines (paper 2.2): within each task ε falls linearly from ε0 to ε_end, reached at the
//! task's last step; ε0 = 1.0 for the first task and 0.5 later. ARL is not told task onsets;
//! its schedule restarts with each of its own wake phases (its cycles take the place of tasks,
//! paper 2.3), so it depends only on the agent's own step count.

use crate::rng::StageRng;
use rand::Rng;

/// Linear interpolation from `from` (progress 0) to `to` (progress 1), clamped.
pub fn linear(from: f32, to: f32, progress: f32) -> f32 {
    let p = progress.clamp(0.0, 1.0);
    from + (to - from) * p
}

/// The baselines' ε at step `step_in_task` of task `task` (0-based) of `task_steps` steps.
pub fn per_task(eps_first: f32, eps_later: f32, eps_end: f32, task: usize, step_in_task: usize, task_steps: usize) -> f32 {
    let eps0 = if task == 0 { eps_first } else { eps_later };
    let last = task_steps.saturating_sub(1).max(1);
    linear(eps0, eps_end, step_in_task as f32 / last as f32)
}

/// ARL's ε at its own global step `step` (counted since babbling ended), with wake phases of
/// `cycle` steps: linear from `eps_first` (first cycle) or `eps_start` (later cycles) to
/// `eps_end` at the cycle's last step.
pub fn per_cycle(eps_first: f32, eps_start: f32, eps_end: f32, cycle: usize, step: usize) -> f32 {
    let cycle = cycle.max(1);
    let eps0 = if step < cycle { eps_first } else { eps_start };
    let last = cycle.saturating_sub(1).max(1);
    linear(eps0, eps_end, (step % cycle) as f32 / last as f32)
}

/// ε-greedy action selection: a uniformly random action of `n_actions` with probability
/// `epsilon`, else the one `greedy` picks (called only then).
pub fn epsilon_greedy(epsilon: f32, n_actions: usize, rng: &mut StageRng, greedy: impl FnOnce() -> usize) -> usize {
    if rng.random::<f32>() < epsilon { rng.random_range(0..n_actions) } else { greedy() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_task_starts_at_eps0_and_ends_at_eps_end() {
        assert_eq!(per_task(1.0, 0.5, 0.2, 0, 0, 5000), 1.0);
        assert!((per_task(1.0, 0.5, 0.2, 0, 4999, 5000) - 0.2).abs() < 1e-6);
        assert_eq!(per_task(1.0, 0.5, 0.2, 2, 0, 5000), 0.5);
        let mid = per_task(1.0, 0.5, 0.2, 1, 2500, 5000);
        assert!(mid < 0.5 && mid > 0.2);
    }

    #[test]
    fn per_cycle_restarts_each_wake_phase() {
        assert_eq!(per_cycle(1.0, 0.5, 0.2, 100, 0), 1.0);
        assert!((per_cycle(1.0, 0.5, 0.2, 100, 99) - 0.2).abs() < 1e-6);
        assert_eq!(per_cycle(1.0, 0.5, 0.2, 100, 100), 0.5);
        assert_eq!(per_cycle(1.0, 0.5, 0.2, 100, 300), 0.5);
    }
}
