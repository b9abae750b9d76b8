//! Adiabatic reinforcement learning (paper 2.3): an AR learner S acts ε-greedily on its Q
//! values; wake phases store each transition with its |TD error| in a ring of C and train S's
//! solver only, on buffer minibatches mixed with samples that the frozen long-term memory L
//! generates; each sleep copies S to L, resets σ to σ0 and trains S's generator and solver on
//! the top χ fraction of the buffer by |TD| mixed with L's samples until σ reaches its floor
//! (or a step limit); then the buffer is emptied. ARL is never told task onsets.
//!
//! When it sleeps: `sleeps_per_task` (default 1, the paper's Table 3 default and the
//! authors' cycles) cuts the protocol's task length into cycles, each wake C, sleep, wake to
//! the cycle's end; `sleeps_per_task: null` sleeps whenever C transitions are buffered.
//! Selective replay's query component is L's best match of a real sample, unless no
//! component explains it (`query_gate`): then a uniformly random one.
//!
//! Babbling (`Agent::babble`) initialises S from random-policy transitions (σ annealed from
//! `sigma_babble`), as one pool or online through a ring (`babble_ring`); L is this babbled
//! model from the start, or the untrained one until the first sleep (`l_from_babble`).

mod config;

pub use config::ArlConfig;

use super::ar::{ArLearner, ArScratch, Readout};
use super::checkpoint::{self, Loaded, TensorSet};
use super::gmm::{Annealer, Gmm};
use super::replay::{Store, StoreNames, decode};
use super::{Agent, LearnError, LearnStats, Transition, argmax, check_transition, explore, invalid};
use crate::rng::StageRng;
use rand::Rng;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

/// `l_best` of a real sample that no component of L explains (see `query_gate`).
const GATED: u32 = u32::MAX;

/// L's component `best` of a real sample as `l_best` keeps it, or [`GATED`] when its
/// log-score `score` does not pass the novelty gate `query_gate`.
fn gated_component(query_gate: Option<f32>, best: usize, score: f32) -> u32 {
    match query_gate {
        Some(gate) if score <= gate => GATED,
        _ => best as u32,
    }
}

/// ARL is never told where tasks start (paper 2.3): it finds them by itself, or not at all.
pub const INFORMED_OF_TASK_ONSETS: bool = false;

/// The code of ARL (the learner, its GMM generator and its readout solver): these files
/// key ARL stages, beside `learn::COMPONENT`.
pub const COMPONENT: crate::fingerprint::Component = crate::fingerprint::Component {
    name: "learn/arl",
    sources: &[file!(), "src/learn/arl/config.rs", "src/learn/gmm/mod.rs", "src/learn/gmm/annealer.rs", "src/learn/gmm/update.rs", "src/learn/ar.rs"],
    crates: &[],
};

/// Counters of an ARL checkpoint's JSON; `P` is the parameters as typed ([`ArlAgent::load`])
/// or as written ([`ArlAgent::resume`], which has them typed already).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct Meta<P = ArlConfig> {
    kind: String,
    params: P,
    obs_len: usize,
    n_actions: usize,
    steps: u64,
    sleeps: u64,
    updates: u64,
    /// Transitions written into the wake buffer since it was last emptied (the ring's
    /// position is this mod C).
    #[serde(default)]
    ring_writes: u64,
    /// What selective replay did, for reading a run (see [`ReplayCounts`]).
    #[serde(default)]
    replay: ReplayCounts,
}

/// Counters of selective replay and the sleeps, kept in the checkpoint's JSON so that a run
/// can be read afterwards (where ARL's learning fails): nothing learns from them.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReplayCounts {
    /// Real samples whose L component was queried for generated samples.
    pub queries: u64,
    /// Of those, the ones the novelty gate sent to a uniformly random component.
    pub gated: u64,
    /// σ at the end of each sleep, in order.
    pub sleep_sigma_end: Vec<f32>,
    /// Generator SGD steps of each sleep, in order.
    pub sleep_steps: Vec<u32>,
}

/// Reused buffers of one minibatch.
#[derive(Debug, Clone, Default)]
struct Work {
    idx: Vec<usize>,
    x: Vec<f32>,
    actions: Vec<usize>,
    targets: Vec<f32>,
    weights: Vec<f32>,
    best: Vec<usize>,
    /// Buffered rows of a wake minibatch drawn for the first time this wake phase.
    fresh: Vec<usize>,
    gx: Vec<f32>,
    ga: Vec<usize>,
    gy: Vec<f32>,
    dq: Vec<f32>,
    wgrad: Vec<f32>,
    one: (Vec<f32>, Vec<f32>),
}

/// S's responsibilities of the last two observations it scored one at a time. Acting scores
/// o_t, the TD error of (o_t, o_{t+1}) scores both, and o_{t+1} is the next step's o_t: with
/// these two kept, each observation goes through the one-row 2D×K product once instead of
/// three times. Valid only while S's generator does not change (emptied when it does).
#[derive(Debug, Clone, Default)]
struct RecentScores {
    obs: [Vec<f32>; 2],
    resp: [Vec<f32>; 2],
    valid: [bool; 2],
    /// The entry used last (the other one is replaced next).
    last: usize,
}

/// The ARL agent.
pub struct ArlAgent {
    cfg: ArlConfig,
    obs_len: usize,
    n_actions: usize,
    s: ArLearner,
    l: ArLearner,
    buf: Store,
    td: Vec<f32>,
    /// L's best-matching component of each buffered observation: selective replay's query
    /// components. L changes only when a sleep starts, so a row's component is found once,
    /// when the row enters the buffer (and for the sleep's pool when L changes), instead of
    /// by a product over the minibatch at every step.
    l_best: Vec<u32>,
    /// S's responsibilities of each buffered row's o_t and o_{t+1} (2K per row), kept from
    /// the first wake minibatch that drew the row (`wake_resp_known`). S's generator does not
    /// change during a wake phase, and a row's responsibilities do not depend on the rows
    /// beside it in a product, so a row drawn again (a row is drawn about B times a phase, on
    /// average) gets the same values without its two rows of the 2D×K product. Emptied with the
    /// buffer at each sleep, the only place S's generator changes.
    wake_resp: Vec<f32>,
    wake_resp_known: Vec<bool>,
    recent: RecentScores,
    ann: Annealer,
    /// Wake steps observed (the global step count since babbling: the sleep clock).
    steps: u64,
    sleeps: u64,
    updates: u64,
    /// Transitions written into the buffer since it was last emptied.
    ring_writes: u64,
    replay: ReplayCounts,
    /// The protocol's task length T (`Agent::set_task_length`): `sleeps_per_task` cuts it
    /// into cycles.
    task_steps: Option<usize>,
    /// The 64 highest-|TD| observations of the first sleep since this agent was made, loaded
    /// or saved: Fig. 7 shows "the 60 highest TD-error samples collected during the first
    /// wake phase" of each task, and a train stage loads its parent's checkpoint, trains one
    /// task and saves. Only recorded: nothing learns from it.
    top_obs: Vec<u8>,
    /// Whether the next sleep records `top_obs`. `save` re-arms it (hence atomic: `save`
    /// takes `&self`), so that an agent that goes on after a save records what one loaded
    /// from that checkpoint does, and a reload changes no byte.
    top_pending: AtomicBool,
    ss: ArScratch,
    ls: ArScratch,
    w: Work,
}

impl ArlAgent {
    /// A fresh (un-babbled) agent; L starts as a copy of S.
    pub fn new(cfg: &ArlConfig, obs_len: usize, n_actions: usize, rng: &mut StageRng) -> Result<ArlAgent, LearnError> {
        cfg.check()?;
        if obs_len == 0 || n_actions == 0 {
            return Err(invalid("obs_len/n_actions", format!("{obs_len}/{n_actions}"), "both ≥ 1"));
        }
        let generator = Gmm::new(cfg.k, obs_len, cfg.mu_init, cfg.prec_cap, rng);
        let solver = Readout::new(cfg.k, n_actions, rng);
        let s = ArLearner { generator, solver };
        let ann = Annealer {
            sigma: cfg.sigma0,
            lr: cfg.gen_lr,
            sigma_floor: cfg.sigma_floor,
            lr_floor: cfg.gen_lr_floor,
            factor: cfg.sigma_factor,
            window: cfg.anneal_window,
            delta: cfg.anneal_delta,
            carry_loop: cfg.anneal_carry_loop,
            keep_state: cfg.anneal_keep_state,
            loop_sum: 0.0,
            loop_n: 0,
            level: Vec::new(),
        };
        Ok(ArlAgent {
            cfg: cfg.clone(),
            obs_len,
            n_actions,
            l: s.clone(),
            s,
            buf: Store::new(cfg.c, obs_len),
            td: Vec::new(),
            l_best: Vec::new(),
            wake_resp: Vec::new(),
            wake_resp_known: Vec::new(),
            recent: RecentScores::default(),
            ann,
            steps: 0,
            sleeps: 0,
            updates: 0,
            ring_writes: 0,
            replay: ReplayCounts::default(),
            task_steps: None,
            top_obs: Vec::new(),
            top_pending: AtomicBool::new(true),
            ss: ArScratch::default(),
            ls: ArScratch::default(),
            w: Work::default(),
        })
    }

    /// The short-term learner S (tests, reports).
    pub fn learner(&self) -> &ArLearner {
        &self.s
    }

    /// Sleep phases completed.
    pub fn sleeps(&self) -> u64 {
        self.sleeps
    }

    /// What selective replay and the sleeps did so far.
    pub fn replay_counts(&self) -> &ReplayCounts {
        &self.replay
    }

    /// Floating-point operations of one wake step, exactly as `compute::flops_done` counts them:
    /// per observation S's one-row scores of o_t and o_{t+1} (with its readout) and L's
    /// component of o_t; per update L's scores and Q of the G generated rows, S's scores of
    /// the G generated rows and its Q of the 2B + G rows, and the solver's loss and gradient
    /// on B + G rows. This is the steady state, where every buffered row of the minibatch was
    /// drawn before in the wake phase (see `wake_resp`); a row's first draw adds S's scores
    /// of its o_t and o_{t+1}, 2·2·2D·K.
    pub fn wake_step_flops(&self) -> u64 {
        let (b, g, d, k, na) = (self.cfg.batch, self.cfg.generated(), self.obs_len, self.cfg.k, self.n_actions);
        let scores = |rows: usize| 2 * rows * 2 * d * k;
        let readout = |rows: usize| 2 * rows * k * na;
        let per_observation = 3 * 4 * d * k + 2 * readout(1);
        let per_update = scores(g) + readout(g) + scores(g) + readout(2 * b + g) + readout(b + g) + 2 * k * (b + g) * na;
        (per_observation + per_update) as u64
    }

    /// S's Q values of one observation into `self.w.one.1`, its responsibilities taken from
    /// `recent` when S scored the same observation last or the time before.
    fn s_q_one(&mut self, x: &[f32]) {
        let r = &mut self.recent;
        let same = |o: &[f32]| o.len() == x.len() && o.iter().zip(x).all(|(a, b)| a.to_bits() == b.to_bits());
        let i = match (0..2).find(|&i| r.valid[i] && same(&r.obs[i])) {
            Some(i) => i,
            None => {
                let i = 1 - r.last;
                self.s.generator.log_scores_one(x, &mut r.resp[i]);
                Gmm::softmax_rows(&mut r.resp[i], self.cfg.k);
                r.obs[i].clear();
                r.obs[i].extend_from_slice(x);
                r.valid[i] = true;
                i
            }
        };
        r.last = i;
        self.s.solver.forward(&r.resp[i], 1, &mut self.w.one.1);
    }

    /// Finds L's component of buffered row `slot` from the row as stored (u8), so that a
    /// reloaded agent finds the same one.
    fn l_component(&mut self, slot: usize) -> u32 {
        let (x, scores) = (&mut self.w.gx, &mut self.w.one.0);
        x.resize(self.obs_len, 0.0);
        self.buf.decode_obs(slot, false, x);
        let best = self.l.best_component_one(x, scores);
        gated_component(self.cfg.query_gate, best, scores[best])
    }

    /// One step on the transitions `self.w.idx` of `store`: the solver always (TD targets from
    /// S, pseudo-targets from L for `with_gen`), the generator when `train_gen`. Returns
    /// (solver loss, generator loss).
    fn step(&mut self, store: &Store, with_gen: bool, train_gen: bool, rng: &mut StageRng) -> Result<(f32, f32), LearnError> {
        let (d, na) = (self.obs_len, self.n_actions);
        let b = self.w.idx.len();
        let g = if with_gen { self.cfg.generated() } else { 0 };
        let w = &mut self.w;
        w.actions.clear();
        w.actions.extend(w.idx.iter().map(|&i| store.actions[i] as usize));
        w.gy.clear();
        if g > 0 {
            w.best.clear();
            let k = self.cfg.k;
            for &i in &w.idx {
                // A gated row draws a uniformly random component at each use (the authors'
                // categorical over equal clipped scores).
                w.best.push(match self.l_best[i] {
                    GATED => {
                        self.replay.gated += 1;
                        rng.random_range(0..k)
                    }
                    c => c as usize,
                });
            }
            self.replay.queries += w.idx.len() as u64;
            self.l.selective_sample(&w.best, &w.actions, g, self.cfg.clip_samples, rng, &mut self.ls, &mut w.gx, &mut w.ga, &mut w.gy);
            w.actions.extend_from_slice(&w.ga);
        }
        if train_gen {
            // Rows: b real o_t, then g generated, then b real o_{t+1}; the generator's step
            // below reads their log-scores.
            w.x.resize((2 * b + g) * d, 0.0);
            for (r, &i) in w.idx.iter().enumerate() {
                store.decode_obs(i, false, &mut w.x[r * d..(r + 1) * d]);
                store.decode_obs(i, true, &mut w.x[(b + g + r) * d..(b + g + r + 1) * d]);
            }
            w.x[b * d..(b + g) * d].copy_from_slice(&w.gx[..g * d]);
            self.s.q_values(&w.x, 2 * b + g, &mut self.ss);
        } else {
            self.wake_q_values(store, g);
        }
        let w = &mut self.w;
        w.targets.clear();
        for (r, &i) in w.idx.iter().enumerate() {
            let qn = &self.ss.q[(b + g + r) * na..(b + g + r + 1) * na];
            let boot = qn[argmax(qn)];
            w.targets.push(store.rewards[i] + self.cfg.gamma * (1.0 - store.terminal[i] as f32) * boot);
        }
        w.targets.extend_from_slice(&w.gy);
        w.weights.clear();
        w.weights.resize(b, 1.0 / b as f32);
        w.weights.resize(b + g, 1.0 / g.max(1) as f32);
        let loss = self.s.solver.loss_grad(&self.ss.resp, b + g, &w.actions, &w.targets, &w.weights, &mut w.dq, &mut w.wgrad);
        if !loss.is_finite() {
            return Err(LearnError::Diverged { step: self.steps, what: "solver loss", value: loss });
        }
        super::nn::sgd_step(&mut self.s.solver.w, &w.wgrad, self.cfg.solver_lr);
        let mut gen_loss = 0.0;
        if train_gen {
            let ratio = if g > 0 { self.cfg.gen_ratio } else { 0.0 };
            w.weights.clear();
            w.weights.resize(b, 1.0 / ((ratio + 1.0) * b as f32));
            w.weights.resize(b + g, ratio / ((ratio + 1.0) * g.max(1) as f32));
            let scales = [self.cfg.scale_pi, self.cfg.scale_mu, self.cfg.scale_prec];
            gen_loss = self.s.generator.sgd_step_from_scores(b + g, &w.weights, self.ann.sigma, self.ann.lr, scales, &mut self.ss.gmm);
            if !gen_loss.is_finite() {
                return Err(LearnError::Diverged { step: self.steps, what: "generator loss", value: gen_loss });
            }
        }
        self.updates += 1;
        Ok((loss, gen_loss))
    }

    /// S's Q values of the wake minibatch's rows (b real o_t, g generated, b real o_{t+1},
    /// as `step` lays them out) into `self.ss`: the responsibilities of rows drawn before in
    /// this wake phase come from `wake_resp`, the rest (first draws and the generated rows)
    /// from one product.
    fn wake_q_values(&mut self, store: &Store, g: usize) {
        let (d, k) = (self.obs_len, self.cfg.k);
        let b = self.w.idx.len();
        let w = &mut self.w;
        if self.wake_resp_known.len() < store.len() {
            self.wake_resp_known.resize(store.len(), false);
            self.wake_resp.resize(store.len() * 2 * k, 0.0);
        }
        // Rows to score: each first-drawn buffered row's o_t and o_{t+1}, then the generated.
        w.fresh.clear();
        for &i in &w.idx {
            if !self.wake_resp_known[i] {
                self.wake_resp_known[i] = true;
                w.fresh.push(i);
            }
        }
        let f = w.fresh.len();
        w.x.resize((2 * f + g) * d, 0.0);
        for (r, &i) in w.fresh.iter().enumerate() {
            store.decode_obs(i, false, &mut w.x[2 * r * d..(2 * r + 1) * d]);
            store.decode_obs(i, true, &mut w.x[(2 * r + 1) * d..(2 * r + 2) * d]);
        }
        w.x[2 * f * d..(2 * f + g) * d].copy_from_slice(&w.gx[..g * d]);
        self.s.generator.log_scores(&w.x, 2 * f + g, &mut self.ss.gmm);
        let scored = &mut self.ss.gmm.scores[..(2 * f + g) * k];
        Gmm::softmax_rows(scored, k);
        for (r, &i) in w.fresh.iter().enumerate() {
            self.wake_resp[2 * i * k..(2 * i + 2) * k].copy_from_slice(&scored[2 * r * k..(2 * r + 2) * k]);
        }
        let resp = &mut self.ss.resp;
        resp.resize((2 * b + g) * k, 0.0);
        for (r, &i) in w.idx.iter().enumerate() {
            resp[r * k..(r + 1) * k].copy_from_slice(&self.wake_resp[2 * i * k..(2 * i + 1) * k]);
            resp[(b + g + r) * k..(b + g + r + 1) * k].copy_from_slice(&self.wake_resp[(2 * i + 1) * k..(2 * i + 2) * k]);
        }
        resp[b * k..(b + g) * k].copy_from_slice(&scored[2 * f * k..]);
        self.s.solver.forward(resp, 2 * b + g, &mut self.ss.q);
    }

    /// Trains the generator (and solver) on `store` rows `pool` until σ reaches its floor or
    /// `max_steps`, annealing from `sigma_start`.
    /// Returns the steps it took.
    fn anneal_phase(&mut self, store: &Store, pool: &[usize], with_gen: bool, sigma_start: f32, max_steps: usize, rng: &mut StageRng) -> Result<u32, LearnError> {
        // The generator changes at every step from here: no kept responsibilities hold.
        self.wake_resp_known.clear();
        self.recent.valid = [false; 2];
        self.ann.start(sigma_start, self.cfg.gen_lr);
        let mut steps = 0;
        for _ in 0..max_steps {
            steps += 1;
            self.w.idx.clear();
            for _ in 0..self.cfg.batch {
                self.w.idx.push(pool[rng.random_range(0..pool.len())]);
            }
            let (_, gen_loss) = self.step(store, with_gen, true, rng)?;
            self.ann.record(gen_loss);
            if self.ann.done() {
                break;
            }
        }
        Ok(steps)
    }

    /// Babbling as the authors ran it: after each babbled transition t, once `batch` are
    /// stored, one SGD step of generator and solver on a minibatch drawn from the ring of the
    /// last `ring` transitions, annealing σ from `sigma_start` (the policy is random, so this
    /// equals learning while babbling).
    fn babble_online(&mut self, store: &Store, ring: usize, sigma_start: f32, rng: &mut StageRng) -> Result<(), LearnError> {
        self.wake_resp_known.clear();
        self.recent.valid = [false; 2];
        self.ann.start(sigma_start, self.cfg.gen_lr);
        for t in 0..store.len() {
            let lo = (t + 1).saturating_sub(ring);
            if t + 1 - lo < self.cfg.batch {
                continue;
            }
            self.w.idx.clear();
            for _ in 0..self.cfg.batch {
                self.w.idx.push(rng.random_range(lo..=t));
            }
            let (_, gen_loss) = self.step(store, false, true, rng)?;
            self.ann.record(gen_loss);
        }
        Ok(())
    }

    fn sleep(&mut self, rng: &mut StageRng) -> Result<(), LearnError> {
        self.l = self.s.clone();
        let mut order: Vec<usize> = (0..self.buf.len()).collect();
        order.sort_by(|&a, &b| self.td[b].total_cmp(&self.td[a]).then(a.cmp(&b)));
        let n = self.obs_len;
        if self.top_pending.swap(false, Ordering::Relaxed) {
            self.top_obs.clear();
            for &i in order.iter().take(64) {
                self.top_obs.extend_from_slice(&self.buf.obs[i * n..(i + 1) * n]);
            }
        }
        let n_top = ((self.cfg.chi * order.len() as f32).floor() as usize).max(1);
        // The new L's components of the pool's observations, in one product.
        let w = &mut self.w;
        w.x.resize(n_top * n, 0.0);
        for (r, &i) in order[..n_top].iter().enumerate() {
            self.buf.decode_obs(i, false, &mut w.x[r * n..(r + 1) * n]);
        }
        self.l.best_components(&w.x, n_top, &mut self.ls, &mut w.best);
        let k = self.cfg.k;
        for (r, (&i, &c)) in order[..n_top].iter().zip(&w.best).enumerate() {
            self.l_best[i] = gated_component(self.cfg.query_gate, c, self.ls.gmm.scores[r * k + c]);
        }
        let store = std::mem::replace(&mut self.buf, Store::new(0, 0));
        let result = self.anneal_phase(&store, &order[..n_top], true, self.cfg.sigma0, self.cfg.sleep_max_steps, rng);
        self.buf = store;
        self.empty_buffer();
        self.sleeps += 1;
        self.replay.sleep_sigma_end.push(self.ann.sigma);
        let steps = result?;
        self.replay.sleep_steps.push(steps);
        Ok(())
    }

    /// Empties the wake buffer and everything kept per buffered row.
    fn empty_buffer(&mut self) {
        self.buf.clear();
        self.td.clear();
        self.l_best.clear();
        self.wake_resp_known.clear();
        self.ring_writes = 0;
    }

    /// The sleep clock: (steps per cycle, wake steps before the cycle's sleep) when
    /// `sleeps_per_task` is set, from the task length the protocol gave.
    fn cycle(&self) -> Result<Option<(u64, u64)>, LearnError> {
        let Some(n) = self.cfg.sleeps_per_task else { return Ok(None) };
        let Some(t) = self.task_steps else {
            return Err(invalid("sleeps_per_task", n, "null, unless the task length is known (Agent::set_task_length)"));
        };
        let period = (t / n).max(1) as u64;
        Ok(Some((period, (self.cfg.c as u64).min(period))))
    }

    /// Restores an agent from the checkpoint directory `dir`, with the parameters it holds.
    pub fn load(dir: &Path) -> Result<ArlAgent, LearnError> {
        let meta: Meta = checkpoint::read_meta(dir)?;
        ArlAgent::restore(dir, &meta.params, &meta)
    }

    /// Restores the agent of parameters `cfg` (the stage's, parsed once) from `dir`, which
    /// must hold an ARL checkpoint of exactly those parameters.
    pub fn resume(dir: &Path, cfg: &ArlConfig) -> Result<ArlAgent, LearnError> {
        let meta: Meta<serde_json::Value> = checkpoint::read_meta(dir)?;
        checkpoint::check_resumed(dir, meta.kind == "arl", cfg, &meta.params)?;
        ArlAgent::restore(dir, cfg, &meta)
    }

    /// The agent of `cfg` with the models, annealer, buffer and counters of the checkpoint in
    /// `dir` (whose JSON is `meta`).
    fn restore<P>(dir: &Path, cfg: &ArlConfig, meta: &Meta<P>) -> Result<ArlAgent, LearnError> {
        let mut rng = crate::rng::rng_from_seed(0);
        let mut a = ArlAgent::new(cfg, meta.obs_len, meta.n_actions, &mut rng)?;
        let wts = Loaded::read(&dir.join("weights.safetensors"), false)?;
        let bad = |m: &str| checkpoint::invalid(dir, m);
        for (name, learner) in [("S", &mut a.s), ("L", &mut a.l)] {
            let g = &mut learner.generator;
            g.logits = wts.f32(&format!("{name}.logits"))?;
            g.mu = wts.f32(&format!("{name}.mu"))?;
            g.prec = wts.f32(&format!("{name}.prec"))?;
            learner.solver.w = wts.f32(&format!("{name}.W"))?;
            learner.solver.b = wts.f32(&format!("{name}.b"))?;
            let (k, dd) = (g.k, g.dim);
            if g.logits.len() != k || g.mu.len() != k * dd || g.prec.len() != k * dd
                || learner.solver.w.len() != k * meta.n_actions || learner.solver.b.len() != meta.n_actions
            {
                return Err(bad("learner tensors do not match the config"));
            }
            g.refresh();
        }
        let ann = wts.f64("annealer")?;
        if ann.len() != 4 {
            return Err(bad("annealer state has the wrong length"));
        }
        a.ann.sigma = ann[0] as f32;
        a.ann.lr = ann[1] as f32;
        a.ann.loop_sum = ann[2];
        a.ann.loop_n = ann[3] as usize;
        a.ann.level = wts.f64("annealer_level")?;
        let buf = Loaded::read(&dir.join("buffer.safetensors.zst"), true)?;
        a.buf = Store::read_tensors(&buf, StoreNames::CHECKPOINT, Some(a.buf.capacity), Some(meta.obs_len))?;
        a.td = buf.f32("td")?;
        a.top_obs = buf.u8("top_obs")?;
        if a.td.len() != a.buf.len() {
            return Err(bad("buffer columns have inconsistent lengths"));
        }
        // Found again as `observe` found them: every buffered row entered under this L.
        for i in 0..a.buf.len() {
            let c = a.l_component(i);
            a.l_best.push(c);
        }
        a.steps = meta.steps;
        a.sleeps = meta.sleeps;
        a.replay = meta.replay.clone();
        a.updates = meta.updates;
        a.ring_writes = meta.ring_writes;
        Ok(a)
    }
}

impl ArlAgent {
    /// The action of highest Q for `obs` (ε-greedy's greedy half, and `greedy`).
    fn greedy_action(&mut self, obs: &[f32]) -> usize {
        self.s_q_one(obs);
        argmax(&self.w.one.1)
    }
}

impl Agent for ArlAgent {
    fn act(&mut self, obs: &[f32], epsilon: f32, rng: &mut StageRng) -> Result<usize, LearnError> {
        let n_actions = self.n_actions;
        Ok(explore::epsilon_greedy(epsilon, n_actions, rng, || self.greedy_action(obs)))
    }

    fn observe(&mut self, t: &Transition<'_>, rng: &mut StageRng) -> Result<LearnStats, LearnError> {
        check_transition(t, self.obs_len, self.n_actions)?;
        self.s_q_one(t.next_obs);
        let q = &self.w.one.1;
        let boot = q[argmax(q)];
        self.s_q_one(t.obs);
        let q = &self.w.one.1;
        let td = t.reward + self.cfg.gamma * (1.0 - t.terminal as u8 as f32) * boot - q[t.action];
        if !td.is_finite() {
            return Err(LearnError::Diverged { step: self.steps, what: "TD error", value: td });
        }
        let cycle = self.cycle()?;
        if let Some((period, _)) = cycle
            && !self.cfg.buffer_carry
            && self.steps > 0
            && self.steps.is_multiple_of(period)
        {
            self.empty_buffer();
        }
        // A ring of C: appended until full, then the oldest row is overwritten.
        let slot = if self.buf.len() < self.cfg.c { self.buf.len() } else { (self.ring_writes % self.cfg.c as u64) as usize };
        self.buf.put(slot, t);
        self.ring_writes += 1;
        let c = self.l_component(slot);
        if slot == self.td.len() {
            self.td.push(td.abs());
            self.l_best.push(c);
        } else {
            self.td[slot] = td.abs();
            self.l_best[slot] = c;
            if let Some(known) = self.wake_resp_known.get_mut(slot) {
                *known = false;
            }
        }
        self.steps += 1;
        let mut loss = None;
        if self.buf.len() >= self.cfg.batch {
            let store = std::mem::replace(&mut self.buf, Store::new(0, 0));
            self.w.idx.clear();
            for _ in 0..self.cfg.batch {
                self.w.idx.push(rng.random_range(0..store.len()));
            }
            let r = self.step(&store, true, false, rng);
            self.buf = store;
            loss = Some(r?.0);
        }
        let sleep_now = match cycle {
            None => self.buf.len() >= self.cfg.c,
            Some((period, wake)) => (self.steps - 1) % period + 1 == wake,
        };
        if sleep_now {
            self.sleep(rng)?;
        }
        Ok(LearnStats { loss, td_abs: Some(td.abs()), sigma: Some(self.ann.sigma) })
    }

    fn babble(&mut self, store: &Store, rng: &mut StageRng) -> Result<(), LearnError> {
        if store.is_empty() {
            return Ok(());
        }
        if let Some(i) = store.actions.iter().position(|&a| a as usize >= self.n_actions).or((store.obs_len != self.obs_len).then_some(0)) {
            return Err(invalid("babble transition", i, format!("observations of {} values, actions < {}", self.obs_len, self.n_actions)));
        }
        let sigma = self.cfg.sigma_babble.unwrap_or(0.4 * 1.41 * (self.cfg.k as f32).sqrt());
        match self.cfg.babble_ring {
            None => {
                let pool: Vec<usize> = (0..store.len()).collect();
                self.anneal_phase(store, &pool, false, sigma, self.cfg.babble_max_steps, rng)?;
            }
            Some(ring) => self.babble_online(store, ring, sigma, rng)?,
        }
        if self.cfg.l_from_babble {
            self.l = self.s.clone();
        }
        Ok(())
    }

    fn set_task_length(&mut self, task_steps: usize) {
        self.task_steps = Some(task_steps);
    }

    fn shape(&self) -> Option<(usize, usize)> {
        Some((self.obs_len, self.n_actions))
    }

    fn greedy(&mut self, obs: &[f32]) -> Result<usize, LearnError> {
        Ok(self.greedy_action(obs))
    }

    fn save(&self, dir: &Path) -> Result<(), LearnError> {
        self.top_pending.store(true, Ordering::Relaxed);
        let meta = Meta {
            kind: "arl".into(),
            params: self.cfg.clone(),
            obs_len: self.obs_len,
            n_actions: self.n_actions,
            steps: self.steps,
            sleeps: self.sleeps,
            updates: self.updates,
            ring_writes: self.ring_writes,
            replay: self.replay.clone(),
        };
        checkpoint::write_meta(dir, &meta)?;
        let mut w = TensorSet::default();
        let (k, d, na) = (self.cfg.k, self.obs_len, self.n_actions);
        w.layout(serde_json::json!({
            "K": k, "D": d, "actions": na,
            "tensors": {
                "S.*, L.*": "the sleep-phase (S) and wake-phase (L) learner, each a GMM and its readout",
                "logits": "[K] mixture weights' logits",
                "mu": "[K, D] component means, D the flattened observation (row, column, channel)",
                "prec": "[K, D] square roots of the diagonal precisions (1/σ per dimension)",
                "W": "[K, actions] the readout's weights from the K responsibilities to the Q-values",
                "b": "[actions] the readout's biases",
                "annealer": "[σ, learning rate, loop sum, loop count] of the σ annealer",
                "annealer_level": "the annealer's loss record of the current σ level",
            },
        }));
        for (name, l) in [("S", &self.s), ("L", &self.l)] {
            w.f32(&format!("{name}.logits"), &[k], &l.generator.logits);
            w.f32(&format!("{name}.mu"), &[k, d], &l.generator.mu);
            w.f32(&format!("{name}.prec"), &[k, d], &l.generator.prec);
            w.f32(&format!("{name}.W"), &[k, na], &l.solver.w);
            w.f32(&format!("{name}.b"), &[na], &l.solver.b);
        }
        w.f64("annealer", &[self.ann.sigma as f64, self.ann.lr as f64, self.ann.loop_sum, self.ann.loop_n as f64]);
        w.f64("annealer_level", &self.ann.level);
        w.write(&dir.join("weights.safetensors"), false)?;
        let len = self.buf.len();
        let mut b = TensorSet::default();
        self.buf.write_tensors(&mut b, StoreNames::CHECKPOINT);
        b.f32("td", &[len], &self.td);
        b.u8("top_obs", &[self.top_obs.len() / d.max(1), d], &self.top_obs);
        b.write(&dir.join("buffer.safetensors.zst"), true)
    }

    fn memory_bytes(&self) -> usize {
        let (k, d, na) = (self.cfg.k, self.obs_len, self.n_actions);
        // Per learner: logits, μ, σ, derived σ², μσ², constants; W, b.
        let learner = 4 * (k + 4 * k * d + k + k * na + na);
        let rows = 2 * self.cfg.batch + self.cfg.generated();
        let scratch = 4 * (2 * rows * d + 4 * rows * k + k * k + 4 * k * d);
        // The wake phase's responsibilities of o_t and o_{t+1} per buffered row, and the last
        // two observations scored one at a time with theirs.
        let wake_resp = self.cfg.c * (4 * 2 * k + 1) + 2 * 4 * (d + k);
        2 * learner + self.buf.memory_bytes() + 8 * self.cfg.c + 64 * d + scratch + wake_resp
    }

    fn centroids(&self) -> Option<Vec<Vec<f32>>> {
        Some(self.s.generator.centroids())
    }

    fn top_td_observations(&self) -> Option<Vec<Vec<f32>>> {
        let d = self.obs_len;
        Some(self.top_obs.chunks_exact(d).map(|r| r.iter().map(|&b| decode(b)).collect()).collect())
    }
}
