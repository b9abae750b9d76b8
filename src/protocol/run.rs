//! The pieces of one continual-RL run, as pure functions of an env, an agent and a generator:
//! babbling with the random policy, training on one task, and greedy evaluation.
//!
//! A stage of the pipeline calls exactly one of these (see `paper_stages.rs`), so a run of N
//! tasks is the chain init → train₁ → … → train_N with eval(train_n, m) for every m ≤ n.

use super::ProtocolError;
use crate::learn::replay::Store;
use crate::bench::Env;
use crate::learn::{Agent, MethodConfig, Transition};
use crate::rng::StageRng;
use super::stage_params::Truncation;
use rand::Rng;

/// One training step as the training log records it (see [`super::logs`] for the file).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    /// Step within the task (0-based).
    pub step: usize,
    /// Exploration rate used for this step's action.
    pub epsilon: f32,
    /// The action taken.
    pub action: usize,
    /// The reward received.
    pub reward: f32,
    /// The agent's training loss at this step, if it updated.
    pub loss: Option<f32>,
    /// |TD error| of the transition, if the agent reports it.
    pub td_abs: Option<f32>,
    /// ARL's adaptation radius σ, if the agent reports it.
    pub sigma: Option<f32>,
}

/// One finished episode.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeRecord {
    /// Episode index within the stage.
    pub episode: usize,
    /// Undiscounted return.
    #[serde(rename = "return")]
    pub episode_return: f64,
    /// Number of steps.
    pub length: usize,
    /// Step (within the task) at which the episode ended.
    pub end_step: usize,
    /// True when the benchmark's terminal rule ended it (false: a step cap cut it).
    pub terminal: bool,
}

/// What training on one task produced.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrainLog {
    /// Every step.
    pub steps: Vec<StepRecord>,
    /// Every episode that ended during the task (an episode cut by the task's end is not
    /// counted: its return is incomplete).
    pub episodes: Vec<EpisodeRecord>,
}

/// Runs the uniformly random policy for `steps` steps of the env's current task and records
/// every transition (the paper's babbling phase); a truncated step is stored as `truncation`
/// says.
pub fn babble(env: &mut dyn Env, steps: usize, truncation: Truncation, rng: &mut StageRng) -> Result<Store, ProtocolError> {
    let n_actions = env.n_actions();
    let mut log = Store::new(steps, env.obs_shape().len());
    let mut obs = env.reset(rng);
    for _ in 0..steps {
        let action = rng.random_range(0..n_actions);
        let step = env.step(action)?;
        let terminal = truncation.done(step.terminal, step.truncated);
        log.push(&Transition { obs: &obs, action, reward: step.reward, next_obs: &step.obs, terminal });
        obs = if step.terminal || step.truncated { env.reset(rng) } else { step.obs };
    }
    Ok(log)
}

/// Trains `agent` for `task_steps` env steps on task `task` (0-based), exploring with the
/// method's ε schedule, learning online from every transition; a truncated step is stored as
/// `truncation` says.
pub fn train_task(
    env: &mut dyn Env,
    agent: &mut dyn Agent,
    method: &MethodConfig,
    task: usize,
    task_steps: usize,
    truncation: Truncation,
    rng: &mut StageRng,
) -> Result<TrainLog, ProtocolError> {
    env.set_task(task)?;
    agent.set_task_length(task_steps);
    if method.informed_of_task_onsets() {
        agent.on_task_start(task);
    }
    let mut log = TrainLog { steps: Vec::with_capacity(task_steps), episodes: Vec::new() };
    let mut obs = env.reset(rng);
    let (mut ret, mut len) = (0.0f64, 0usize);
    // the action of a step whose observation the previous step's `observe_and_act` saw
    let mut next_action = None;
    for step_in_task in 0..task_steps {
        let epsilon = method.epsilon(task, step_in_task, task_steps);
        let action = match next_action.take() {
            Some(a) => a,
            None => agent.act(&obs, epsilon, rng)?,
        };
        let step = env.step(action)?;
        let terminal = truncation.done(step.terminal, step.truncated);
        let t = Transition { obs: &obs, action, reward: step.reward, next_obs: &step.obs, terminal };
        // where the episode and the task go on, the next action is on this step's next
        // observation: learning and acting in one call (the same calls, in the same order)
        let goes_on = !(step.terminal || step.truncated) && step_in_task + 1 < task_steps;
        let stats = if goes_on {
            let (stats, a) = agent.observe_and_act(&t, method.epsilon(task, step_in_task + 1, task_steps), rng)?;
            next_action = Some(a);
            stats
        } else {
            agent.observe(&t, rng)?
        };
        log.steps.push(StepRecord {
            step: step_in_task,
            epsilon,
            action,
            reward: step.reward,
            loss: stats.loss,
            td_abs: stats.td_abs,
            sigma: stats.sigma,
        });
        ret += step.reward as f64;
        len += 1;
        if step.terminal || step.truncated {
            log.episodes.push(EpisodeRecord {
                episode: log.episodes.len(),
                episode_return: ret,
                length: len,
                end_step: step_in_task,
                terminal: step.terminal,
            });
            (ret, len) = (0.0, 0);
            obs = env.reset(rng);
        } else {
            obs = step.obs;
        }
    }
    Ok(log)
}

/// Runs `episodes` episodes of the greedy policy (no exploration, no learning) on task `task`
/// (0-based), each capped at `max_steps` steps, and returns them.
pub fn evaluate(
    env: &mut dyn Env,
    agent: &mut dyn Agent,
    task: usize,
    episodes: usize,
    max_steps: usize,
    rng: &mut StageRng,
) -> Result<Vec<EpisodeRecord>, ProtocolError> {
    env.set_task(task)?;
    let mut out = Vec::with_capacity(episodes);
    for episode in 0..episodes {
        let mut obs = env.reset(rng);
        let (mut ret, mut length, mut terminal) = (0.0f64, 0usize, false);
        while length < max_steps {
            let step = env.step(agent.greedy(&obs)?)?;
            ret += step.reward as f64;
            length += 1;
            if step.terminal || step.truncated {
                terminal = step.terminal;
                break;
            }
            obs = step.obs;
        }
        out.push(EpisodeRecord { episode, episode_return: ret, length, end_step: length, terminal });
    }
    Ok(out)
}

/// Mean return of `episodes` (NaN-free: `None` for an empty list).
pub fn mean_return(episodes: &[EpisodeRecord]) -> Option<f64> {
    (!episodes.is_empty())
        .then(|| episodes.iter().map(|e| e.episode_return).sum::<f64>() / episodes.len() as f64)
}
