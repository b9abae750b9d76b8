//! The `curve` stage of the paper's runner (`defaults.eval_every: K`): the training of one
//! task replayed from the train stage's parent with the train stage's own random stream (the
//! engine seeds it so), the greedy policy evaluated on every seen task after every K steps
//! and after the last. The replay computes the train stage's agent again, step for step
//! (`tests/protocol_paper.rs` checks it): the curve adds stages and re-keys none, at the
//! price of training each task twice.
//!
//! The evaluations run on an env of their own, from generators seeded by what each one is
//! (this stage's parameters, the step and the task evaluated), so they draw nothing from the
//! training's stream.

use super::files::{bench_of, check_task, method_config, parent_agent, write_json};
use crate::learn::{Agent, LearnError, LearnStats, Transition};
use crate::protocol::run::{self, mean_return};
use crate::protocol::{CurveParams, ProtocolError, StageInput, StageParams};
use crate::rng::StageRng;
use std::path::Path;

/// The code of `curve` stages alone (beside the train stage's and the shared stage code).
pub const COMPONENT: crate::fingerprint::Component =
    crate::fingerprint::Component { name: "protocol/curve", sources: &[file!()], crates: &[] };

/// One evaluation of a curve: after `step` steps of training task `trained`, the greedy
/// policy's mean return on task `task` (both 1-based).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CurvePoint {
    /// Env steps of the task trained so far (K, 2K, …, T).
    pub step: usize,
    /// The task evaluated.
    pub task: usize,
    /// Mean undiscounted return of its episodes.
    pub mean_return: f64,
    /// Its episodes.
    pub episodes: usize,
}

/// What a curve stage writes (`curve.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CurvePoints {
    /// The task trained (1-based).
    pub trained: usize,
    /// Env steps between evaluations.
    pub every: usize,
    /// The evaluations, by step, then task.
    pub points: Vec<CurvePoint>,
}

/// The seed of the evaluation of task `task` after `step` steps of the curve `p`: blake3 over
/// the stage's parameters (what it means), the step and the task.
pub fn eval_seed(p: &CurveParams, step: usize, task: usize) -> u64 {
    let mut h = blake3::Hasher::new();
    h.update(b"arlpipe curve evaluation\0");
    h.update(serde_json::to_string(&StageParams::Curve(p.clone()).to_map()).unwrap_or_default().as_bytes());
    h.update(&(step as u64).to_le_bytes());
    h.update(&(task as u64).to_le_bytes());
    u64::from_le_bytes(h.finalize().as_bytes()[..8].try_into().unwrap_or([0; 8]))
}

/// The agent in training, evaluated on `tasks` after every `every`-th transition it learns
/// and after the last (`task_steps`); the curve stage's, and a reference run's with `every`.
pub(super) struct Evaluated<'a> {
    pub inner: Box<dyn Agent>,
    /// Env steps between evaluations.
    pub every: usize,
    /// Env steps of the task trained: the last evaluation comes after them.
    pub task_steps: usize,
    /// Greedy episodes of each evaluation.
    pub episodes: usize,
    /// The tasks of `env` evaluated (1-based), in this order.
    pub tasks: Vec<usize>,
    /// The seed of the evaluation of a task (second argument) after a step count (first).
    pub seed: &'a (dyn Fn(usize, usize) -> u64 + Sync),
    /// The evaluations' own env: they touch nothing of the training's.
    pub env: Box<dyn crate::bench::Env>,
    pub max_steps: usize,
    /// Transitions learnt so far.
    pub learnt: usize,
    pub points: Vec<CurvePoint>,
    /// An evaluation that failed: training stops, and the stage fails with it.
    pub failed: Option<ProtocolError>,
}

impl Evaluated<'_> {
    fn evaluate(&mut self) -> Result<(), ProtocolError> {
        for &task in &self.tasks {
            let mut rng = crate::rng::rng_from_seed((self.seed)(self.learnt, task));
            let episodes = run::evaluate(self.env.as_mut(), self.inner.as_mut(), task - 1, self.episodes, self.max_steps, &mut rng)?;
            let mean = mean_return(&episodes).unwrap_or(f64::NAN);
            self.points.push(CurvePoint { step: self.learnt, task, mean_return: mean, episodes: episodes.len() });
        }
        Ok(())
    }
}

impl Agent for Evaluated<'_> {
    fn act(&mut self, obs: &[f32], epsilon: f32, rng: &mut StageRng) -> Result<usize, LearnError> {
        self.inner.act(obs, epsilon, rng)
    }

    fn observe(&mut self, t: &Transition<'_>, rng: &mut StageRng) -> Result<LearnStats, LearnError> {
        let stats = self.inner.observe(t, rng)?;
        self.learnt += 1;
        if (self.learnt.is_multiple_of(self.every) || self.learnt == self.task_steps)
            && let Err(e) = self.evaluate()
        {
            self.failed = Some(e);
            return Err(LearnError::Params { kind: "curve".into(), message: "an evaluation failed".into() });
        }
        Ok(stats)
    }

    fn babble(&mut self, data: &crate::learn::replay::Store, rng: &mut StageRng) -> Result<(), LearnError> {
        self.inner.babble(data, rng)
    }

    fn on_task_start(&mut self, task: usize) {
        self.inner.on_task_start(task)
    }

    fn set_task_length(&mut self, task_steps: usize) {
        self.inner.set_task_length(task_steps)
    }

    fn greedy(&mut self, obs: &[f32]) -> Result<usize, LearnError> {
        self.inner.greedy(obs)
    }

    fn shape(&self) -> Option<(usize, usize)> {
        self.inner.shape()
    }

    fn save(&self, dir: &Path) -> Result<(), LearnError> {
        self.inner.save(dir)
    }

    fn memory_bytes(&self) -> usize {
        self.inner.memory_bytes()
    }

    fn centroids(&self) -> Option<Vec<Vec<f32>>> {
        self.inner.centroids()
    }

    fn top_td_observations(&self) -> Option<Vec<Vec<f32>>> {
        self.inner.top_td_observations()
    }
}

pub(crate) fn curve(p: &CurveParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), ProtocolError> {
    // what the train stage does before its training, in its order (only a Python agent's
    // resume draws from `rng`, its seed, as the train stage's does)
    let cfg = bench_of(&p.place)?;
    let mut env = cfg.env()?;
    check_task("curve", p.task, env.n_tasks())?;
    check_task("curve", p.evaluated, env.n_tasks())?;
    if p.every == 0 || p.every > p.task_steps {
        return Err(ProtocolError::Params(format!("curve: every = {}: must lie in 1..={} (the task's steps)", p.every, p.task_steps)));
    }
    let method = method_config(&p.method)?;
    let inner = method.resume(&parent_agent(inputs, "curve")?.join("agent"), rng)?;
    let seed = |step: usize, task: usize| eval_seed(p, step, task);
    let mut agent = Evaluated {
        inner,
        every: p.every,
        task_steps: p.task_steps,
        episodes: p.episodes,
        tasks: (1..=p.evaluated).collect(),
        seed: &seed,
        env: cfg.env()?,
        max_steps: cfg.eval_max_steps(),
        learnt: 0,
        points: Vec::new(),
        failed: None,
    };
    let trained = run::train_task(env.as_mut(), &mut agent, &method, p.task - 1, p.task_steps, p.truncation, rng);
    if let Some(e) = agent.failed.take() {
        return Err(e);
    }
    trained?;
    // the replayed agent's digest, to check against the train stage's agent (the agent itself,
    // buffer and all, would double the cache)
    let scratch = out_dir.join("replayed");
    super::files::save_agent(&agent, env.obs_shape(), &scratch, false)?;
    let digest = agent_digest(&scratch.join("agent"))?;
    std::fs::remove_dir_all(&scratch).map_err(|e| ProtocolError::io(&scratch, e))?;
    super::files::write(&out_dir.join("agent.blake3"), format!("{digest}\n"))?;
    write_json(&out_dir.join("curve.json"), &CurvePoints { trained: p.task, every: p.every, points: agent.points })
}

/// blake3 over an agent checkpoint's files (names and bytes, in name order): a train stage's
/// `agent/` gives the same digest where the replay computed the same agent.
pub fn agent_digest(dir: &Path) -> Result<String, ProtocolError> {
    let mut names: Vec<std::path::PathBuf> =
        std::fs::read_dir(dir).map_err(|e| ProtocolError::io(dir, e))?.filter_map(|e| e.ok().map(|e| e.path())).collect();
    names.sort();
    let mut h = blake3::Hasher::new();
    for path in names {
        let bytes = std::fs::read(&path).map_err(|e| ProtocolError::io(&path, e))?;
        h.update(path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default().as_bytes());
        h.update(&(bytes.len() as u64).to_le_bytes());
        h.update(&bytes);
    }
    Ok(h.finalize().to_hex().to_string())
}
