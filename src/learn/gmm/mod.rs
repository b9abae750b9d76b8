//! The SGD-trained Gaussian mixture of Gepperth & Pfülb (2021), as the authors' code has it
//! (cl_replay/architecture/ar/layer/GMM_Layer.py; docs/learners.md): K components on a √K×√K toroidal grid, diagonal precisions,
//! the max-component log-likelihood with Gaussian neighbourhood smoothing of radius σ, and
//! the annealing of σ when the loss has become stationary.
//!
//! Parameters: mixing logits π (K), means μ (K×D) and σ_kd (K×D), the square roots of the
//! diagonal precisions. Log-score of component k:
//! log s_k(x) = log π_k + Σ_d log σ_kd − ½ Σ_d (x_d − μ_kd)² σ_kd².
//! Expanded, it is one product of the row [x | x²] (2D) with the component's row
//! [μσ² | −½σ²] (2D), plus a constant per component: a batch of log-scores is one product
//! over an inner dimension of 2D, and the gradient one more (Γᵀ·[X | X²]). The rows
//! [μσ² | −½σ²] are kept in the panel layout of [`product`](crate::compute::product), 16 components
//! side by side, so the scores' product reads them in place instead of copying 2D×K values
//! at every call.
//!
//! A step is two products and one pass over the K×D parameters: the gradient of each
//! component's row, its SGD update and the derived row and constant are computed together
//! (`update_component`), so the parameters go through the caches once per step rather than
//! once per derived array. Σ_d log σ_kd is taken as the log of f64 products of 64 values
//! (σ ∈ [1e-3, √20] keeps such a product inside f64's range), one log per 64 values.

mod annealer;
mod update;

pub use annealer::Annealer;

use update::{RowUpdate, flush_subnormal, grad_one, update_and_derive};
use crate::compute::gemm;
use crate::compute::{Cols, ColumnsOfC, PANEL, product_around, to_panel};
use crate::compute::{Shared, split_items};
use crate::rng::StageRng;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Below this, eˣ rounds to +0 in f32 (e⁻¹¹⁰ ≈ 1.7·10⁻⁴⁸, far under half the smallest
/// subnormal, 2⁻¹⁵⁰ ≈ 7·10⁻⁴⁶), so a softmax term is set to 0 without calling `exp`: the same
/// bits, and glibc's `expf` takes a slow path for every underflow (it sets errno), 1-2 % of
/// an ARL train stage.
const EXP_UNDERFLOW: f32 = -110.0;

/// Rows per block of a threaded [`Gmm::softmax_rows`].
const SOFTMAX_ROWS: usize = 8;

/// Rows per block of the rows [x | x²] that [`Gmm::log_scores`] writes.
const SCORE_ROWS: usize = 8;

/// A Gaussian mixture with diagonal precisions on a toroidal grid of components.
#[derive(Debug, Clone, PartialEq)]
pub struct Gmm {
    /// Components K (a perfect square).
    pub k: usize,
    /// Side √K of the grid.
    pub side: usize,
    /// Dimension D of the data.
    pub dim: usize,
    /// Mixing logits (K); weights = softmax.
    pub logits: Vec<f32>,
    /// Means (K×D, row-major).
    pub mu: Vec<f32>,
    /// Square roots of the diagonal precisions (K×D).
    pub prec: Vec<f32>,
    /// Largest allowed σ_kd (also its initial value; authors: √20).
    pub prec_cap: f32,
    // Derived from the parameters (not state): per component the row [μσ² | −½σ²] (2D), in
    // panels of 16 components (`product::Cols::Panels`, K rounded up to 16, the padding 0),
    // and the constant log π_k + Σ log σ_kd − ½ Σ μ²σ² (K).
    w2: Vec<f32>,
    cst: Vec<f32>,
}

/// Scratch of one batch for a [`Gmm`] (reused, so steps allocate nothing).
#[derive(Debug, Clone, Default)]
pub struct GmmScratch {
    /// Rows [x | x²] of the last batch (B×2D).
    xx: Vec<f32>,
    /// Log-scores of the last batch (B×K).
    pub scores: Vec<f32>,
    smooth: Vec<f32>,
    /// The smoothing matrix's transpose (the product reads its operand's rows).
    gt: Vec<f32>,
    ds: Vec<f32>,
    /// Γᵀ·[X | X²] (K×2D).
    a12: Vec<f32>,
    colsum: Vec<f32>,
    g: Vec<f32>,
    g_sigma: f32,
}

thread_local! {
    /// 16 components' derived rows on their way to their panel (one scratch per thread of
    /// a split pass, kept so that a step allocates nothing).
    static ROWS: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
}

impl Gmm {
    /// K components of dimension D: π uniform, μ ~ U(−mu_init, mu_init), σ_kd = prec_cap.
    pub fn new(k: usize, dim: usize, mu_init: f32, prec_cap: f32, rng: &mut StageRng) -> Gmm {
        let side = (k as f64).sqrt().round() as usize;
        assert!(side * side == k && k > 0, "Gmm::new: K = {k} is not a perfect square (ArlConfig::check rejects it)");
        let mu = (0..k * dim).map(|_| if mu_init > 0.0 { rng.random_range(-mu_init..mu_init) } else { 0.0 }).collect();
        let mut g = Gmm { k, side, dim, logits: vec![0.0; k], mu, prec: vec![prec_cap; k * dim], prec_cap, w2: vec![], cst: vec![] };
        g.refresh();
        g
    }

    /// log Σ_k exp(logits_k).
    fn log_sum_exp(&self) -> f32 {
        let lmax = self.logits.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
        lmax + self.logits.iter().map(|l| (l - lmax).exp()).sum::<f32>().ln()
    }

    /// Applies `update(j)` to each component j (where it gives one) and recomputes the
    /// derived rows and constants, with `lse` the log-normaliser of the (updated) logits
    /// (`updating`: whether `update` gives any, for the byte count): 16 components at a
    /// time, their rows derived into a scratch of 16 × 2D (one per thread) and then
    /// transposed into their panel. The panels are the blocks of a threaded pass
    /// ([`crate::compute`]): each one's components, panel and constants are its own, so any
    /// split gives the same bits.
    fn update_components<'u>(&mut self, lse: f32, updating: bool, update: impl Fn(usize) -> Option<RowUpdate<'u>> + Sync) {
        let (d, k) = (self.dim, self.k);
        // Per parameter: μ, σ (and a1, a2) read, μ and σ written when updating; the derived
        // pair written, read again and written into its panel.
        // In: μ, σ (a1, a2), the derived pair and its panel, about 16 bytes a parameter.
        crate::compute::count_bytes(k * d * (if updating { 24 } else { 8 } + 24), 16 * k * d);
        let min_panels = (32 * 1024usize).div_ceil(PANEL * d.max(1));
        let ptrs = (Shared(self.mu.as_mut_ptr()), Shared(self.prec.as_mut_ptr()), Shared(self.w2.as_mut_ptr()), Shared(self.cst.as_mut_ptr()));
        let (logits, update) = (&self.logits, &update);
        split_items(k, PANEL, min_panels, |comps| {
            let (j0, j1) = (comps.start, comps.end);
            let (mu, prec, w2, cst) = ptrs;
            // SAFETY: components j0..j1 and their panels are this run's alone (the runs are
            // disjoint), inside arrays of K × D, K × D, ⌈K / 16⌉ × 16 × 2D and K values.
            let (mu, prec, w2, cst) = unsafe {
                (
                    mu.slice(j0 * d..j1 * d),
                    prec.slice(j0 * d..j1 * d),
                    w2.slice(j0 * 2 * d..j1.div_ceil(PANEL) * PANEL * 2 * d),
                    cst.slice(j0..j1),
                )
            };
            ROWS.with_borrow_mut(|rows| crate::compute::wide(#[inline(always)] || {
                rows.resize(PANEL * 2 * d, 0.0);
                for (p, panel) in w2.chunks_exact_mut(PANEL * 2 * d).enumerate() {
                    for (c, row) in rows.chunks_exact_mut(2 * d).enumerate() {
                        let (local, j) = (p * PANEL + c, j0 + p * PANEL + c);
                        if j >= k {
                            row.fill(0.0);
                            continue;
                        }
                        let (mu, prec) = (&mut mu[local * d..(local + 1) * d], &mut prec[local * d..(local + 1) * d]);
                        let (mp, half_p2) = row.split_at_mut(d);
                        let (logdet, quad) = update_and_derive(mu, prec, mp, half_p2, update(j));
                        cst[local] = (logits[j] - lse) + logdet - 0.5 * quad;
                    }
                    to_panel(rows, 2 * d, panel);
                }
            }));
        });
    }

    /// Recomputes the derived rows and constants after the parameters changed (loading,
    /// edits in tests).
    pub fn refresh(&mut self) {
        self.w2.clear();
        self.w2.resize(self.k.div_ceil(PANEL) * PANEL * 2 * self.dim, 0.0);
        self.cst.resize(self.k, 0.0);
        let lse = self.log_sum_exp();
        self.update_components(lse, false, |_| None);
    }

    /// Log-scores of `b` rows of `x` (B×D) into `s.scores` (B×K); `s` keeps their rows
    /// [x | x²] for a following [`Gmm::loss_from_scores`].
    pub fn log_scores(&self, x: &[f32], b: usize, s: &mut GmmScratch) {
        let (d, k) = (self.dim, self.k);
        assert!(x.len() >= b * d, "log_scores: {b} rows of {d} values missing");
        s.xx.resize(b * 2 * d, 0.0);
        s.scores.resize(b * k, 0.0);
        // The rows [x | x²] in blocks of SCORE_ROWS rows: a row is its own, so any split gives
        // the bits of one thread (on one thread this was 4 % of an ARL train stage, all of it
        // outside the split passes).
        let min_blocks = crate::compute::min_blocks_writing(2 * d * SCORE_ROWS);
        let xx = Shared(s.xx.as_mut_ptr());
        split_items(b, SCORE_ROWS, min_blocks, |rows| {
            // SAFETY: rows `rows` < b of the b rows; no other run of blocks touches them.
            let xx = unsafe { xx.slice(rows.start * 2 * d..rows.end * 2 * d) };
            crate::compute::wide(#[inline(always)] || {
                for (row, xr) in xx.chunks_exact_mut(2 * d).zip(x[rows.start * d..rows.end * d].chunks_exact(d)) {
                    let (lin, sq) = row.split_at_mut(d);
                    lin.copy_from_slice(xr);
                    for (q, v) in sq.iter_mut().zip(xr) {
                        // A generated row repeats L's means where σ is at its cap, and a
                        // decaying mean can sit anywhere down to 1e-38, so x² can be
                        // subnormal: flushed, or every product that reads it takes the CPU's
                        // slow path (as-run LF train stages ran 3× slower). A subnormal term
                        // cannot change a normal sum.
                        *q = flush_subnormal(v * v);
                    }
                }
            });
        });
        // x read, [x | x²] written.
        crate::compute::count_bytes(12 * b * d, 12 * b * d);
        // The scores start from the components' constants, written by the thread that
        // computes their columns, just before their product.
        let start = |own: &mut ColumnsOfC| own.fill_rows(&self.cst);
        product_around(b, 2 * d, k, &s.xx, 2 * d, 1, &self.w2, Cols::Panels, 1.0, &mut s.scores, k, &start, &|_| {});
    }

    /// Log-scores of one observation into `out` (K), with direct dot products (no packing):
    /// 16 components at a time from their panel, each summed in 16 lanes over d (lane d mod
    /// 16) and the lanes then in order, as a row-by-row loop over [μσ² | −½σ²] would. The
    /// panels are the blocks of a threaded pass ([`crate::compute`]): each panel's K scores
    /// are its own, so any split gives the same bits. One row reads all K × 2D panel values
    /// once (3 MB on PO, 9 MB on LF), so it is bound by memory and gains from a second core's
    /// cache bandwidth.
    pub fn log_scores_one(&self, x: &[f32], out: &mut Vec<f32>) {
        let (d, k) = (self.dim, self.k);
        let x = &x[..d];
        crate::compute::count_flops(4 * k * d);
        // A panel is 4 · 16 · d FLOPs.
        let min_panels = crate::compute::min_blocks_costing(4 * PANEL * d.max(1));
        out.clear();
        out.resize(k, 0.0);
        let at = Shared(out.as_mut_ptr());
        split_items(k, PANEL, min_panels, |comps| {
            let (j0, j1) = (comps.start, comps.end);
            // SAFETY: scores j0..j1 are this run's alone (the runs are disjoint), inside K.
            let out = unsafe { at.slice(j0..j1) };
            let w2 = &self.w2[j0 * 2 * d..j1.div_ceil(PANEL) * PANEL * 2 * d];
            crate::compute::wide(#[inline(always)] || {
                for (p, panel) in w2.chunks_exact(PANEL * 2 * d).enumerate() {
                    let (mp, half_p2) = panel.split_at(PANEL * d);
                    // acc[lane of d][component in the panel]: 16 registers of 16 components.
                    let mut acc = [[0.0f32; PANEL]; 16];
                    let full = d / 16 * 16;
                    let one = |acc: &mut [f32; PANEL], i: usize| {
                        let v = x[i];
                        let (m, h): (&[f32; PANEL], &[f32; PANEL]) = (mp[i * PANEL..(i + 1) * PANEL].try_into().unwrap(), half_p2[i * PANEL..(i + 1) * PANEL].try_into().unwrap());
                        for c in 0..PANEL {
                            acc[c] += v * (m[c] + v * h[c]);
                        }
                    };
                    for start in (0..full).step_by(16) {
                        for (l, a) in acc.iter_mut().enumerate() {
                            one(a, start + l);
                        }
                    }
                    for (l, i) in (full..d).enumerate() {
                        one(&mut acc[l], i);
                    }
                    let first = p * PANEL;
                    for (c, (o, cst)) in out.iter_mut().zip(&self.cst[j0..j1]).enumerate().skip(first).take(PANEL) {
                        let lanes: [f32; 16] = std::array::from_fn(|l| acc[l][c - first]);
                        *o = cst + lanes.iter().sum::<f32>();
                    }
                }
            });
        });
    }

    /// Responsibilities: softmax over components of each row of log-scores, in place. A
    /// trained mixture's log-scores lie thousands apart, so most terms underflow: they are
    /// set to the +0 that `exp` would give without calling it ([`EXP_UNDERFLOW`]).
    pub fn softmax_rows(scores: &mut [f32], k: usize) {
        if k == 0 {
            return;
        }
        let rows = scores.len() / k;
        // Blocks of SOFTMAX_ROWS rows: a row's softmax is its own, so the blocks of a
        // threaded pass share nothing and any split gives the bits of one thread. A run must
        // hold about MIN_SPLIT_FLOPS' worth of time: a term costs about 3.6 ns in an ARL
        // train stage (perf, 2026-12-22), some 250 FLOP-times of the yardstick; 128 errs
        // towards fewer, longer runs.
        let min_blocks = crate::compute::min_blocks_costing(128 * k * SOFTMAX_ROWS);
        let at = Shared(scores.as_mut_ptr());
        split_items(rows, SOFTMAX_ROWS, min_blocks, |run| {
            // SAFETY: rows `run` < rows of `scores`; no other run of blocks touches them.
            let block = unsafe { at.slice(run.start * k..run.end * k) };
            Self::softmax_block(block, k);
        });
    }

    /// [`Gmm::softmax_rows`] of the rows of `scores` on this thread.
    fn softmax_block(scores: &mut [f32], k: usize) {
        for row in scores.chunks_exact_mut(k) {
            let m = row.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
            let mut z = 0.0;
            for v in row.iter_mut() {
                let e = *v - m;
                *v = if e < EXP_UNDERFLOW { 0.0 } else { e.exp() };
                z += *v;
            }
            for v in row.iter_mut() {
                *v /= z;
                // Subnormal responsibilities would slow every later product ~100×.
                if *v < super::nn::TINY {
                    *v = 0.0;
                }
            }
        }
    }

    /// The smoothing matrix g_kj = exp(−d²(k,j)/(2σ²)) / Σ_j (toroidal grid distance), K×K.
    pub fn smoothing(&self, sigma: f32, g: &mut Vec<f32>) {
        let (k, side) = (self.k, self.side);
        g.resize(k * k, 0.0);
        for a in 0..k {
            let (ar, ac) = (a / side, a % side);
            let row = &mut g[a * k..(a + 1) * k];
            let mut z = 0.0;
            for (j, v) in row.iter_mut().enumerate() {
                let dr = ar.abs_diff(j / side).min(side - ar.abs_diff(j / side)) as f32;
                let dc = ac.abs_diff(j % side).min(side - ac.abs_diff(j % side)) as f32;
                *v = (-(dr * dr + dc * dc) / (2.0 * sigma * sigma)).exp();
                z += *v;
            }
            for v in row.iter_mut() {
                *v /= z;
                if *v < super::nn::TINY {
                    *v = 0.0;
                }
            }
        }
    }

    /// The smoothed loss −Σ_b w_b max_k Σ_j g_kj log s_j(x_b) of `b` rows with row weights `w`
    /// and, when `grad` is given, its gradient (∂π, ∂μ, ∂σ) written there.
    pub fn loss(&self, x: &[f32], b: usize, w: &[f32], sigma: f32, s: &mut GmmScratch, grad: Option<&mut GmmGrad>) -> f32 {
        self.log_scores(x, b, s);
        let loss = self.loss_and_moments(b, w, sigma, s, grad.is_some());
        if let Some(grad) = grad {
            let (k, d) = (self.k, self.dim);
            let total: f32 = s.colsum.iter().sum();
            let lse = self.log_sum_exp();
            grad.logits.clear();
            grad.logits.extend((0..k).map(|j| s.colsum[j] - (self.logits[j] - lse).exp() * total));
            grad.mu.resize(k * d, 0.0);
            grad.prec.resize(k * d, 0.0);
            for j in 0..k {
                let (a1, a2) = s.a12[j * 2 * d..(j + 1) * 2 * d].split_at(d);
                for i in 0..d {
                    (grad.mu[j * d + i], grad.prec[j * d + i]) = grad_one(self.mu[j * d + i], self.prec[j * d + i], s.colsum[j], a1[i], a2[i]);
                }
            }
        }
        loss
    }

    /// The loss of the first `b` rows whose log-scores (and rows [x | x²]) `s` holds under
    /// the current parameters (the solver's forward pass made them, so they are not computed
    /// twice); with `moments`, also the column sums c_j = Σ_b ds_bj and the product
    /// Γᵀ·[X | X²] (a1, a2) that the gradient is made of, where ds = ∂loss/∂log s.
    fn loss_and_moments(&self, b: usize, w: &[f32], sigma: f32, s: &mut GmmScratch, moments: bool) -> f32 {
        let (d, k) = (self.dim, self.k);
        assert!(s.scores.len() >= b * k && s.xx.len() >= b * 2 * d, "loss_from_scores: scores of {b} rows missing");
        if s.g.len() != k * k || s.g_sigma != sigma {
            self.smoothing(sigma, &mut s.g);
            s.g_sigma = sigma;
            s.gt.resize(k * k, 0.0);
            for (i, row) in s.g.chunks_exact(k).enumerate() {
                for (j, v) in row.iter().enumerate() {
                    s.gt[j * k + i] = *v;
                }
            }
        }
        s.smooth.resize(b * k, 0.0);
        gemm(b, k, k, 1.0, &s.scores[..b * k], false, &s.gt, false, 0.0, &mut s.smooth);
        s.ds.clear();
        s.ds.resize(b * k, 0.0);
        s.colsum.clear();
        s.colsum.resize(k, 0.0);
        let mut loss = 0.0f32;
        for ((row, ds), &wr) in s.smooth.chunks_exact(k).zip(s.ds.chunks_exact_mut(k)).zip(&w[..b]) {
            let best = super::nn::argmax(row);
            loss -= wr * row[best];
            for ((dv, gv), c) in ds.iter_mut().zip(&s.g[best * k..(best + 1) * k]).zip(s.colsum.iter_mut()) {
                *dv = -wr * gv;
                *c += *dv;
            }
        }
        if moments {
            s.a12.resize(k * 2 * d, 0.0);
            gemm(k, b, 2 * d, 1.0, &s.ds, true, &s.xx, false, 0.0, &mut s.a12);
        }
        loss
    }

    /// The loss of [`Gmm::loss`] on log-scores already in `s` (see `loss_and_moments`).
    pub fn loss_from_scores(&self, b: usize, w: &[f32], sigma: f32, s: &mut GmmScratch) -> f32 {
        self.loss_and_moments(b, w, sigma, s, false)
    }

    /// One SGD step on the loss: μ by lr·mu_scale, σ by lr·prec_scale (clipped to
    /// [1e-3, prec_cap]), π by lr·pi_scale. Returns the loss before the step.
    #[allow(clippy::too_many_arguments)]
    pub fn sgd_step(&mut self, x: &[f32], b: usize, w: &[f32], sigma: f32, lr: f32, scales: [f32; 3], s: &mut GmmScratch) -> f32 {
        self.log_scores(x, b, s);
        self.sgd_step_from_scores(b, w, sigma, lr, scales, s)
    }

    /// [`Gmm::sgd_step`] on log-scores already in `s` (see [`Gmm::loss_from_scores`]): the
    /// gradient, update and derived values of each component in one pass over its row.
    pub fn sgd_step_from_scores(&mut self, b: usize, w: &[f32], sigma: f32, lr: f32, scales: [f32; 3], s: &mut GmmScratch) -> f32 {
        let loss = self.loss_and_moments(b, w, sigma, s, true);
        let [pi_s, mu_s, prec_s] = scales;
        let total: f32 = s.colsum.iter().sum();
        let lse = self.log_sum_exp();
        for (l, c) in self.logits.iter_mut().zip(&s.colsum) {
            let g = c - (*l - lse).exp() * total;
            *l -= lr * pi_s * g;
        }
        let lse = self.log_sum_exp();
        let d = self.dim;
        let (a12, colsum) = (std::mem::take(&mut s.a12), std::mem::take(&mut s.colsum));
        let cap = self.prec_cap;
        let update = |j: usize| {
            let (a1, a2) = a12[j * 2 * d..(j + 1) * 2 * d].split_at(d);
            Some(RowUpdate { c: colsum[j], a1, a2, mu_lr: lr * mu_s, prec_lr: lr * prec_s, cap })
        };
        self.update_components(lse, true, update);
        (s.a12, s.colsum) = (a12, colsum);
        loss
    }

    /// Index of the component with the largest log-score in each row of `s.scores`.
    pub fn best_components(&self, b: usize, s: &GmmScratch, out: &mut Vec<usize>) {
        out.clear();
        out.extend((0..b).map(|r| super::nn::argmax(&s.scores[r * self.k..(r + 1) * self.k])));
    }

    /// Moves component `c` on the torus by round(N(0,1)) rows and columns (wrapping).
    pub fn jitter(&self, c: usize, rng: &mut StageRng) -> usize {
        let side = self.side as i64;
        let dr: f32 = StandardNormal.sample(rng);
        let dc: f32 = StandardNormal.sample(rng);
        let r = (c as i64 / side + dr.round() as i64).rem_euclid(side);
        let col = (c as i64 % side + dc.round() as i64).rem_euclid(side);
        (r * side + col) as usize
    }

    /// A sample of component `c` into `out`: μ + ξ·(1/σ)/2 per dimension (no noise where σ is
    /// at its cap), as the authors sample; clipped to [0, 1] when `clip`.
    pub fn sample(&self, c: usize, clip: bool, rng: &mut StageRng, out: &mut [f32]) {
        let d = self.dim;
        for (i, o) in out.iter_mut().enumerate().take(d) {
            let (m, sg) = (self.mu[c * d + i], self.prec[c * d + i]);
            let mut v = m;
            if sg < self.prec_cap {
                let xi: f32 = StandardNormal.sample(rng);
                v += xi / sg / 2.0;
            }
            *o = if clip { v.clamp(0.0, 1.0) } else { v };
        }
    }

    /// The K centroids μ_k (observation vectors, grid order).
    pub fn centroids(&self) -> Vec<Vec<f32>> {
        self.mu.chunks_exact(self.dim).map(|c| c.to_vec()).collect()
    }

    /// Floating-point operations of one step of `b` rows: the log-scores and the gradient
    /// (each a product over 2D), the smoothing (K×K).
    pub fn step_flops(&self, b: usize) -> u64 {
        (2 * 2 * 2 * b * self.dim * self.k + 2 * b * self.k * self.k) as u64
    }
}

/// A gradient of a [`Gmm`]'s loss.
#[derive(Debug, Clone, Default)]
pub struct GmmGrad {
    /// ∂/∂logits (K).
    pub logits: Vec<f32>,
    /// ∂/∂μ (K×D).
    pub mu: Vec<f32>,
    /// ∂/∂σ (K×D).
    pub prec: Vec<f32>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use super::update::{LN_BLOCK, PREC_FLOOR, derive_one};
    use crate::rng::rng_from_seed;

    /// Finite differences of the smoothed max-component loss against ∂π, ∂μ and ∂σ.
    #[test]
    fn loss_gradient_matches_finite_differences() {
        let mut rng = rng_from_seed(11);
        let mut g = Gmm::new(4, 3, 0.5, 3.0, &mut rng);
        for p in &mut g.prec {
            *p = rng.random_range(0.8..2.0);
        }
        for l in &mut g.logits {
            *l = rng.random_range(-0.5..0.5);
        }
        g.refresh();
        let b = 5;
        let x: Vec<f32> = (0..b * 3).map(|_| rng.random_range(0.0..1.0)).collect();
        let w: Vec<f32> = (0..b).map(|i| 0.1 + 0.05 * i as f32).collect();
        let sigma = 0.7;
        let mut s = GmmScratch::default();
        let mut grad = GmmGrad::default();
        g.loss(&x, b, &w, sigma, &mut s, Some(&mut grad));
        let h = 1e-3f32;
        let num = |which: usize, i: usize| {
            let f = |delta: f32| {
                let mut gg = g.clone();
                match which {
                    0 => gg.logits[i] += delta,
                    1 => gg.mu[i] += delta,
                    _ => gg.prec[i] += delta,
                }
                gg.refresh();
                gg.loss(&x, b, &w, sigma, &mut GmmScratch::default(), None) as f64
            };
            (f(h) - f(-h)) / (2.0 * h as f64)
        };
        let check = |name: &str, analytic: &[f32], which: usize| {
            for (i, &a) in analytic.iter().enumerate() {
                let n = num(which, i);
                let err = (n - a as f64).abs() / (1e-2 + n.abs().max(a.abs() as f64));
                assert!(err < 3e-2, "{name}[{i}]: numeric {n}, analytic {a}");
            }
        };
        check("logits", &grad.logits, 0);
        check("mu", &grad.mu, 1);
        check("prec", &grad.prec, 2);
    }

    /// The fused step (gradient, update and derived values per component) moves every
    /// parameter by −lr·scale·∂ of the unfused gradient, and leaves the derived values equal
    /// to a fresh `refresh`.
    #[test]
    fn a_step_moves_each_parameter_along_its_gradient_and_keeps_the_derived_values_fresh() {
        let mut rng = rng_from_seed(21);
        let mut g = Gmm::new(9, 40, 0.3, 3.0, &mut rng);
        for p in &mut g.prec {
            *p = rng.random_range(0.8..2.5);
        }
        for l in &mut g.logits {
            *l = rng.random_range(-0.5..0.5);
        }
        g.refresh();
        let b = 7;
        let x: Vec<f32> = (0..b * 40).map(|_| rng.random_range(0.0..1.0)).collect();
        let w = vec![1.0 / b as f32; b];
        let mut grad = GmmGrad::default();
        let before = g.clone();
        let loss = before.loss(&x, b, &w, 0.8, &mut GmmScratch::default(), Some(&mut grad));
        let (lr, scales) = (0.05, [0.5, 1.0, 0.1]);
        let stepped = g.sgd_step(&x, b, &w, 0.8, lr, scales, &mut GmmScratch::default());
        assert_eq!(loss.to_bits(), stepped.to_bits(), "the step returns the loss before it");
        let close = |a: f32, e: f32| (a - e).abs() <= 1e-5 * (1.0 + e.abs());
        for i in 0..g.k {
            assert!(close(g.logits[i], before.logits[i] - lr * scales[0] * grad.logits[i]), "logits[{i}]");
        }
        for i in 0..g.mu.len() {
            assert!(close(g.mu[i], before.mu[i] - lr * scales[1] * grad.mu[i]), "mu[{i}]");
            let want = (before.prec[i] - lr * scales[2] * grad.prec[i]).clamp(PREC_FLOOR, g.prec_cap);
            assert!(close(g.prec[i], want), "prec[{i}]");
        }
        let mut fresh = g.clone();
        fresh.refresh();
        assert_eq!(fresh, g, "derived rows and constants after the step equal a refresh");
    }

    /// On a dimension whose data is always 0, a mean decays towards 0 and lands on exactly 0,
    /// never on a subnormal value (nor does its derived μσ²).
    #[test]
    fn a_mean_on_an_always_zero_dimension_decays_to_zero_not_to_a_subnormal() {
        let mut rng = rng_from_seed(23);
        let mut g = Gmm::new(4, 16, 0.3, 3.0, &mut rng);
        let b = 8;
        // Dimension 0 is always 0; the others carry data.
        let x: Vec<f32> = (0..b * 16).map(|i| if i % 16 == 0 { 0.0 } else { rng.random_range(0.2..1.0) }).collect();
        let w = vec![1.0 / b as f32; b];
        let mut s = GmmScratch::default();
        let mut reached_zero = false;
        for _ in 0..20_000 {
            g.sgd_step(&x, b, &w, 0.5, 0.02, [0.0, 1.0, 0.0], &mut s);
            for v in g.mu.iter().chain(&g.w2) {
                assert!(!v.is_subnormal(), "a subnormal parameter or derived value: {v:e}");
            }
            reached_zero |= (0..g.k).any(|j| g.mu[j * 16] == 0.0);
        }
        assert!(reached_zero, "the mean of the all-zero dimension never decayed to 0 (the test must reach the underflow)");
    }

    /// A row holding values whose squares would be subnormal (a generated row repeating a
    /// decayed mean) is scored from [x | x²] without a subnormal, and to the same bits as the
    /// row with those values set to 0.
    #[test]
    fn rows_with_tiny_values_are_scored_without_subnormal_squares() {
        let (g, mut rng) = with_random_precisions(16, 37, 24);
        let mut x: Vec<f32> = (0..2 * 37).map(|_| rng.random_range(0.0..1.0)).collect();
        let mut zeroed = x.clone();
        for i in (0..2 * 37).step_by(3) {
            x[i] = if i % 2 == 0 { 3e-21 } else { -5e-22 };
            zeroed[i] = 0.0;
        }
        let (mut s, mut z) = (GmmScratch::default(), GmmScratch::default());
        g.log_scores(&x, 2, &mut s);
        g.log_scores(&zeroed, 2, &mut z);
        assert!(s.xx.iter().all(|v| !v.is_subnormal()), "[x | x²] holds a subnormal square");
        assert_eq!(bits(&s.scores[..2 * 16]), bits(&z.scores[..2 * 16]), "tiny values change no score");
    }

    /// The log of products equals the sum of logs over σ's whole range, at every length
    /// around the lanes and blocks.
    #[test]
    fn the_log_determinant_of_products_matches_the_sum_of_logs() {
        let mut rng = rng_from_seed(22);
        for n in [1, 15, 16, 17, 1023, 1024, 1025, 3600] {
            let mut prec: Vec<f32> = (0..n).map(|_| rng.random_range(PREC_FLOOR..20f32.sqrt())).collect();
            let mut mu: Vec<f32> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let want: f64 = prec.iter().map(|x| (*x as f64).ln()).sum();
            let want_quad: f64 = mu.iter().zip(&prec).map(|(m, s)| (*m as f64 * *s as f64).powi(2)).sum();
            let (mut mp, mut hp) = (vec![0.0; n], vec![0.0; n]);
            let (logdet, quad) = update_and_derive(&mut mu, &mut prec, &mut mp, &mut hp, None);
            assert!((logdet as f64 - want).abs() <= 1e-5 * (1.0 + want.abs()), "n = {n}");
            assert!((quad as f64 - want_quad).abs() <= 1e-4 * (1.0 + want_quad), "n = {n}");
        }
        // A whole block at either end of σ's range stays finite.
        for v in [PREC_FLOOR, 20f32.sqrt()] {
            let n = LN_BLOCK;
            let (mut mu, mut prec, mut mp, mut hp) = (vec![0.5; n], vec![v; n], vec![0.0; n], vec![0.0; n]);
            let (logdet, _) = update_and_derive(&mut mu, &mut prec, &mut mp, &mut hp, None);
            let want = n as f64 * (v as f64).ln();
            assert!((logdet as f64 - want).abs() <= 1e-5 * want.abs(), "σ = {v}: {logdet} vs {want}");
        }
    }

    /// A mixture of K components of dimension D with σ_kd uniform in [0.8, 2.5), and the
    /// random stream that drew them.
    fn with_random_precisions(k: usize, d: usize, seed: u64) -> (Gmm, StageRng) {
        let mut rng = rng_from_seed(seed);
        let mut g = Gmm::new(k, d, 0.5, 3.0, &mut rng);
        for p in &mut g.prec {
            *p = rng.random_range(0.8..2.5);
        }
        g.refresh();
        (g, rng)
    }

    /// The panels hold each component's [μσ² | −½σ²] in the layout the product reads.
    #[test]
    fn the_panels_hold_each_components_derived_row() {
        let d = 37;
        let (g, _) = with_random_precisions(25, d, 24);
        assert_eq!(g.w2.len(), 2 * PANEL * 2 * d, "25 components take two panels");
        for j in 0..32 {
            for e in 0..2 * d {
                let want = match (j < 25, e < d) {
                    (false, _) => 0.0,
                    (true, true) => derive_one(g.mu[j * d + e], g.prec[j * d + e]).0,
                    (true, false) => derive_one(g.mu[j * d + e - d], g.prec[j * d + e - d]).1,
                };
                assert_eq!(g.w2[(j / PANEL) * PANEL * 2 * d + e * PANEL + j % PANEL], want, "component {j}, column {e}");
            }
        }
    }

    /// The one-row scores equal the batched ones.
    #[test]
    fn one_row_scores_equal_the_batched_product() {
        let (g, mut rng) = with_random_precisions(16, 37, 23);
        let x: Vec<f32> = (0..3 * 37).map(|_| rng.random_range(0.0..1.0)).collect();
        let mut s = GmmScratch::default();
        g.log_scores(&x, 3, &mut s);
        let mut one = Vec::new();
        for r in 0..3 {
            g.log_scores_one(&x[r * 37..(r + 1) * 37], &mut one);
            for (a, e) in one.iter().zip(&s.scores[r * 16..(r + 1) * 16]) {
                assert!((a - e).abs() <= 1e-4 * (1.0 + e.abs()), "row {r}: {a} vs {e}");
            }
        }
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|f| f.to_bits()).collect()
    }

    /// One-row scores wide enough to split (452 panels of 37 dimensions, K = 85²) give the
    /// same bits on 2 to 4 threads as on the stage's thread alone, K not a multiple of 16.
    #[test]
    fn one_row_scores_give_the_bits_of_one_thread() {
        let (g, mut rng) = with_random_precisions(85 * 85, 37, 31);
        let x: Vec<f32> = (0..37).map(|_| rng.random_range(0.0..1.0)).collect();
        let mut alone = Vec::new();
        g.log_scores_one(&x, &mut alone);
        assert_eq!(alone.len(), 85 * 85);
        crate::compute::same_bits_on_2_to_4_threads("one-row scores", &bits(&alone), || {
            let mut out = vec![f32::NAN; 3];
            g.log_scores_one(&x, &mut out);
            bits(&out)
        });
    }

    /// Batched log-scores of enough rows to split their rows [x | x²] and their product
    /// (1003 rows, not a multiple of the block, of 37 values; K = 49) give the same bits,
    /// scores and rows, on 2 to 4 threads as on the stage's thread alone.
    #[test]
    fn batched_scores_give_the_bits_of_one_thread() {
        let (g, mut rng) = with_random_precisions(49, 37, 33);
        let b = 1003;
        // Some values tiny enough that their squares are subnormal (flushed).
        let x: Vec<f32> = (0..b * 37).map(|i| if i % 7 == 0 { 1e-30 } else { rng.random_range(0.0..1.0) }).collect();
        // The scores, then the rows [x | x²].
        let pass = || {
            let mut s = GmmScratch::default();
            g.log_scores(&x, b, &mut s);
            [bits(&s.scores[..b * 49]), bits(&s.xx[..b * 74])].concat()
        };
        let alone = pass();
        crate::compute::same_bits_on_2_to_4_threads("batched scores", &alone, pass);
    }

    /// Softmax rows wide and many enough to split (203 rows of K = 324, not a multiple of
    /// the block) give the same bits on 2 to 4 threads as on the stage's thread alone.
    #[test]
    fn softmax_rows_give_the_bits_of_one_thread() {
        let (k, rows) = (324, 203);
        let mut rng = rng_from_seed(43);
        let scores: Vec<f32> = (0..rows * k).map(|i| if i % 3 == 0 { rng.random_range(-400.0..-50.0) } else { rng.random_range(-8.0..8.0) }).collect();
        let mut alone = scores.clone();
        Gmm::softmax_rows(&mut alone, k);
        crate::compute::same_bits_on_2_to_4_threads("softmax rows", &bits(&alone), || {
            let mut out = scores.clone();
            Gmm::softmax_rows(&mut out, k);
            bits(&out)
        });
    }

    /// Softmax terms below the underflow bound are the +0 that `exp` gives, so rows with
    /// log-scores far apart (and some whose terms are subnormal) keep every bit.
    #[test]
    fn softmax_rows_give_the_bits_of_exp_everywhere() {
        let mut rng = rng_from_seed(41);
        let k = 50;
        let rows: Vec<f32> = (0..40 * k)
            .map(|i| match i % 5 {
                // far below the row's largest (≤ 5): under the bound, as most terms are
                0 => rng.random_range(-3000.0..-200.0),
                // around the bound and where eˣ is subnormal (−103.3 < x < −87.3)
                1 => rng.random_range(-125.0..-75.0),
                _ => rng.random_range(-5.0..5.0),
            })
            .collect();
        let mut got = rows.clone();
        Gmm::softmax_rows(&mut got, k);
        let mut want = rows.clone();
        for row in want.chunks_exact_mut(k) {
            let m = row.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
            let mut z = 0.0;
            for v in row.iter_mut() {
                *v = (*v - m).exp();
                z += *v;
            }
            for v in row.iter_mut() {
                *v /= z;
                if *v < crate::learn::nn::TINY {
                    *v = 0.0;
                }
            }
        }
        assert_eq!(bits(&got), bits(&want));
        assert!((-200.0f32).exp() == 0.0 && EXP_UNDERFLOW.exp() == 0.0 && (-103.0f32).exp() > 0.0);
    }

    #[test]
    fn smoothing_rows_sum_to_one_and_wrap_on_the_torus() {
        let mut rng = rng_from_seed(1);
        let g = Gmm::new(9, 2, 0.01, 4.0, &mut rng);
        let mut m = Vec::new();
        g.smoothing(1.0, &mut m);
        for row in m.chunks(9) {
            assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-5);
        }
        // Component 0 (row 0, col 0) neighbours component 2 (col 2) through the wrap.
        assert!((m[2] - m[1]).abs() < 1e-6);
        g.smoothing(0.01, &mut m);
        assert!((m[0] - 1.0).abs() < 1e-6, "a tiny radius leaves each component alone");
    }

    #[test]
    fn annealer_shrinks_sigma_on_a_flat_loss_and_stops_at_the_floor() {
        let mut a = Annealer { sigma: 1.0, lr: 0.011, sigma_floor: 0.5, lr_floor: 0.01, factor: 0.9, window: 2,
            delta: 0.3, carry_loop: false, keep_state: false, loop_sum: 0.0, loop_n: 0, level: vec![] };
        a.start(1.0, 0.011);
        let mut shrinks = 0;
        for _ in 0..200 {
            shrinks += a.record(1.0) as usize;
        }
        assert!(a.done());
        assert_eq!(shrinks, 7, "1.0·0.9^7 < 0.5 ≤ 0.9^6");
        // A steadily falling loss is not stationary.
        a.start(1.0, 0.011);
        for i in 0..40 {
            assert!(!a.record(100.0 - i as f32));
        }
    }

    /// The steps (1-based) at which σ was cut in `steps` steps of a flat loss.
    fn cuts(a: &mut Annealer, steps: usize) -> Vec<usize> {
        (1..=steps).filter(|_| a.record(1.0)).collect()
    }

    #[test]
    fn annealer_as_the_authors_cuts_two_loops_after_a_cut_and_keeps_its_record_across_starts() {
        let fresh = |carry_loop, keep_state| Annealer { sigma: 1.0, lr: 0.011, sigma_floor: 0.01, lr_floor: 0.01, factor: 0.85,
            window: 2, delta: 0.3, carry_loop, keep_state, loop_sum: 0.0, loop_n: 0, level: vec![] };
        // Loops of 2 steps: the first level needs three loops either way; after a cut the
        // authors' next level starts from the loop that cut, so two more loops suffice.
        assert_eq!(cuts(&mut fresh(true, true), 14), vec![6, 10, 14]);
        assert_eq!(cuts(&mut fresh(false, true), 18), vec![6, 12, 18]);
        // A restart at a sleep keeps the record (σ is reset all the same) or clears it.
        for keep in [true, false] {
            let mut a = fresh(true, keep);
            cuts(&mut a, 7);
            a.start(1.0, 0.011);
            assert_eq!(a.sigma, 1.0);
            assert_eq!((a.loop_n, a.level.len()), if keep { (1, 1) } else { (0, 0) }, "keep_state {keep}");
            assert_eq!(cuts(&mut a, 6), if keep { vec![3] } else { vec![6] }, "keep_state {keep}");
        }
    }
}
