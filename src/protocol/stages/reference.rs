//! The `reference` stage of the paper's runner: one task trained alone, as the first task of
//! the method's initial agent (its chain's init stage: for ARL after babbling), then its greedy
//! policy evaluated on that task. Intransigence (Chaudhry et al. 2018) compares what the
//! sequence leaves a task, P[m][m], with this. The agent sees task m as its task 0 (ε from
//! `eps_first`, one onset), through an env that maps its task 0 to task m, so the episode
//! loops are the train stage's own.
//!
//! With `every` (a report asks for Continual World's forward transfer FT), the training is
//! also evaluated on task m every `every` steps and at its end, through the curve stage's
//! wrapper, on an env of its own and from generators seeded by what each evaluation is: the
//! training draws nothing else and is the same to the byte (`tests/protocol_paper.rs`).

use super::curve::{CurvePoints, Evaluated};
use super::files::{EvalSummary, bench_of, check_task, method_config, parent_agent, write_json};
use crate::bench::{BenchError, Env, ObsShape, Scene, Step};
use crate::protocol::run::{self, mean_return};
use crate::protocol::{ProtocolError, ReferenceParams, StageInput, StageParams, logs};
use crate::rng::StageRng;
use std::path::Path;

/// The code of `reference` stages alone, beside the shared stage code.
pub const COMPONENT: crate::fingerprint::Component =
    crate::fingerprint::Component { name: "protocol/reference", sources: &[file!()], crates: &[] };

/// An env whose task t is the inner env's task t + `offset`.
struct Shifted {
    inner: Box<dyn Env>,
    offset: usize,
}

impl Env for Shifted {
    fn reset(&mut self, rng: &mut StageRng) -> Vec<f32> {
        self.inner.reset(rng)
    }
    fn step(&mut self, action: usize) -> Result<Step, BenchError> {
        self.inner.step(action)
    }
    fn set_task(&mut self, task: usize) -> Result<(), BenchError> {
        self.inner.set_task(task + self.offset)
    }
    fn obs_shape(&self) -> ObsShape {
        self.inner.obs_shape()
    }
    fn n_actions(&self) -> usize {
        self.inner.n_actions()
    }
    fn n_tasks(&self) -> usize {
        self.inner.n_tasks() - self.offset
    }
    fn scene(&self) -> Option<Scene> {
        self.inner.scene()
    }
    fn camera_image(&self) -> Option<(usize, usize, Vec<f32>)> {
        self.inner.camera_image()
    }
}

/// The seed of a reference run's evaluation: blake3 over its parameters but `every` (the
/// engine seeds its training so too), so a reference that evaluates during its training
/// ends as the one that does not, to the byte.
fn eval_seed(p: &ReferenceParams) -> u64 {
    let mut h = blake3::Hasher::new();
    h.update(b"arlpipe reference evaluation\0");
    let without = ReferenceParams { every: None, ..p.clone() };
    h.update(serde_json::to_string(&StageParams::Reference(without).to_map()).unwrap_or_default().as_bytes());
    u64::from_le_bytes(h.finalize().as_bytes()[..8].try_into().unwrap_or([0; 8]))
}

/// The seed of the evaluation during training after `step` steps (`every`): blake3 over the
/// stage's parameters and the step.
fn curve_seed(p: &ReferenceParams, step: usize) -> u64 {
    let mut h = blake3::Hasher::new();
    h.update(b"arlpipe reference curve evaluation\0");
    h.update(serde_json::to_string(&StageParams::Reference(p.clone()).to_map()).unwrap_or_default().as_bytes());
    h.update(&(step as u64).to_le_bytes());
    u64::from_le_bytes(h.finalize().as_bytes()[..8].try_into().unwrap_or([0; 8]))
}

pub(crate) fn reference(p: &ReferenceParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), ProtocolError> {
    let cfg = bench_of(&p.place)?;
    let mut env = cfg.env()?;
    check_task("reference", p.task, env.n_tasks())?;
    let method = method_config(&p.method)?;
    let mut agent = method.resume(&parent_agent(inputs, "reference")?.join("agent"), rng)?;
    let mut alone = Shifted { inner: cfg.env()?, offset: p.task - 1 };
    let log = match p.every {
        None => run::train_task(&mut alone, agent.as_mut(), &method, 0, p.task_steps, p.truncation, rng)?,
        Some(every) => {
            if every == 0 || every > p.task_steps {
                return Err(ProtocolError::Params(format!("reference: every = {every}: must lie in 1..={} (the task's steps)", p.task_steps)));
            }
            let seed = |step: usize, _task: usize| curve_seed(p, step);
            let mut evaluated = Evaluated {
                inner: agent,
                every,
                task_steps: p.task_steps,
                episodes: p.episodes,
                tasks: vec![p.task],
                seed: &seed,
                env: cfg.env()?,
                max_steps: cfg.eval_max_steps(),
                learnt: 0,
                points: Vec::new(),
                failed: None,
            };
            let trained = run::train_task(&mut alone, &mut evaluated, &method, 0, p.task_steps, p.truncation, rng);
            if let Some(e) = evaluated.failed.take() {
                return Err(e);
            }
            let log = trained?;
            write_json(&out_dir.join("curve.json"), &CurvePoints { trained: p.task, every, points: std::mem::take(&mut evaluated.points) })?;
            agent = evaluated.inner;
            log
        }
    };
    logs::write_episodes(&out_dir.join("episodes.parquet"), p.task, &log.episodes)?;
    let mut eval_rng = crate::rng::rng_from_seed(eval_seed(p));
    let episodes = run::evaluate(env.as_mut(), agent.as_mut(), p.task - 1, p.episodes, cfg.eval_max_steps(), &mut eval_rng)?;
    let summary = EvalSummary { task: p.task, mean_return: mean_return(&episodes).unwrap_or(f64::NAN), episodes };
    // the agent itself is not kept: nothing reads it, and a buffer of 50000 would double the cache
    write_json(&out_dir.join("returns.json"), &summary)
}
