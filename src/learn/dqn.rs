//! DQN and double DQN (paper 2.2) with a 3×256 ReLU Q-network trained by Adam: the variants
//! DQN, DDQN, DDQN+ER-M, DDQN+PER-M and sequential fine-tuning (SFT: no buffer, lr/10).
//!
//! One gradient step per env step once `warmup` transitions are stored. The online network
//! evaluates o_t and o_{t+1} in one forward pass of 2·B rows (a taller product runs faster),
//! and the backward pass uses the first B rows of it. Double DQN: the online network picks
//! argmax_a' Q(o_{t+1}, a'), the target network (synced every `target_sync` env steps)
//! evaluates it; plain DQN bootstraps from max_a' of the online network itself; `bootstrap:
//! target` from max_a' of the target network (the authors' PO baselines), where the online
//! network evaluates o_t alone.

use super::checkpoint::{self, Loaded, TensorSet};
use super::nn::{Adam, Loss, Mlp, Workspace, argmax};
use super::replay::{Batch, Insertion, PrioritizedReplay, ReplayBuffer, Store, StoreNames};
use super::{Agent, LearnError, LearnStats, Transition, check_transition, explore, invalid};
use crate::rng::StageRng;
use std::path::Path;

/// Which buffer the agent learns from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReplayKind {
    /// No buffer (SFT): every `batch` env steps one update on the `batch` transitions of
    /// those steps, so each transition is trained on exactly once (with the SFT default
    /// `batch: 1`, one online update per env step).
    None,
    /// A sliding window: each step trains on the latest `batch` transitions, so each is
    /// trained on `batch` times (this project's SFT before; a small buffer in effect).
    Window,
    /// Uniform experience replay of M transitions.
    Er,
    /// Proportional prioritized experience replay of M transitions.
    Per,
}

/// How a DQN-family agent bootstraps the TD target y = r + γ·(1 − done)·boot from o_{t+1}.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Bootstrap {
    /// Double DQN (paper 2.2; kinds `ddqn` and `sft`): the online network picks
    /// argmax_a' Q(o_{t+1}, a'), the target network evaluates it.
    Double,
    /// DQN with a target network: max_a' of the target network (the authors' PO baselines,
    /// `--dqn_target_network yes`, po-4-task.bash; DQNLearner.py:193-210 `learn_vanilla`, 244-248
    /// `bellman`).
    Target,
    /// Plain DQN without a target network: max_a' of the online network itself (kind `dqn`;
    /// the authors' LF and RP baselines, `--dqn_target_network no`, colored-lf.bash,
    /// colored-cr.bash, where their `target_model` is the online model, DQNLearner.py:66-75).
    Online,
}

/// Parameters of the DQN family (kinds `dqn`, `ddqn`, `sft`); defaults and their sources in docs/learners.md.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DqnConfig {
    /// Adam learning rate (paper: 0.001; SFT: 0.0001).
    pub lr: f32,
    /// Minibatch size (paper: 32).
    pub batch: usize,
    /// Discount factor γ (paper: 0.8).
    pub gamma: f32,
    /// Widths of the hidden ReLU layers (paper: three of 256; the authors' runs: 128, 64,
    /// DQN.py `build_dqn_models`, x-*.bash `--dqn_fc1_dims 128 --dqn_fc2_dims 64`).
    pub hidden: Vec<usize>,
    /// The TD target's bootstrap: `double`, `target` or `online` ([`Bootstrap`]). Absent: the
    /// kind's own rule (`dqn`: online; `ddqn`, `sft`: double, the paper's). Left out of a
    /// stage's parameters at its default (absent), so stages from before it keep their meaning.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bootstrap: Option<Bootstrap>,
    /// TD loss: `mse` (default: the authors' squared TD error, DQNLearner.py:204-205; the
    /// paper names none) or `huber` (error clipping as in Mnih et al. 2015).
    pub loss: Loss,
    /// Env steps between syncs of the target network (ddqn, sft; paper: 200).
    pub target_sync: usize,
    /// Buffer: `er` (uniform), `per` (prioritized), `none` (SFT: each transition trained on
    /// once) or `window` (the latest `batch` transitions at every step).
    pub replay: ReplayKind,
    /// Buffer capacity M in transitions (paper: 1000, 5000, 15000, 50000).
    #[serde(rename = "M")]
    pub m: usize,
    /// ER insertion when full: `fifo` (default) or `reservoir`.
    pub insertion: Insertion,
    /// PER exponent α (paper: 0.6).
    pub alpha: f32,
    /// PER importance exponent β at a task onset (paper: 0.6), annealed linearly to 1.
    pub beta0: f32,
    /// PER: env steps after a task onset at which β reaches 1 (the task length T).
    pub beta_steps: usize,
    /// PER: added to |δ| for the priority.
    pub per_eps: f32,
    /// Transitions stored before the first update (paper: the batch size, 32).
    pub warmup: usize,
    /// ε at the start of the first task (paper: 1.0).
    pub eps_first: f32,
    /// ε at the start of later tasks (paper: 0.5).
    pub eps_later: f32,
    /// ε at the end of each task (paper: 0.2).
    pub eps_end: f32,
}

impl Default for DqnConfig {
    fn default() -> DqnConfig {
        DqnConfig {
            lr: 1e-3,
            batch: 32,
            gamma: 0.8,
            hidden: vec![256, 256, 256],
            bootstrap: None,
            loss: Loss::Mse,
            target_sync: 200,
            replay: ReplayKind::Er,
            m: 5000,
            insertion: Insertion::Fifo,
            alpha: 0.6,
            beta0: 0.6,
            beta_steps: 5000,
            per_eps: 1e-3,
            warmup: 32,
            eps_first: 1.0,
            eps_later: 0.5,
            eps_end: 0.2,
        }
    }
}

/// The DQN family is told where tasks start (its ε schedule restarts there, paper 2.2).
pub const INFORMED_OF_TASK_ONSETS: bool = true;

/// The code of the DQN family (dqn, ddqn, sft): this file keys their stages, beside
/// `learn::COMPONENT`.
pub const COMPONENT: crate::fingerprint::Component =
    crate::fingerprint::Component { name: "learn/dqn", sources: &[file!()], crates: &[] };

impl DqnConfig {
    /// ε at step `step_in_task` of task `task` (0-based) of `task_steps` steps: linear from
    /// `eps_first` (task 0) or `eps_later` to `eps_end` over each task (paper 2.2).
    pub fn epsilon(&self, task: usize, step_in_task: usize, task_steps: usize) -> f32 {
        explore::per_task(self.eps_first, self.eps_later, self.eps_end, task, step_in_task, task_steps)
    }

    /// The SFT defaults (paper 2.2: no buffer, lr / 10): one online update per env step on
    /// that step's transition, each trained on once (`batch: 1`, `warmup: 1`).
    pub fn sft_default() -> DqnConfig {
        DqnConfig { lr: 1e-4, replay: ReplayKind::None, batch: 1, warmup: 1, ..DqnConfig::default() }
    }

    /// The bootstrap rule of this config on `variant`: `bootstrap` where set, else the
    /// variant's own (DQN: online; DDQN and SFT: double).
    pub fn bootstrap_for(&self, variant: DqnVariant) -> Bootstrap {
        self.bootstrap.unwrap_or(match variant {
            DqnVariant::Dqn => Bootstrap::Online,
            DqnVariant::Ddqn | DqnVariant::Sft => Bootstrap::Double,
        })
    }

    /// Rejects every value outside its valid range, naming it.
    pub fn check(&self) -> Result<(), LearnError> {
        let pos = |name, v: f32| if v > 0.0 && v.is_finite() { Ok(()) } else { Err(invalid(name, v, "finite and > 0")) };
        let unit = |name, v: f32| if (0.0..=1.0).contains(&v) { Ok(()) } else { Err(invalid(name, v, "in [0, 1]")) };
        let count = |name, v: usize| if v >= 1 { Ok(()) } else { Err(invalid(name, v, "≥ 1")) };
        pos("lr", self.lr)?;
        count("batch", self.batch)?;
        unit("gamma", self.gamma)?;
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return Err(invalid("hidden", format!("{:?}", self.hidden), "a non-empty list of widths ≥ 1"));
        }
        count("target_sync", self.target_sync)?;
        count("M", self.m)?;
        unit("alpha", self.alpha)?;
        unit("beta0", self.beta0)?;
        count("beta_steps", self.beta_steps)?;
        pos("per_eps", self.per_eps)?;
        count("warmup", self.warmup)?;
        unit("eps_first", self.eps_first)?;
        unit("eps_later", self.eps_later)?;
        unit("eps_end", self.eps_end)?;
        Ok(())
    }
}

/// The largest value of `q` (the first of equal ones, as `argmax` picks).
fn max_of(q: &[f32]) -> f32 {
    q[argmax(q)]
}

/// The three members of the family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DqnVariant {
    /// Bootstraps from the online network's max (no target network).
    Dqn,
    /// Double DQN with a target network.
    Ddqn,
    /// Double DQN without replay buffer, lr / 10.
    Sft,
}

enum Memory {
    /// `none` and `window`: the latest `batch` transitions.
    Window(ReplayBuffer),
    Uniform(ReplayBuffer),
    Prioritized(PrioritizedReplay),
}

impl Memory {
    fn store(&self) -> &Store {
        match self {
            Memory::Window(b) | Memory::Uniform(b) => &b.store,
            Memory::Prioritized(p) => &p.store,
        }
    }
}

/// Counters and settings of a DQN checkpoint's JSON; `P` is the parameters as typed
/// ([`DqnAgent::load`]) or as written ([`DqnAgent::resume`], which has them typed already).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct Meta<P = DqnConfig> {
    kind: DqnVariant,
    params: P,
    obs_len: usize,
    n_actions: usize,
    steps: u64,
    updates: u64,
    steps_since_onset: u64,
    adam_t: u64,
    buffer_seen: u64,
    max_priority: f32,
}

/// A DQN-family agent: online (and target) Q-network, Adam, its buffer and scratch space.
pub struct DqnAgent {
    variant: DqnVariant,
    cfg: DqnConfig,
    /// `cfg.bootstrap_for(variant)`, resolved once.
    bootstrap: Bootstrap,
    obs_len: usize,
    n_actions: usize,
    online: Mlp,
    target: Option<Mlp>,
    opt: Adam,
    memory: Memory,
    steps: u64,
    updates: u64,
    steps_since_onset: u64,
    ws: Workspace,
    ws_target: Workspace,
    grad: Vec<f32>,
    batch: Batch,
    q: Vec<f32>,
    dout: Vec<f32>,
    scratch: (Vec<f32>, Vec<f32>),
}

impl DqnAgent {
    /// A fresh agent for observations of `obs_len` values and `n_actions` actions.
    pub fn new(variant: DqnVariant, cfg: &DqnConfig, obs_len: usize, n_actions: usize, rng: &mut StageRng) -> Result<DqnAgent, LearnError> {
        cfg.check()?;
        if obs_len == 0 || n_actions == 0 {
            return Err(invalid("obs_len/n_actions", format!("{obs_len}/{n_actions}"), "both ≥ 1"));
        }
        let mut sizes = vec![obs_len];
        sizes.extend(&cfg.hidden);
        sizes.push(n_actions);
        let online = Mlp::new(&sizes, rng);
        let bootstrap = cfg.bootstrap_for(variant);
        let target = (bootstrap != Bootstrap::Online).then(|| online.clone());
        let memory = match cfg.replay {
            ReplayKind::None | ReplayKind::Window => Memory::Window(ReplayBuffer::new(cfg.batch, obs_len, Insertion::Fifo)),
            ReplayKind::Er => Memory::Uniform(ReplayBuffer::new(cfg.m, obs_len, cfg.insertion)),
            ReplayKind::Per => Memory::Prioritized(PrioritizedReplay::new(cfg.m, obs_len, cfg.alpha, cfg.per_eps)),
        };
        let n = online.params.len();
        Ok(DqnAgent {
            variant,
            cfg: cfg.clone(),
            bootstrap,
            obs_len,
            n_actions,
            opt: Adam::new(cfg.lr, n),
            online,
            target,
            memory,
            steps: 0,
            updates: 0,
            steps_since_onset: 0,
            ws: Workspace::default(),
            ws_target: Workspace::default(),
            grad: vec![0.0; n],
            batch: Batch::default(),
            q: Vec::new(),
            dout: Vec::new(),
            scratch: (Vec::new(), Vec::new()),
        })
    }

    /// Floating-point operations of one training step, exactly as `compute::flops_done` counts
    /// them: forward 2B online rows (B with `bootstrap: target`), B target rows where a target
    /// network is kept, backward of B rows.
    pub fn step_flops(&self) -> u64 {
        let b = self.cfg.batch;
        let target = if self.target.is_some() { self.online.forward_flops(b) } else { 0 };
        let online_rows = if self.bootstrap == Bootstrap::Target { b } else { 2 * b };
        self.online.forward_flops(online_rows) + target + self.online.backward_flops(b)
    }

    /// The online network (tests, reports).
    pub fn online(&self) -> &Mlp {
        &self.online
    }

    fn ready(&self) -> bool {
        let len = self.memory.store().len();
        let fresh_window = match self.cfg.replay {
            // every transition of the window is new once per `batch` steps
            ReplayKind::None => len >= self.cfg.batch && self.steps.is_multiple_of(self.cfg.batch as u64),
            ReplayKind::Window => len >= self.cfg.batch,
            ReplayKind::Er | ReplayKind::Per => true,
        };
        len >= self.cfg.warmup.max(1) && fresh_window
    }

    /// One gradient step on a minibatch; returns the mean weighted loss.
    fn train_step(&mut self, rng: &mut StageRng) -> Result<f32, LearnError> {
        let b = self.cfg.batch;
        let beta = super::explore::linear(self.cfg.beta0, 1.0, self.steps_since_onset as f32 / self.cfg.beta_steps as f32);
        match &self.memory {
            Memory::Window(buf) => {
                self.batch.indices.clear();
                self.batch.indices.extend(0..buf.store.len());
                self.batch.weights.clear();
                self.batch.weights.resize(buf.store.len(), 1.0);
                buf.store.gather(&mut self.batch);
            }
            Memory::Uniform(buf) => buf.sample(b, rng, &mut self.batch),
            Memory::Prioritized(per) => per.sample(b, beta, rng, &mut self.batch),
        }
        let b = self.batch.indices.len();
        let (na, n) = (self.n_actions, self.obs_len);
        self.q.clear();
        // o_{t+1}'s online rows serve the double and online rules; `target` needs only o_t's
        let online_rows = if self.bootstrap == Bootstrap::Target { b } else { 2 * b };
        self.q.extend_from_slice(self.online.forward(&self.batch.states[..online_rows * n], online_rows, &mut self.ws));
        let qt: Option<&[f32]> = match &self.target {
            Some(t) => Some(t.forward(&self.batch.states[b * n..], b, &mut self.ws_target)),
            None => None,
        };
        self.dout.clear();
        self.dout.resize(b * na, 0.0);
        let mut loss_sum = 0.0f32;
        for r in 0..b {
            let boot = match (self.bootstrap, qt) {
                (Bootstrap::Target, Some(qt)) => max_of(&qt[r * na..(r + 1) * na]),
                (Bootstrap::Double, Some(qt)) => qt[r * na + argmax(&self.q[(b + r) * na..(b + r + 1) * na])],
                // online, and no target network (which `new` never leaves for double/target)
                _ => max_of(&self.q[(b + r) * na..(b + r + 1) * na]),
            };
            let y = self.batch.rewards[r] + self.cfg.gamma * (1.0 - self.batch.terminal[r]) * boot;
            let a = self.batch.actions[r];
            let d = self.q[r * na + a] - y;
            let (l, g) = self.cfg.loss.value_grad(d);
            let w = self.batch.weights[r];
            loss_sum += w * l;
            self.dout[r * na + a] = w * g / b as f32;
            if let Memory::Prioritized(per) = &mut self.memory {
                per.update(self.batch.indices[r], d.abs());
            }
        }
        let loss = loss_sum / b as f32;
        if !loss.is_finite() {
            return Err(LearnError::Diverged { step: self.steps, what: "TD loss", value: loss });
        }
        self.online.backward(&self.batch.states[..b * n], b, &self.dout, &mut self.ws, &mut self.grad);
        self.opt.step_layers(&mut self.online, &self.grad);
        self.updates += 1;
        Ok(loss)
    }

    /// Restores an agent from the checkpoint directory `dir`, with the parameters it holds.
    pub fn load(dir: &Path) -> Result<DqnAgent, LearnError> {
        let meta: Meta = checkpoint::read_meta(dir)?;
        DqnAgent::restore(dir, meta.kind, &meta.params, &meta)
    }

    /// Restores the agent of `variant` and parameters `cfg` (the stage's, parsed once) from
    /// `dir`, which must hold a checkpoint of exactly that variant and those parameters.
    pub fn resume(dir: &Path, variant: DqnVariant, cfg: &DqnConfig) -> Result<DqnAgent, LearnError> {
        let meta: Meta<serde_json::Value> = checkpoint::read_meta(dir)?;
        checkpoint::check_resumed(dir, meta.kind == variant, cfg, &meta.params)?;
        DqnAgent::restore(dir, variant, cfg, &meta)
    }

    /// The agent of `variant` and `cfg` with the weights, moments, buffer and counters of the
    /// checkpoint in `dir` (whose JSON is `meta`).
    fn restore<P>(dir: &Path, variant: DqnVariant, cfg: &DqnConfig, meta: &Meta<P>) -> Result<DqnAgent, LearnError> {
        let weights = Loaded::read(&dir.join("weights.safetensors"), false)?;
        let mut rng = crate::rng::rng_from_seed(0);
        let mut agent = DqnAgent::new(variant, cfg, meta.obs_len, meta.n_actions, &mut rng)?;
        let bad = |m: &str| checkpoint::invalid(dir, m);
        let sizes = agent.online.sizes().to_vec();
        agent.online = Mlp::from_params(&sizes, weights.f32("online")?).ok_or_else(|| bad("online weights do not match the config"))?;
        if agent.target.is_some() {
            agent.target = Some(Mlp::from_params(&sizes, weights.f32("target")?).ok_or_else(|| bad("target weights do not match"))?);
        }
        agent.opt.m = weights.f32("adam_m")?;
        agent.opt.v = weights.f32("adam_v")?;
        agent.opt.t = meta.adam_t;
        if agent.opt.m.len() != agent.grad.len() || agent.opt.v.len() != agent.grad.len() {
            return Err(bad("Adam moments do not match the network"));
        }
        agent.steps = meta.steps;
        agent.updates = meta.updates;
        agent.steps_since_onset = meta.steps_since_onset;
        let buf = Loaded::read(&dir.join("buffer.safetensors.zst"), true)?;
        let store = match &mut agent.memory {
            Memory::Window(b) | Memory::Uniform(b) => {
                b.seen = meta.buffer_seen;
                &mut b.store
            }
            Memory::Prioritized(p) => {
                p.seen = meta.buffer_seen;
                p.max_priority = meta.max_priority;
                for (i, v) in buf.f64("priorities")?.into_iter().enumerate() {
                    if i >= p.store.capacity {
                        return Err(bad("more priorities than the buffer holds"));
                    }
                    p.tree.set(i, v);
                }
                &mut p.store
            }
        };
        *store = Store::read_tensors(&buf, StoreNames::CHECKPOINT, Some(store.capacity), Some(store.obs_len))?;
        Ok(agent)
    }
}

impl DqnAgent {
    /// The action of highest Q for `obs` (ε-greedy's greedy half, and `greedy`).
    fn greedy_action(&mut self, obs: &[f32]) -> usize {
        let (s, out) = &mut self.scratch;
        self.online.forward_one(obs, s, out);
        argmax(out)
    }
}

impl Agent for DqnAgent {
    fn act(&mut self, obs: &[f32], epsilon: f32, rng: &mut StageRng) -> Result<usize, LearnError> {
        let n_actions = self.n_actions;
        Ok(explore::epsilon_greedy(epsilon, n_actions, rng, || self.greedy_action(obs)))
    }

    fn observe(&mut self, t: &Transition<'_>, rng: &mut StageRng) -> Result<LearnStats, LearnError> {
        check_transition(t, self.obs_len, self.n_actions)?;
        match &mut self.memory {
            Memory::Window(b) | Memory::Uniform(b) => {
                b.push(t, rng);
            }
            Memory::Prioritized(p) => {
                p.push(t);
            }
        }
        self.steps += 1;
        self.steps_since_onset += 1;
        let loss = if self.ready() { Some(self.train_step(rng)?) } else { None };
        if let Some(target) = &mut self.target
            && self.steps.is_multiple_of(self.cfg.target_sync as u64)
        {
            target.params.copy_from_slice(&self.online.params);
        }
        Ok(LearnStats { loss, td_abs: None, sigma: None })
    }

    fn on_task_start(&mut self, _task: usize) {
        self.steps_since_onset = 0;
    }

    fn shape(&self) -> Option<(usize, usize)> {
        Some((self.obs_len, self.n_actions))
    }

    fn greedy(&mut self, obs: &[f32]) -> Result<usize, LearnError> {
        Ok(self.greedy_action(obs))
    }

    fn save(&self, dir: &Path) -> Result<(), LearnError> {
        let (seen, max_priority) = match &self.memory {
            Memory::Window(b) | Memory::Uniform(b) => (b.seen, 0.0),
            Memory::Prioritized(p) => (p.seen, p.max_priority),
        };
        let meta = Meta {
            kind: self.variant,
            params: self.cfg.clone(),
            obs_len: self.obs_len,
            n_actions: self.n_actions,
            steps: self.steps,
            updates: self.updates,
            steps_since_onset: self.steps_since_onset,
            adam_t: self.opt.t,
            buffer_seen: seen,
            max_priority,
        };
        checkpoint::write_meta(dir, &meta)?;
        let mut w = TensorSet::default();
        let mut layout = self.online.layout();
        layout["tensors"] = serde_json::json!({
            "online": "the online network's parameters, flat: per layer W (in×out, row-major) then b (out), at `layers`' offsets",
            "target": "the target network's (DDQN), laid out as online",
            "adam_m": "Adam's first moments, laid out as online",
            "adam_v": "Adam's second moments, laid out as online",
        });
        w.layout(layout);
        let n = self.online.params.len();
        w.f32("online", &[n], &self.online.params);
        if let Some(t) = &self.target {
            w.f32("target", &[n], &t.params);
        }
        w.f32("adam_m", &[n], &self.opt.m);
        w.f32("adam_v", &[n], &self.opt.v);
        w.write(&dir.join("weights.safetensors"), false)?;
        let store = self.memory.store();
        let len = store.len();
        let mut b = TensorSet::default();
        store.write_tensors(&mut b, StoreNames::CHECKPOINT);
        if let Memory::Prioritized(p) = &self.memory {
            let leaves: Vec<f64> = (0..len).map(|i| p.tree.get(i)).collect();
            b.f64("priorities", &leaves);
        }
        b.write(&dir.join("buffer.safetensors.zst"), true)
    }

    fn memory_bytes(&self) -> usize {
        let nets = 1 + self.target.is_some() as usize + 3; // online, target, Adam m and v, gradient
        let acts: usize = self.online.sizes()[1..].iter().map(|w| w * 2 * self.cfg.batch).sum();
        let buffer = match &self.memory {
            Memory::Window(b) | Memory::Uniform(b) => b.store.memory_bytes(),
            Memory::Prioritized(p) => p.memory_bytes(),
        };
        4 * (nets * self.online.params.len() + 2 * acts + 2 * self.cfg.batch * self.obs_len) + buffer
    }
}
