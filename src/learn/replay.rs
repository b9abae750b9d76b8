//! Experience replay: a store of M transitions with u8 observations, uniform replay with FIFO
//! or reservoir insertion (ER), and proportional prioritized replay on a sum tree (PER).
//!
//! Observations are quantised images (multiples of 1/255 in [0, 1]), so one byte per value
//! stores them losslessly: a 50,000-transition LF buffer (two 3600-value observations each)
//! takes 360 MB as f32 and 90 MB as u8.

use super::checkpoint::{Loaded, TensorSet};
use crate::compute::{Shared, split_items};
use super::{LearnError, Transition};
use crate::rng::StageRng;
use std::path::Path;
use rand::Rng;

/// Encodes an observation value in [0, 1] (a multiple of 1/255) as a byte.
pub fn encode(v: f32) -> u8 {
    (v * 255.0).round().clamp(0.0, 255.0) as u8
}

/// Decodes a byte back to the observation value k/255.
pub fn decode(b: u8) -> f32 {
    b as f32 / 255.0
}

/// How a full uniform buffer makes room.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Insertion {
    /// Overwrite the oldest transition (a ring buffer).
    Fifo,
    /// Vitter's algorithm R: the n-th transition replaces a random slot with probability M/n,
    /// so the buffer is a uniform sample of everything seen (it keeps old tasks longer).
    Reservoir,
}

/// Rows per block of a threaded [`Store::gather`].
const GATHER_ROWS: usize = 8;

/// A minibatch gathered from a buffer, reused between steps (no per-step allocation).
#[derive(Debug, Clone, Default)]
pub struct Batch {
    /// 2·B rows of observations: rows 0..B are o_t, rows B..2B are o_{t+1}.
    pub states: Vec<f32>,
    /// Actions a_t.
    pub actions: Vec<usize>,
    /// Rewards r_t.
    pub rewards: Vec<f32>,
    /// 1.0 where o_{t+1} is terminal.
    pub terminal: Vec<f32>,
    /// Importance-sampling weights (all 1 for uniform replay).
    pub weights: Vec<f32>,
    /// Slots of the sampled transitions (for priority updates).
    pub indices: Vec<usize>,
}

/// The columns of M transitions; observations as u8.
#[derive(Debug, Clone, PartialEq)]
pub struct Store {
    /// Values per observation.
    pub obs_len: usize,
    /// Capacity M.
    pub capacity: usize,
    /// o_t of each slot (capacity × obs_len, only the first `len` rows are filled).
    pub obs: Vec<u8>,
    /// o_{t+1} of each slot.
    pub next_obs: Vec<u8>,
    /// a_t of each slot.
    pub actions: Vec<u32>,
    /// r_t of each slot.
    pub rewards: Vec<f32>,
    /// 1 where o_{t+1} is terminal.
    pub terminal: Vec<u8>,
}

impl Store {
    /// An empty store of `capacity` transitions of observations of `obs_len` values.
    pub fn new(capacity: usize, obs_len: usize) -> Store {
        Store {
            obs_len,
            capacity,
            obs: Vec::new(),
            next_obs: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            terminal: Vec::new(),
        }
    }

    /// Transitions stored.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// True when nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Removes every transition (the memory stays reserved).
    pub fn clear(&mut self) {
        self.obs.clear();
        self.next_obs.clear();
        self.actions.clear();
        self.rewards.clear();
        self.terminal.clear();
    }

    /// Writes `t` into slot `slot` (≤ len; slot == len appends).
    pub fn put(&mut self, slot: usize, t: &Transition<'_>) {
        let n = self.obs_len;
        if slot == self.len() {
            self.obs.extend(t.obs.iter().map(|&v| encode(v)));
            self.next_obs.extend(t.next_obs.iter().map(|&v| encode(v)));
            self.actions.push(t.action as u32);
            self.rewards.push(t.reward);
            self.terminal.push(t.terminal as u8);
        } else {
            for (d, &v) in self.obs[slot * n..(slot + 1) * n].iter_mut().zip(t.obs) {
                *d = encode(v);
            }
            for (d, &v) in self.next_obs[slot * n..(slot + 1) * n].iter_mut().zip(t.next_obs) {
                *d = encode(v);
            }
            self.actions[slot] = t.action as u32;
            self.rewards[slot] = t.reward;
            self.terminal[slot] = t.terminal as u8;
        }
    }

    /// Decodes observation row `slot` (o_t, or o_{t+1} when `next`) into `out`.
    #[inline(always)]
    pub fn decode_obs(&self, slot: usize, next: bool, out: &mut [f32]) {
        let n = self.obs_len;
        let src = if next { &self.next_obs } else { &self.obs };
        for (d, &b) in out.iter_mut().zip(&src[slot * n..(slot + 1) * n]) {
            *d = decode(b);
        }
    }

    /// Fills `batch` with the transitions of `batch.indices` (weights untouched).
    pub fn gather(&self, batch: &mut Batch) {
        let (b, n) = (batch.indices.len(), self.obs_len);
        batch.states.resize(2 * b * n, 0.0);
        batch.actions.clear();
        batch.rewards.clear();
        batch.terminal.clear();
        // Per row, two observations of n bytes read and n f32 written (the roofline's bytes).
        // The rows are anywhere in the stored observations.
        crate::compute::count_bytes(b * 2 * 5 * n, self.obs.len() + self.next_obs.len() + 8 * b * n);
        // The rows' observations in blocks of GATHER_ROWS rows, decoded in wide registers
        // (a row is its own, so any split gives the bits of one thread; on one thread this
        // was 3 % of a DQN train stage, on its critical path).
        let min_blocks = crate::compute::min_blocks_writing(2 * n.max(1) * GATHER_ROWS);
        let states = Shared(batch.states.as_mut_ptr());
        let indices = &batch.indices;
        split_items(b, GATHER_ROWS, min_blocks, |rows| {
            let (r0, r1) = (rows.start, rows.end);
            // SAFETY: rows r0..r1 < b of the two halves of `states` (2·b rows of n); no other
            // run of blocks touches them.
            let (cur, next) = unsafe {
                (
                    states.slice(r0 * n..r1 * n),
                    states.slice((b + r0) * n..(b + r1) * n),
                )
            };
            crate::compute::wide(#[inline(always)] || {
                for (r, &slot) in indices[r0..r1].iter().enumerate() {
                    self.decode_obs(slot, false, &mut cur[r * n..(r + 1) * n]);
                    self.decode_obs(slot, true, &mut next[r * n..(r + 1) * n]);
                }
            });
        });
        for &slot in &batch.indices {
            batch.actions.push(self.actions[slot] as usize);
            batch.rewards.push(self.rewards[slot]);
            batch.terminal.push(self.terminal[slot] as f32);
        }
    }

    /// Bytes held by the columns at full capacity.
    pub fn memory_bytes(&self) -> usize {
        self.capacity * (2 * self.obs_len + 4 + 4 + 1)
    }

    /// A store holding exactly `data` (observations must be multiples of 1/255 in [0, 1] to
    /// be stored losslessly; every benchmark's are).
    pub fn from_transitions(data: &[Transition<'_>]) -> Store {
        let mut s = Store::new(data.len(), data.first().map_or(0, |t| t.obs.len()));
        for t in data {
            s.push(t);
        }
        s
    }

    /// Appends `t` (the store must not be full).
    pub fn push(&mut self, t: &Transition<'_>) {
        self.put(self.len(), t);
    }

    /// Adds the store's columns to `set` under `names`: `obs` and `next_obs` u8 [N, L], the
    /// action u32 [N], the reward f32 [N] and `terminal` u8 [N].
    pub fn write_tensors(&self, set: &mut TensorSet, names: StoreNames) {
        let len = self.len();
        set.u8("obs", &[len, self.obs_len], &self.obs);
        set.u8("next_obs", &[len, self.obs_len], &self.next_obs);
        set.u32(names.action, &self.actions);
        set.f32(names.reward, &[len], &self.rewards);
        set.u8("terminal", &[len], &self.terminal);
    }

    /// Reads the columns [`Store::write_tensors`] wrote into a store of `capacity` (`None`:
    /// exactly as many as were written) for observations of `obs_len` values (`None`: as
    /// the file says); inconsistent lengths are an error.
    pub fn read_tensors(file: &Loaded, names: StoreNames, capacity: Option<usize>, obs_len: Option<usize>) -> Result<Store, LearnError> {
        let obs = file.u8("obs")?;
        let actions = file.u32(names.action)?;
        let len = actions.len();
        let obs_len = obs_len.unwrap_or(obs.len().checked_div(len).unwrap_or(0));
        let store = Store {
            obs_len,
            capacity: capacity.unwrap_or(len),
            obs,
            next_obs: file.u8("next_obs")?,
            actions,
            rewards: file.f32(names.reward)?,
            terminal: file.u8("terminal")?,
        };
        if store.obs.len() != len * obs_len
            || store.next_obs.len() != len * obs_len
            || store.rewards.len() != len
            || store.terminal.len() != len
            || len > store.capacity
        {
            return Err(file.invalid("transition columns have inconsistent lengths"));
        }
        Ok(store)
    }

    /// Writes the store alone to `path`, zstd-compressed (the babbling files).
    pub fn save(&self, path: &Path, names: StoreNames) -> Result<(), LearnError> {
        let mut set = TensorSet::default();
        self.write_tensors(&mut set, names);
        set.write(path, true)
    }

    /// Reads a file [`Store::save`] wrote.
    pub fn load(path: &Path, names: StoreNames) -> Result<Store, LearnError> {
        Store::read_tensors(&Loaded::read(path, true)?, names, None, None)
    }
}

/// The tensor names of a store's action and reward columns in a file. Two file formats use
/// two spellings; each is kept, since renaming a tensor changes every byte of every file of
/// that kind in every cache (and `arlpipe accept` could no longer carry them over).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StoreNames {
    /// The action column.
    pub action: &'static str,
    /// The reward column.
    pub reward: &'static str,
}

impl StoreNames {
    /// Replay buffers inside checkpoints (`buffer.safetensors.zst`): `actions`, `rewards`.
    pub const CHECKPOINT: StoreNames = StoreNames { action: "actions", reward: "rewards" };
    /// The babbling stage's `transitions.safetensors.zst`: `action`, `reward`.
    pub const BABBLE: StoreNames = StoreNames { action: "action", reward: "reward" };
}

/// Uniform experience replay (ER) of at most M transitions.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayBuffer {
    /// The transitions.
    pub store: Store,
    /// How a full buffer makes room.
    pub insertion: Insertion,
    /// Transitions offered so far (reservoir sampling needs it; FIFO uses it for its slot).
    pub seen: u64,
}

impl ReplayBuffer {
    /// An empty buffer of `capacity` transitions.
    pub fn new(capacity: usize, obs_len: usize, insertion: Insertion) -> ReplayBuffer {
        ReplayBuffer { store: Store::new(capacity, obs_len), insertion, seen: 0 }
    }

    /// Offers one transition; returns the slot it went to (None: the reservoir dropped it).
    pub fn push(&mut self, t: &Transition<'_>, rng: &mut StageRng) -> Option<usize> {
        self.seen += 1;
        let cap = self.store.capacity;
        let slot = if self.store.len() < cap {
            Some(self.store.len())
        } else {
            match self.insertion {
                Insertion::Fifo => Some(((self.seen - 1) % cap as u64) as usize),
                Insertion::Reservoir => {
                    let j = rng.random_range(0..self.seen);
                    (j < cap as u64).then_some(j as usize)
                }
            }
        };
        if let Some(s) = slot {
            self.store.put(s, t);
        }
        slot
    }

    /// Draws `b` slots uniformly with replacement into `batch` and gathers them.
    pub fn sample(&self, b: usize, rng: &mut StageRng, batch: &mut Batch) {
        batch.indices.clear();
        let len = self.store.len();
        batch.indices.extend((0..b).map(|_| rng.random_range(0..len)));
        batch.weights.clear();
        batch.weights.resize(b, 1.0);
        self.store.gather(batch);
    }
}

/// A binary tree of partial sums over the leaf priorities: O(log M) update and draw.
///
/// Every inner node is recomputed as left + right on update, so the tree is a function of
/// its leaves alone (a checkpoint stores the leaves and rebuilds it bit-exactly).
#[derive(Debug, Clone, PartialEq)]
pub struct SumTree {
    leaves: usize,
    nodes: Vec<f64>,
}

impl SumTree {
    /// A tree of `capacity` zero leaves.
    pub fn new(capacity: usize) -> SumTree {
        let leaves = capacity.max(1).next_power_of_two();
        SumTree { leaves, nodes: vec![0.0; 2 * leaves] }
    }

    /// Sets leaf `i` to `p`.
    pub fn set(&mut self, i: usize, p: f64) {
        let mut n = self.leaves + i;
        self.nodes[n] = p;
        while n > 1 {
            n /= 2;
            self.nodes[n] = self.nodes[2 * n] + self.nodes[2 * n + 1];
        }
    }

    /// Leaf `i`.
    pub fn get(&self, i: usize) -> f64 {
        self.nodes[self.leaves + i]
    }

    /// Sum of all leaves.
    pub fn total(&self) -> f64 {
        self.nodes[1]
    }

    /// The leaf where the running sum passes `u` ∈ [0, total).
    pub fn find(&self, mut u: f64) -> usize {
        let mut n = 1;
        while n < self.leaves {
            let left = self.nodes[2 * n];
            if u < left || self.nodes[2 * n + 1] <= 0.0 {
                n *= 2;
            } else {
                u -= left;
                n = 2 * n + 1;
            }
        }
        n - self.leaves
    }
}

/// Proportional prioritized replay (Schaul et al. 2015) with FIFO insertion: P(i) ∝ p_i^α,
/// new transitions at the largest priority so far, importance weights (N·P(i))^−β divided
/// by their maximum in the batch.
#[derive(Debug, Clone, PartialEq)]
pub struct PrioritizedReplay {
    /// The transitions.
    pub store: Store,
    /// The priorities p_i^α.
    pub tree: SumTree,
    /// Exponent α.
    pub alpha: f32,
    /// Added to |δ| so no transition gets priority 0.
    pub eps: f32,
    /// Largest p_i (before the exponent) seen so far.
    pub max_priority: f32,
    /// Transitions pushed so far.
    pub seen: u64,
}

impl PrioritizedReplay {
    /// An empty buffer of `capacity` transitions.
    pub fn new(capacity: usize, obs_len: usize, alpha: f32, eps: f32) -> PrioritizedReplay {
        PrioritizedReplay {
            store: Store::new(capacity, obs_len),
            tree: SumTree::new(capacity),
            alpha,
            eps,
            max_priority: 1.0,
            seen: 0,
        }
    }

    /// Stores `t` (overwriting the oldest when full) at the maximum priority.
    pub fn push(&mut self, t: &Transition<'_>) -> usize {
        let cap = self.store.capacity;
        let slot = if self.store.len() < cap { self.store.len() } else { (self.seen % cap as u64) as usize };
        self.seen += 1;
        self.store.put(slot, t);
        self.tree.set(slot, (self.max_priority as f64).powf(self.alpha as f64));
        slot
    }

    /// Draws `b` slots in proportion to priority and gathers them with their weights.
    pub fn sample(&self, b: usize, beta: f32, rng: &mut StageRng, batch: &mut Batch) {
        let total = self.tree.total();
        let len = self.store.len();
        batch.indices.clear();
        batch.weights.clear();
        for _ in 0..b {
            let u = rng.random::<f64>() * total;
            let i = self.tree.find(u).min(len - 1);
            batch.indices.push(i);
            let p = self.tree.get(i) / total;
            batch.weights.push(((len as f64 * p).powf(-beta as f64)) as f32);
        }
        let max = batch.weights.iter().cloned().fold(0.0f32, f32::max);
        if max > 0.0 && max.is_finite() {
            for w in &mut batch.weights {
                *w /= max;
            }
        }
        self.store.gather(batch);
    }

    /// Sets the priority of `slot` from its new |TD error|.
    pub fn update(&mut self, slot: usize, td_abs: f32) {
        let p = td_abs + self.eps;
        if p.is_finite() {
            self.max_priority = self.max_priority.max(p);
            self.tree.set(slot, (p as f64).powf(self.alpha as f64));
        }
    }

    /// Bytes held at full capacity (store and tree).
    pub fn memory_bytes(&self) -> usize {
        self.store.memory_bytes() + self.tree.nodes.len() * 8
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::rng_from_seed;

    fn tr(o: &[f32], a: usize) -> Transition<'_> {
        Transition { obs: o, action: a, reward: a as f32, next_obs: o, terminal: false }
    }

    /// A minibatch wide enough to split its rows (64 rows of 3000 values, 8 blocks) gathers
    /// the same bits, observations and the rest, on 2 to 4 threads as on one.
    #[test]
    fn gathered_rows_give_the_bits_of_one_thread() {
        let (n, mut rng) = (3000, rng_from_seed(5));
        let rows: Vec<Vec<f32>> = (0..200).map(|_| (0..n).map(|_| decode(rng.random())).collect()).collect();
        let mut store = Store::new(200, n);
        for (a, o) in rows.iter().enumerate() {
            store.push(&Transition { obs: o, action: a % 3, reward: a as f32, next_obs: &rows[(a + 1) % 200], terminal: a % 7 == 0 });
        }
        let indices: Vec<usize> = (0..64).map(|_| rng.random_range(0..200)).collect();
        let pass = || {
            let mut batch = Batch { indices: indices.clone(), ..Batch::default() };
            store.gather(&mut batch);
            let other = batch.rewards.iter().chain(&batch.terminal).map(|v| v.to_bits()).chain(batch.actions.iter().map(|&a| a as u32));
            batch.states.iter().map(|v| v.to_bits()).chain(other).collect::<Vec<u32>>()
        };
        let alone = pass();
        // o_t of the first row and o_{t+1} of the last, where the two halves start and end.
        assert_eq!(alone[..n], rows[indices[0]].iter().map(|v| v.to_bits()).collect::<Vec<_>>()[..]);
        assert_eq!(alone[127 * n..128 * n], rows[(indices[63] + 1) % 200].iter().map(|v| v.to_bits()).collect::<Vec<_>>()[..]);
        crate::compute::same_bits_on_2_to_4_threads("gathered rows", &alone, pass);
    }

    #[test]
    fn u8_storage_is_lossless_for_multiples_of_1_255() {
        for k in 0..=255u8 {
            assert_eq!(encode(decode(k)), k);
            assert_eq!(encode(k as f32 * (1.0 / 255.0)), k);
        }
    }

    #[test]
    fn fifo_overwrites_oldest_and_reservoir_keeps_a_uniform_sample() {
        let mut rng = rng_from_seed(1);
        let o = [0.0f32; 2];
        let mut fifo = ReplayBuffer::new(3, 2, Insertion::Fifo);
        for a in 0..5 {
            fifo.push(&tr(&o, a), &mut rng);
        }
        assert_eq!(fifo.store.actions, vec![3, 4, 2]);
        // Reservoir: after 100 offers into 10 slots, each offer survives with p = 0.1.
        let mut kept_early = 0;
        for _ in 0..400 {
            let mut res = ReplayBuffer::new(10, 2, Insertion::Reservoir);
            for a in 0..100 {
                res.push(&tr(&o, a), &mut rng);
            }
            kept_early += res.store.actions.iter().filter(|&&a| a < 50).count();
        }
        // Half of the 10 kept slots should hold the first 50 offers: 2000 of 4000 expected.
        assert!((1800..2200).contains(&kept_early), "{kept_early}");
    }

    /// PER draws each transition with probability p_i^α / Σ p^α: chi-square over 200k draws.
    #[test]
    fn per_samples_in_proportion_to_priority_chi_square() {
        let mut rng = rng_from_seed(2);
        let o = [0.5f32; 1];
        let mut per = PrioritizedReplay::new(8, 1, 0.6, 0.0);
        for a in 0..8 {
            per.push(&tr(&o, a));
        }
        let td = [0.1f32, 0.5, 1.0, 2.0, 3.0, 0.2, 5.0, 0.05];
        for (i, &d) in td.iter().enumerate() {
            per.update(i, d);
        }
        let probs: Vec<f64> = td.iter().map(|&d| (d as f64).powf(0.6)).collect();
        let z: f64 = probs.iter().sum();
        let mut counts = [0u64; 8];
        let mut batch = Batch::default();
        let draws = 200_000;
        for _ in 0..draws / 50 {
            per.sample(50, 1.0, &mut rng, &mut batch);
            for &i in &batch.indices {
                counts[i] += 1;
            }
        }
        let chi2: f64 = (0..8)
            .map(|i| {
                let e = draws as f64 * probs[i] / z;
                (counts[i] as f64 - e).powi(2) / e
            })
            .sum();
        // 7 degrees of freedom: the 99.9% quantile is 24.3.
        assert!(chi2 < 24.3, "chi-square {chi2}, counts {counts:?}");
        // Weights: the most probable transition has the smallest weight, the max is 1.
        per.sample(64, 1.0, &mut rng, &mut batch);
        let wmax = batch.weights.iter().cloned().fold(0.0, f32::max);
        assert!((wmax - 1.0).abs() < 1e-6);
    }

    #[test]
    fn new_transitions_enter_at_max_priority_and_tree_rebuilds_from_leaves() {
        let o = [0.0f32; 1];
        let mut per = PrioritizedReplay::new(4, 1, 1.0, 0.0);
        per.push(&tr(&o, 0));
        per.update(0, 7.0);
        let slot = per.push(&tr(&o, 1));
        assert_eq!(per.tree.get(slot), 7.0);
        let mut t2 = SumTree::new(4);
        for i in 0..4 {
            t2.set(i, per.tree.get(i));
        }
        assert_eq!(t2, per.tree);
    }
}
