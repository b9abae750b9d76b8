//! [`PythonAgent`]: a user's Python agent behind the [`Agent`] seam, hosted by a worker
//! process ([`Worker`]). The protocol steps the benchmark in Rust exactly as for a native
//! learner; only `act`, `observe`, the task onsets and the checkpoint cross to Python.
//!
//! Checkpoint: `agent.json` (kind `python`, the observation length and actions, the resolved
//! parameters without the probe's record) and `python/`, the folder the agent's own `save`
//! writes. A train stage resumes its parent's checkpoint only with the same parameters.

use super::config::PythonConfig;
use crate::pybridge::{BridgeError, Op, Worker, current_runtime};
use crate::learn::checkpoint::{self, META_FILE};
use crate::learn::{Agent, LearnError, LearnStats, Transition, check_transition};
use crate::rng::StageRng;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Mutex;

/// The folder of a checkpoint that the Python agent's own `save` writes.
pub const AGENT_FOLDER: &str = "python";

#[derive(Serialize, Deserialize)]
struct Meta<P> {
    kind: String,
    obs_len: usize,
    n_actions: usize,
    params: P,
}

/// A Python agent in its worker process.
#[derive(Debug)]
pub struct PythonAgent {
    worker: Mutex<Worker>,
    cfg: PythonConfig,
    obs_len: usize,
    n_actions: usize,
    /// What the agent's class claims (its `deterministic` attribute).
    pub deterministic: bool,
    /// An error of a call that cannot return one (`on_task_start`), returned by the next call.
    pending: Option<LearnError>,
    /// The next observation of the last `observe_and_act` (the worker keeps it: the next
    /// step's observation, where equal, is not sent again); empty after any other call.
    last_next_obs: Mutex<Vec<f32>>,
}

impl From<BridgeError> for LearnError {
    fn from(e: BridgeError) -> LearnError {
        LearnError::Python { entry: e.what, message: e.message }
    }
}

fn push_f32s(b: &mut Vec<u8>, xs: &[f32]) {
    b.reserve(xs.len() * 4);
    for x in xs {
        b.extend_from_slice(&x.to_le_bytes());
    }
}

/// The head of a transition's frame: action (u32), reward (f32), then a flags byte (bit 0
/// terminal, and `more` bits) and three bytes of padding, so the observations start 4-aligned.
fn push_transition_head(b: &mut Vec<u8>, t: &Transition<'_>, more: u8) {
    b.extend_from_slice(&(t.action as u32).to_le_bytes());
    b.extend_from_slice(&t.reward.to_le_bytes());
    b.extend_from_slice(&[u8::from(t.terminal) | more, 0, 0, 0]);
}

/// The learning statistics that open an `Observe` or `ObserveAct` answer: flags (u8: bit 0 a
/// loss, bit 1 a |TD|, 3 bytes padding), loss, |TD| (f32); `None` for a short answer.
fn stats_of(reply: &[u8]) -> Option<LearnStats> {
    let f = |i: usize| Some(f32::from_le_bytes(reply.get(i..i + 4)?.try_into().ok()?));
    let (flags, loss, td) = (*reply.first()?, f(4)?, f(8)?);
    Some(LearnStats { loss: (flags & 1 != 0).then_some(loss), td_abs: (flags & 2 != 0).then_some(td), sigma: None })
}

impl PythonAgent {
    /// A fresh agent of `cfg`, seeded with a 64-bit seed drawn from the stage's stream.
    pub fn new(cfg: &PythonConfig, obs_len: usize, n_actions: usize, rng: &mut StageRng) -> Result<PythonAgent, LearnError> {
        let seed: u64 = rng.random();
        PythonAgent::start(cfg, obs_len, n_actions, seed)
    }

    fn start(cfg: &PythonConfig, obs_len: usize, n_actions: usize, seed: u64) -> Result<PythonAgent, LearnError> {
        let rt = current_runtime().ok_or_else(|| LearnError::Python {
            entry: cfg.entry.clone(),
            message: "no Python runtime is set for this stage (the engine sets one for pipelines with Python methods)".into(),
        })?;
        let mut worker = Worker::start(&rt, &cfg.entry)?;
        let init = serde_json::json!({
            "root": rt.root,
            "entry": cfg.entry,
            "obs_size": obs_len,
            "n_actions": n_actions,
            "params": cfg.params,
            "seed": seed,
        });
        let reply = worker.call(Op::Init, |b| b.extend_from_slice(init.to_string().as_bytes()))?;
        #[derive(Deserialize)]
        struct Claims {
            deterministic: bool,
        }
        let claims: Claims = serde_json::from_slice(reply)
            .map_err(|e| LearnError::Python { entry: cfg.entry.clone(), message: format!("the worker's answer to Init: {e}") })?;
        Ok(PythonAgent { worker: Mutex::new(worker), cfg: cfg.clone(), obs_len, n_actions, deterministic: claims.deterministic, pending: None, last_next_obs: Mutex::new(Vec::new()) })
    }

    /// The agent of `cfg` restored from the checkpoint in `dir` (a train stage's parent),
    /// which must hold the same parameters; seeded anew from the stage's stream.
    pub fn resume(dir: &Path, cfg: &PythonConfig, rng: &mut StageRng) -> Result<PythonAgent, LearnError> {
        let meta: Meta<serde_json::Value> = checkpoint::read_meta(dir)?;
        checkpoint::check_resumed(dir, meta.kind == "python", &cfg.as_written(), &meta.params)?;
        let seed: u64 = rng.random();
        let agent = PythonAgent::start(cfg, meta.obs_len, meta.n_actions, seed)?;
        agent.load_folder(dir)?;
        Ok(agent)
    }

    /// The agent saved in `dir`, where no stage parameters say what it is (an eval stage);
    /// seed 0 (it acts greedily).
    pub fn load(dir: &Path) -> Result<PythonAgent, LearnError> {
        let meta: Meta<serde_json::Map<String, serde_json::Value>> = checkpoint::read_meta(dir)?;
        let cfg = PythonConfig::from_checkpoint(&meta.params)?;
        let agent = PythonAgent::start(&cfg, meta.obs_len, meta.n_actions, 0)?;
        agent.load_folder(dir)?;
        Ok(agent)
    }

    fn load_folder(&self, dir: &Path) -> Result<(), LearnError> {
        let folder = dir.join(AGENT_FOLDER);
        let path = std::fs::canonicalize(&folder).map_err(|e| checkpoint::invalid(&folder, e))?;
        self.call(Op::Load, |b| b.extend_from_slice(path.to_string_lossy().as_bytes())).map(|_| ())
    }

    /// The next observation the worker keeps, if any (emptied by every call but
    /// `observe_and_act`: the worker forgets it then too).
    fn kept(&self) -> std::sync::MutexGuard<'_, Vec<f32>> {
        self.last_next_obs.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn call(&self, op: Op, fill: impl FnOnce(&mut Vec<u8>)) -> Result<Vec<u8>, LearnError> {
        self.kept().clear();
        let mut w = self.worker.lock().unwrap_or_else(|p| p.into_inner());
        Ok(w.call(op, fill).map(|r| r.to_vec())?)
    }

    fn action(&mut self, obs: &[f32], epsilon: f32) -> Result<usize, LearnError> {
        if let Some(e) = self.pending.take() {
            return Err(e);
        }
        if obs.len() != self.obs_len {
            return Err(crate::learn::invalid("obs", obs.len(), format!("observations of {} values", self.obs_len)));
        }
        self.kept().clear();
        let mut w = self.worker.lock().unwrap_or_else(|p| p.into_inner());
        let reply = w.call(Op::Act, |b| {
            b.extend_from_slice(&epsilon.to_le_bytes());
            push_f32s(b, obs);
        })?;
        let a = reply.get(..4).map(|r| u32::from_le_bytes([r[0], r[1], r[2], r[3]]) as usize);
        a.ok_or_else(|| LearnError::Python { entry: self.cfg.entry.clone(), message: "a short answer to Act".into() })
    }
}

impl Agent for PythonAgent {
    fn act(&mut self, obs: &[f32], epsilon: f32, _rng: &mut StageRng) -> Result<usize, LearnError> {
        self.action(obs, epsilon)
    }

    fn observe(&mut self, t: &Transition<'_>, _rng: &mut StageRng) -> Result<LearnStats, LearnError> {
        if let Some(e) = self.pending.take() {
            return Err(e);
        }
        check_transition(t, self.obs_len, self.n_actions)?;
        self.kept().clear();
        let mut w = self.worker.lock().unwrap_or_else(|p| p.into_inner());
        let reply = w.call(Op::Observe, |b| {
            push_transition_head(b, t, 0);
            push_f32s(b, t.obs);
            push_f32s(b, t.next_obs);
        })?;
        stats_of(reply).ok_or_else(|| LearnError::Python { entry: self.cfg.entry.clone(), message: "a short answer to Observe".into() })
    }

    fn observe_and_act(&mut self, t: &Transition<'_>, next_epsilon: f32, _rng: &mut StageRng) -> Result<(LearnStats, usize), LearnError> {
        if let Some(e) = self.pending.take() {
            return Err(e);
        }
        check_transition(t, self.obs_len, self.n_actions)?;
        let mut kept = self.last_next_obs.lock().unwrap_or_else(|p| p.into_inner());
        let resent = kept.as_slice() != t.obs;
        kept.clear();
        let mut w = self.worker.lock().unwrap_or_else(|p| p.into_inner());
        let reply = w.call(Op::ObserveAct, |b| {
            // bit 1: the observation is the last answer's next one, which the worker holds
            push_transition_head(b, t, if resent { 0 } else { 2 });
            b.extend_from_slice(&next_epsilon.to_le_bytes());
            if resent {
                push_f32s(b, t.obs);
            }
            push_f32s(b, t.next_obs);
        })?;
        let short = || LearnError::Python { entry: self.cfg.entry.clone(), message: "a short answer to ObserveAct".into() };
        let stats = stats_of(reply).ok_or_else(short)?;
        let action = u32::from_le_bytes(reply.get(12..16).and_then(|a| a.try_into().ok()).ok_or_else(short)?) as usize;
        kept.extend_from_slice(t.next_obs);
        Ok((stats, action))
    }

    fn on_task_start(&mut self, task: usize) {
        // the protocol's task index is 0-based; the agent is told the 1-based task
        if let Err(e) = self.call(Op::Task, |b| b.extend_from_slice(&(task as u32 + 1).to_le_bytes())) {
            self.pending.get_or_insert(e);
        }
    }

    fn greedy(&mut self, obs: &[f32]) -> Result<usize, LearnError> {
        self.action(obs, 0.0)
    }

    fn shape(&self) -> Option<(usize, usize)> {
        Some((self.obs_len, self.n_actions))
    }

    fn save(&self, dir: &Path) -> Result<(), LearnError> {
        let meta = Meta { kind: "python".to_string(), obs_len: self.obs_len, n_actions: self.n_actions, params: self.cfg.as_written() };
        checkpoint::write_meta(dir, &meta)?;
        let folder = dir.join(AGENT_FOLDER);
        std::fs::create_dir_all(&folder).map_err(|e| checkpoint::invalid(&folder, e))?;
        let path = std::fs::canonicalize(&folder).map_err(|e| checkpoint::invalid(&folder, e))?;
        debug_assert!(dir.join(META_FILE).is_file());
        self.call(Op::Save, |b| b.extend_from_slice(path.to_string_lossy().as_bytes())).map(|_| ())
    }

    fn memory_bytes(&self) -> usize {
        // 0 where the agent cannot say (no `memory_bytes`, or it raised): a cost table's
        // cell, never a result
        self.call(Op::Memory, |_| {}).ok().and_then(|r| r.get(..8).map(|b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8])) as usize)).unwrap_or(0)
    }
}
