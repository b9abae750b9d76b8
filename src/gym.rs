//! What front ends outside Rust drive (the Python package, `python/`): an env that owns its
//! random stream and writes observations into caller-owned buffers, and greedy evaluation of
//! a policy that is not an [`Agent`] of this crate, scored by the protocol's own
//! [`evaluate`] and [`mean_return`].
//!
//! No stage runs this module; it only arranges calls of `bench` and `protocol` so that a
//! Python environment steps exactly as `arlpipe sim` does: [`SeededEnv::new`] with seed `s`
//! followed by resets without a seed draws the same spawns as `arlpipe sim --seed s`'s
//! consecutive episodes.

use crate::bench::{BenchConfig, BenchError, BenchmarkId, Env, ObsShape, ValidBench, env_of};
use crate::learn::{Agent, LearnError, LearnStats, Transition};
use crate::protocol::ProtocolError;
use crate::protocol::run::{evaluate, mean_return};
use crate::rng::{StageRng, rng_from_seed};
use std::path::Path;

/// A benchmark's checked config from a JSON object of parameters, with the checks and
/// messages of a pipeline file's `bench: {id: {...}}` ([`BenchConfig::from_params`]).
pub fn config_from_json(id: BenchmarkId, params_json: &str) -> Result<ValidBench, BenchError> {
    let params: serde_json::Map<String, serde_json::Value> = serde_json::from_str(params_json)
        .map_err(|e| BenchError::Params(format!("benchmark {id} parameters are not a JSON object: {e}")))?;
    BenchConfig::from_params(id, &params)
}

/// One env of a benchmark task with its own random stream (seeded like `arlpipe sim --seed`).
pub struct SeededEnv {
    id: BenchmarkId,
    env: Box<dyn Env>,
    rng: StageRng,
    task: usize,
}

/// What [`SeededEnv::step`] reports besides the observation it wrote.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// The reward of the step.
    pub reward: f32,
    /// The benchmark's terminal rule ended the episode.
    pub terminal: bool,
    /// A step cap that is not a terminal rule cut the episode (LF's `max_episode_steps`).
    pub truncated: bool,
}

impl SeededEnv {
    /// The env of `cfg`'s benchmark on task `task` (1-based), its stream seeded by `seed`.
    pub fn new(cfg: &ValidBench, task: usize, seed: u64) -> Result<SeededEnv, BenchError> {
        let mut env = env_of(cfg);
        env.set_task(task.wrapping_sub(1)).map_err(|_| BenchError::TaskOutOfRange {
            benchmark: cfg.id().name(),
            task,
            n_tasks: env.n_tasks(),
        })?;
        Ok(SeededEnv { id: cfg.id(), env, rng: rng_from_seed(seed), task })
    }

    /// The benchmark.
    pub fn benchmark(&self) -> BenchmarkId {
        self.id
    }

    /// The current task (1-based).
    pub fn task(&self) -> usize {
        self.task
    }

    /// Number of tasks.
    pub fn n_tasks(&self) -> usize {
        self.env.n_tasks()
    }

    /// The observation shape.
    pub fn obs_shape(&self) -> ObsShape {
        self.env.obs_shape()
    }

    /// Number of discrete actions.
    pub fn n_actions(&self) -> usize {
        self.env.n_actions()
    }

    /// Switches to task `task` (1-based) from the next reset on.
    pub fn set_task(&mut self, task: usize) -> Result<(), BenchError> {
        let n_tasks = self.env.n_tasks();
        self.env
            .set_task(task.wrapping_sub(1))
            .map_err(|_| BenchError::TaskOutOfRange { benchmark: self.id.name(), task, n_tasks })?;
        self.task = task;
        Ok(())
    }

    /// Starts an episode, first reseeding the stream when `seed` is given, and writes the
    /// first observation into `obs` (of [`ObsShape::len`] values).
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) {
        if let Some(s) = seed {
            self.rng = rng_from_seed(s);
        }
        obs.copy_from_slice(&self.env.reset(&mut self.rng));
    }

    /// Applies `action` and writes the next observation into `obs`.
    pub fn step(&mut self, action: usize, obs: &mut [f32]) -> Result<StepOutcome, BenchError> {
        let step = self.env.step(action)?;
        obs.copy_from_slice(&step.obs);
        Ok(StepOutcome { reward: step.reward, terminal: step.terminal, truncated: step.truncated })
    }

    /// The full camera image of the current state as 8-bit RGB (height, width, bytes).
    pub fn camera_rgb(&self) -> Option<(usize, usize, Vec<u8>)> {
        self.env.camera_image().map(|(w, h, img)| (h, w, quantised_to_bytes(&img)))
    }
}

/// An image of values that are multiples of 1/255 (every observation and camera image) as
/// the bytes it was quantised from.
pub fn quantised_to_bytes(img: &[f32]) -> Vec<u8> {
    img.iter().map(|v| (v * 255.0).round() as u8).collect()
}

/// A fixed policy (observation → action) as an [`Agent`] that never learns, so that the
/// protocol's [`evaluate`] scores it exactly as it scores a trained agent.
struct FixedPolicy<F> {
    policy: F,
}

impl<F: FnMut(&[f32]) -> usize + Send> Agent for FixedPolicy<F> {
    fn act(&mut self, obs: &[f32], _epsilon: f32, _rng: &mut StageRng) -> Result<usize, LearnError> {
        Ok((self.policy)(obs))
    }
    fn observe(&mut self, _t: &Transition<'_>, _rng: &mut StageRng) -> Result<LearnStats, LearnError> {
        Ok(LearnStats::default())
    }
    fn greedy(&mut self, obs: &[f32]) -> Result<usize, LearnError> {
        Ok((self.policy)(obs))
    }
    fn save(&self, _dir: &Path) -> Result<(), LearnError> {
        Ok(())
    }
    fn memory_bytes(&self) -> usize {
        0
    }
}

/// The mean return of `policy` over `episodes` greedy episodes of task `task` (1-based) of
/// `cfg`'s benchmark, each capped at the benchmark's evaluation length (30 or 80 steps) like
/// an `eval` stage: one cell P[m][n] of the protocol (`None` for no episodes). The
/// episodes' spawns come from `seed`.
pub fn evaluate_policy(
    cfg: &ValidBench,
    task: usize,
    episodes: usize,
    seed: u64,
    policy: impl FnMut(&[f32]) -> usize + Send,
) -> Result<Option<f64>, ProtocolError> {
    let mut env = SeededEnv::new(cfg, task, seed)?;
    let max_steps = cfg.id().eval_max_steps();
    let mut agent = FixedPolicy { policy };
    let records = evaluate(env.env.as_mut(), &mut agent, task - 1, episodes, max_steps, &mut env.rng)?;
    Ok(mean_return(&records))
}
