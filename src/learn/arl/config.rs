//! The parameters of ARL (kind `arl`), named as in the paper, each documented where it is
//! declared (`arlpipe list` prints these comments), with their defaults and checks.

use crate::learn::{LearnError, explore, invalid};

/// Parameters of ARL (kind `arl`); defaults and their sources in docs/learners.md.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArlConfig {
    /// Number of GMM components K (a perfect square; paper: 324 = 18×18).
    #[serde(rename = "K")]
    pub k: usize,
    /// Initial adaptation radius σ0 at each sleep phase (paper: 1).
    pub sigma0: f32,
    /// Wake-phase length C in env steps, also the buffer size (paper: 2500).
    #[serde(rename = "C")]
    pub c: usize,
    /// Fraction χ of highest-|TD| transitions trained on in a sleep, in (0, 1] (paper: 0.1).
    pub chi: f32,
    /// Generated samples per real sample (paper: 2).
    pub gen_ratio: f32,
    /// Real samples per minibatch (paper: 64).
    pub batch: usize,
    /// Generator SGD rate ε (authors: 0.011).
    pub gen_lr: f32,
    /// Solver SGD rate (authors: 0.1).
    pub solver_lr: f32,
    /// Discount factor γ (paper: 0.8; the authors' code used 0.1).
    pub gamma: f32,
    /// Random-policy steps before the first task (paper: 10000).
    pub babble_steps: usize,
    /// σ at the start of babbling; null = 0.4·1.41·√K (authors).
    pub sigma_babble: Option<f32>,
    /// Most SGD steps of the babbling initialisation.
    pub babble_max_steps: usize,
    /// Babbling as the authors ran it: one SGD step (generator and solver) per babbled
    /// transition, on a minibatch from a ring of the last this many (the authors' 2500,
    /// XLearner.py:81-104), σ annealed along. null: the babbled transitions are one pool,
    /// trained on until σ reaches its floor or `babble_max_steps` (this project's reading).
    pub babble_ring: Option<usize>,
    /// L starts as the babbled model (this project's fix of the authors' slip). false: L
    /// stays the untrained initial model until the first sleep (the authors' runs).
    pub l_from_babble: bool,
    /// Sleeps per task (paper Table 3, "nr of sleep phases": 1 is its default block, and its
    /// text calls 1 the best; the authors' `cycles_per_task` 2 is wake, sleep, wake,
    /// XLearner.py:91-100). Each task of T steps is cut into this many cycles of T / n steps;
    /// a sleep follows the first min(C, T / n) steps of each cycle, none ends a task. The
    /// cycles are a fixed clock of the global step count, known before the run: ARL is still
    /// told no task onset. null: a sleep whenever the buffer holds C transitions (this
    /// project's earlier schedule: two per task of 5000 steps at C = 2500, the second right
    /// before P[n][n] is measured).
    pub sleeps_per_task: Option<usize>,
    /// The wake buffer is a ring of C that carries across a cycle's (with one sleep per task:
    /// a task's) boundary, emptied only by a sleep (the authors: XLearner.py:53-55,
    /// ReplayBuffer.py:72-73). false: it is also emptied where a cycle starts.
    pub buffer_carry: bool,
    /// Novelty gate of selective replay: a real sample whose best log-score under L is at
    /// most this gets a uniformly random query component, drawn at each use, instead of L's
    /// best-matching one (the authors clip the log-scores to [1e-6, 11000] before a top-1
    /// categorical draw, GMM_Layer.py:263-282, DCGMM.py:258-267: an input no component
    /// explains replays the frozen GMM non-selectively). null: always the argmax.
    pub query_gate: Option<f32>,
    /// Most SGD steps of one sleep phase (authors: 2500).
    pub sleep_max_steps: usize,
    /// Floor of σ: a sleep ends when σ reaches it (0.01).
    pub sigma_floor: f32,
    /// Factor applied to σ and the generator rate at each stationary point (the authors'
    /// `--qgmm_gamma 0.85`, x-po.bash:171; this project's earlier 0.9).
    pub sigma_factor: f32,
    /// The loop whose mean triggered a cut is the first loop of the next σ level, so a cut
    /// can follow two loops later (the authors, NewReg.py:95-109). false: each level starts
    /// empty and needs three loops.
    pub anneal_carry_loop: bool,
    /// The annealer's loop record survives the σ reset at a sleep (the authors: the
    /// regularizer's state is never reset, GMM_Layer.py:227-238). false: each sleep starts a
    /// fresh record.
    pub anneal_keep_state: bool,
    /// Steps per loop of the stationarity test (authors: 90).
    pub anneal_window: usize,
    /// Stationarity threshold δ (authors: 0.3).
    pub anneal_delta: f32,
    /// Floor of the annealed generator rate (authors: 0.01).
    pub gen_lr_floor: f32,
    /// Means start uniform in ±mu_init (authors: 0.01).
    pub mu_init: f32,
    /// Initial and largest square-root precision σ_kd (authors: √20).
    pub prec_cap: f32,
    /// Gradient scale of the means (authors: 1).
    pub scale_mu: f32,
    /// Gradient scale of the precisions (authors: 0.1).
    pub scale_prec: f32,
    /// Gradient scale of the mixing logits (authors: 0, π stays uniform).
    pub scale_pi: f32,
    /// Clip generated samples to [0, 1] (the authors did not).
    pub clip_samples: bool,
    /// ε at the start of the first wake phase.
    pub eps_first: f32,
    /// ε at the start of later wake phases.
    pub eps_start: f32,
    /// ε at the end of each wake phase.
    pub eps_end: f32,
}

impl Default for ArlConfig {
    fn default() -> ArlConfig {
        ArlConfig {
            k: 324,
            sigma0: 1.0,
            c: 2500,
            chi: 0.1,
            gen_ratio: 2.0,
            batch: 64,
            gen_lr: 0.011,
            solver_lr: 0.1,
            gamma: 0.8,
            babble_steps: 10000,
            sigma_babble: None,
            babble_max_steps: 20000,
            babble_ring: None,
            l_from_babble: true,
            sleeps_per_task: Some(1),
            buffer_carry: true,
            query_gate: Some(1e-6),
            sleep_max_steps: 2500,
            sigma_floor: 0.01,
            sigma_factor: 0.85,
            anneal_carry_loop: true,
            anneal_keep_state: true,
            anneal_window: 90,
            anneal_delta: 0.3,
            gen_lr_floor: 0.01,
            mu_init: 0.01,
            prec_cap: 20f32.sqrt(),
            scale_mu: 1.0,
            scale_prec: 0.1,
            scale_pi: 0.0,
            clip_samples: false,
            eps_first: 1.0,
            eps_start: 0.5,
            eps_end: 0.2,
        }
    }
}

impl ArlConfig {
    /// ε at step `step_in_task` of task `task` (0-based) of `task_steps` steps: the shape of
    /// the baselines' schedule over each of ARL's own wake phases of C steps, computed from
    /// the global step count alone, so ARL never uses where a task starts (see `explore`).
    pub fn epsilon(&self, task: usize, step_in_task: usize, task_steps: usize) -> f32 {
        let step = task * task_steps + step_in_task;
        explore::per_cycle(self.eps_first, self.eps_start, self.eps_end, self.c, step)
    }

    /// Rejects every value outside its valid range, naming it.
    pub fn check(&self) -> Result<(), LearnError> {
        let pos = |name, v: f32| if v > 0.0 && v.is_finite() { Ok(()) } else { Err(invalid(name, v, "finite and > 0")) };
        let nonneg = |name, v: f32| if v >= 0.0 && v.is_finite() { Ok(()) } else { Err(invalid(name, v, "finite and ≥ 0")) };
        let unit = |name, v: f32| if (0.0..=1.0).contains(&v) { Ok(()) } else { Err(invalid(name, v, "in [0, 1]")) };
        let count = |name, v: usize| if v >= 1 { Ok(()) } else { Err(invalid(name, v, "≥ 1")) };
        let side = (self.k as f64).sqrt().round() as usize;
        if self.k < 1 || side * side != self.k {
            return Err(invalid("K", self.k, "a perfect square ≥ 1 (e.g. 324 = 18×18)"));
        }
        pos("sigma0", self.sigma0)?;
        count("C", self.c)?;
        if !(self.chi > 0.0 && self.chi <= 1.0) {
            return Err(invalid("chi", self.chi, "in (0, 1]"));
        }
        nonneg("gen_ratio", self.gen_ratio)?;
        count("batch", self.batch)?;
        pos("gen_lr", self.gen_lr)?;
        pos("solver_lr", self.solver_lr)?;
        unit("gamma", self.gamma)?;
        if let Some(s) = self.sigma_babble {
            pos("sigma_babble", s)?;
        }
        if let Some(r) = self.babble_ring
            && r < self.batch
        {
            return Err(invalid("babble_ring", r, format!("null or ≥ batch ({})", self.batch)));
        }
        if let Some(n) = self.sleeps_per_task {
            count("sleeps_per_task", n)?;
        }
        if let Some(g) = self.query_gate
            && !g.is_finite()
        {
            return Err(invalid("query_gate", g, "null (argmax) or a finite log-score"));
        }
        pos("sigma_floor", self.sigma_floor)?;
        if !(self.sigma_factor > 0.0 && self.sigma_factor < 1.0) {
            return Err(invalid("sigma_factor", self.sigma_factor, "in (0, 1)"));
        }
        count("anneal_window", self.anneal_window)?;
        pos("anneal_delta", self.anneal_delta)?;
        pos("gen_lr_floor", self.gen_lr_floor)?;
        nonneg("mu_init", self.mu_init)?;
        pos("prec_cap", self.prec_cap)?;
        nonneg("scale_mu", self.scale_mu)?;
        nonneg("scale_prec", self.scale_prec)?;
        nonneg("scale_pi", self.scale_pi)?;
        unit("eps_first", self.eps_first)?;
        unit("eps_start", self.eps_start)?;
        unit("eps_end", self.eps_end)?;
        Ok(())
    }

    pub(super) fn generated(&self) -> usize {
        (self.gen_ratio * self.batch as f32).round() as usize
    }
}
