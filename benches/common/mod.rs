//! What the learner benches share: random observations, the transitions they step agents
//! with, and the warm-up that fills an agent's memory before a step is timed.

use arlpipe::learn::{Agent, Transition};
use arlpipe::rng::StageRng;
use rand::Rng;

/// `n` values of a random camera image, as the benchmarks' observations are (bytes / 255).
pub fn random_obs(n: usize, rng: &mut StageRng) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(0..=255u8) as f32 / 255.0).collect()
}

/// 64 random observations of `obs_len` values: the pool the benches' transitions cycle through.
pub fn observations(obs_len: usize, rng: &mut StageRng) -> Vec<Vec<f32>> {
    (0..64).map(|_| random_obs(obs_len, rng)).collect()
}

/// Transition `i` of a bench: from pool entry `i` to entry `i + ahead`, reward 0.1.
pub fn transition(pool: &[Vec<f32>], i: usize, ahead: usize, n_actions: usize) -> Transition<'_> {
    let n = pool.len();
    Transition { obs: &pool[i % n], action: i % n_actions, reward: 0.1, next_obs: &pool[(i + ahead) % n], terminal: false }
}

/// Feeds `steps` transitions to `agent`, so that its memory and learner are warm before a
/// step is timed.
pub fn warm_up(agent: &mut impl Agent, pool: &[Vec<f32>], n_actions: usize, steps: usize, rng: &mut StageRng) {
    for i in 0..steps {
        agent.observe(&transition(pool, i, 1, n_actions), rng).unwrap();
    }
}
