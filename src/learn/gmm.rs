//! The SGD-trained Gaussian mixture of Gepperth & Pfülb (2021), as the authors' code has it
//! (spec-notes appendix): K components on a √K×√K toroidal grid, diagonal precisions,
//! the max-component log-likelihood with Gaussian neighbourhood smoothing of radius σ, and
//! the annealing of σ when the loss has become stationary.
//!
//! Parameters: mixing logits π (K), means μ (K×D) and σ_kd (K×D), the square roots of the
//! diagonal precisions. Log-score of component k:
//! log s_k(x) = log π_k + Σ_d log σ_kd − ½ Σ_d (x_d − μ_kd)² σ_kd².
//! Expanded, the batch of log-scores is two products, X·(μσ²)ᵀ and X²·(σ²)ᵀ, plus a constant
//! per component, and the gradients are two more (Γᵀ·X and Γᵀ·X²), all through `nn::gemm`.

use super::nn::gemm;
use crate::rng::StageRng;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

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
    // Derived from the parameters by `refresh` (not state): σ², μσ², constants.
    p2: Vec<f32>,
    mp: Vec<f32>,
    cst: Vec<f32>,
}

/// Scratch of one batch for a [`Gmm`] (reused, so steps allocate nothing).
#[derive(Debug, Clone, Default)]
pub struct GmmScratch {
    x2: Vec<f32>,
    /// Log-scores of the last batch (B×K).
    pub scores: Vec<f32>,
    smooth: Vec<f32>,
    ds: Vec<f32>,
    a1: Vec<f32>,
    a2: Vec<f32>,
    g: Vec<f32>,
    g_sigma: f32,
}

/// Smallest σ_kd kept after a step (so log σ stays finite).
const PREC_FLOOR: f32 = 1e-3;

impl Gmm {
    /// K components of dimension D: π uniform, μ ~ U(−mu_init, mu_init), σ_kd = prec_cap.
    pub fn new(k: usize, dim: usize, mu_init: f32, prec_cap: f32, rng: &mut StageRng) -> Gmm {
        let side = (k as f64).sqrt().round() as usize;
        assert!(side * side == k && k > 0, "Gmm::new: K = {k} is not a perfect square (ArlConfig::check rejects it)");
        let mu = (0..k * dim).map(|_| if mu_init > 0.0 { rng.random_range(-mu_init..mu_init) } else { 0.0 }).collect();
        let mut g = Gmm { k, side, dim, logits: vec![0.0; k], mu, prec: vec![prec_cap; k * dim], prec_cap, p2: vec![], mp: vec![], cst: vec![] };
        g.refresh();
        g
    }

    /// Recomputes the derived products after the parameters changed (steps, loading).
    pub fn refresh(&mut self) {
        let d = self.dim;
        self.p2 = self.prec.iter().map(|s| s * s).collect();
        self.mp = self.mu.iter().zip(&self.p2).map(|(m, p)| m * p).collect();
        let lmax = self.logits.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
        let lse = lmax + self.logits.iter().map(|l| (l - lmax).exp()).sum::<f32>().ln();
        self.cst = (0..self.k)
            .map(|k| {
                let r = k * d..(k + 1) * d;
                let logdet: f32 = self.prec[r.clone()].iter().map(|s| s.ln()).sum();
                let quad: f32 = self.mu[r.clone()].iter().zip(&self.mp[r]).map(|(m, mp)| m * mp).sum();
                (self.logits[k] - lse) + logdet - 0.5 * quad
            })
            .collect();
    }

    /// Log-scores of `b` rows of `x` (B×D) into `s.scores` (B×K).
    pub fn log_scores(&self, x: &[f32], b: usize, s: &mut GmmScratch) {
        let (d, k) = (self.dim, self.k);
        s.x2.clear();
        s.x2.extend(x[..b * d].iter().map(|v| v * v));
        s.scores.resize(b * k, 0.0);
        for row in s.scores.chunks_exact_mut(k) {
            row.copy_from_slice(&self.cst);
        }
        gemm(b, d, k, 1.0, x, false, &self.mp, true, 1.0, &mut s.scores);
        gemm(b, d, k, -0.5, &s.x2, false, &self.p2, true, 1.0, &mut s.scores);
    }

    /// Log-scores of one observation into `out` (K), with direct dot products (no packing).
    pub fn log_scores_one(&self, x: &[f32], out: &mut Vec<f32>) {
        let d = self.dim;
        out.clear();
        for k in 0..self.k {
            let (mp, p2) = (&self.mp[k * d..(k + 1) * d], &self.p2[k * d..(k + 1) * d]);
            let mut acc = 0.0f32;
            for i in 0..d {
                acc += x[i] * (mp[i] - 0.5 * x[i] * p2[i]);
            }
            out.push(self.cst[k] + acc);
        }
    }

    /// Responsibilities: softmax over components of each row of log-scores, in place.
    pub fn softmax_rows(scores: &mut [f32], k: usize) {
        for row in scores.chunks_exact_mut(k) {
            let m = row.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
            let mut z = 0.0;
            for v in row.iter_mut() {
                *v = (*v - m).exp();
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
        self.loss_from_scores(x, b, w, sigma, s, grad)
    }

    /// [`Gmm::loss`] where `s` already holds the log-scores (and squares) of at least the
    /// first `b` rows of `x` under the current parameters (the solver's forward pass made
    /// them), so they are not computed twice.
    pub fn loss_from_scores(&self, x: &[f32], b: usize, w: &[f32], sigma: f32, s: &mut GmmScratch, grad: Option<&mut GmmGrad>) -> f32 {
        let (d, k) = (self.dim, self.k);
        assert!(s.scores.len() >= b * k && s.x2.len() >= b * d, "loss_from_scores: scores of {b} rows missing");
        if s.g.len() != k * k || s.g_sigma != sigma {
            self.smoothing(sigma, &mut s.g);
            s.g_sigma = sigma;
        }
        s.smooth.resize(b * k, 0.0);
        gemm(b, k, k, 1.0, &s.scores[..b * k], false, &s.g, true, 0.0, &mut s.smooth);
        s.ds.clear();
        s.ds.resize(b * k, 0.0);
        let mut loss = 0.0f32;
        for r in 0..b {
            let row = &s.smooth[r * k..(r + 1) * k];
            let best = super::nn::argmax(row);
            loss -= w[r] * row[best];
            for (dv, gv) in s.ds[r * k..(r + 1) * k].iter_mut().zip(&s.g[best * k..(best + 1) * k]) {
                *dv = -w[r] * gv;
            }
        }
        let Some(grad) = grad else { return loss };
        s.a1.resize(k * d, 0.0);
        s.a2.resize(k * d, 0.0);
        gemm(k, b, d, 1.0, &s.ds, true, x, false, 0.0, &mut s.a1);
        gemm(k, b, d, 1.0, &s.ds, true, &s.x2, false, 0.0, &mut s.a2);
        let colsum: Vec<f32> = (0..k).map(|j| (0..b).map(|r| s.ds[r * k + j]).sum()).collect();
        let total: f32 = colsum.iter().sum();
        let lmax = self.logits.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
        let z: f32 = self.logits.iter().map(|l| (l - lmax).exp()).sum();
        grad.logits.clear();
        grad.logits.extend((0..k).map(|j| colsum[j] - (self.logits[j] - lmax).exp() / z * total));
        grad.mu.resize(k * d, 0.0);
        grad.prec.resize(k * d, 0.0);
        for j in 0..k {
            let c = colsum[j];
            for i in j * d..(j + 1) * d {
                let (m, sg, p2) = (self.mu[i], self.prec[i], self.p2[i]);
                grad.mu[i] = p2 * (s.a1[i] - m * c);
                grad.prec[i] = c / sg - sg * (s.a2[i] - 2.0 * m * s.a1[i] + m * m * c);
            }
        }
        loss
    }

    /// One SGD step on the loss: μ by lr·mu_scale, σ by lr·prec_scale (clipped to
    /// [1e-3, prec_cap]), π by lr·pi_scale. Returns the loss before the step.
    #[allow(clippy::too_many_arguments)]
    pub fn sgd_step(&mut self, x: &[f32], b: usize, w: &[f32], sigma: f32, lr: f32, scales: [f32; 3], s: &mut GmmScratch, grad: &mut GmmGrad) -> f32 {
        self.log_scores(x, b, s);
        self.sgd_step_from_scores(x, b, w, sigma, lr, scales, s, grad)
    }

    /// [`Gmm::sgd_step`] on log-scores already in `s` (see [`Gmm::loss_from_scores`]).
    #[allow(clippy::too_many_arguments)]
    pub fn sgd_step_from_scores(&mut self, x: &[f32], b: usize, w: &[f32], sigma: f32, lr: f32, scales: [f32; 3], s: &mut GmmScratch, grad: &mut GmmGrad) -> f32 {
        let loss = self.loss_from_scores(x, b, w, sigma, s, Some(grad));
        let [pi_s, mu_s, prec_s] = scales;
        for (p, g) in self.logits.iter_mut().zip(&grad.logits) {
            *p -= lr * pi_s * g;
        }
        for (p, g) in self.mu.iter_mut().zip(&grad.mu) {
            *p -= lr * mu_s * g;
        }
        for (p, g) in self.prec.iter_mut().zip(&grad.prec) {
            *p = (*p - lr * prec_s * g).clamp(PREC_FLOOR, self.prec_cap);
        }
        self.refresh();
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

    /// Floating-point operations of one loss+gradient step of `b` rows.
    pub fn step_flops(&self, b: usize) -> u64 {
        (4 * 2 * b * self.dim * self.k + 2 * b * self.k * self.k) as u64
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

/// The annealing of the adaptation radius σ (Gepperth & Pfülb 2021): loop means of the loss
/// over `window` steps; within one σ level, with l0 the first, l1 the middle and l the latest
/// loop mean, the loss is stationary when (l1 − l)/(l0 − l1) < δ (or the loss did not fall
/// from l0 to l1), after at least 3 loops; then σ and the learning rate shrink by `factor`.
#[derive(Debug, Clone, PartialEq)]
pub struct Annealer {
    /// Current radius σ.
    pub sigma: f32,
    /// Current generator learning rate.
    pub lr: f32,
    /// Floor of σ.
    pub sigma_floor: f32,
    /// Floor of the learning rate.
    pub lr_floor: f32,
    /// Factor applied at each stationary point.
    pub factor: f32,
    /// Steps per loop.
    pub window: usize,
    /// Stationarity threshold δ.
    pub delta: f32,
    /// Sum of the losses of the current loop.
    pub loop_sum: f64,
    /// Steps in the current loop.
    pub loop_n: usize,
    /// Loop means of the current σ level.
    pub level: Vec<f64>,
}

impl Annealer {
    /// Starts a schedule at radius `sigma` and learning rate `lr`.
    pub fn start(&mut self, sigma: f32, lr: f32) {
        self.sigma = sigma.max(self.sigma_floor);
        self.lr = lr;
        self.loop_sum = 0.0;
        self.loop_n = 0;
        self.level.clear();
    }

    /// True once σ is at its floor.
    pub fn done(&self) -> bool {
        self.sigma <= self.sigma_floor
    }

    /// Records one step's loss; returns true when σ shrank.
    pub fn record(&mut self, loss: f32) -> bool {
        self.loop_sum += loss as f64;
        self.loop_n += 1;
        if self.loop_n < self.window {
            return false;
        }
        self.level.push(self.loop_sum / self.loop_n as f64);
        self.loop_sum = 0.0;
        self.loop_n = 0;
        let n = self.level.len();
        if n < 3 {
            return false;
        }
        let (l0, l1, l) = (self.level[0], self.level[n / 2], self.level[n - 1]);
        let stationary = l0 - l1 <= 0.0 || (l1 - l) / (l0 - l1) < self.delta as f64;
        if !stationary || self.done() {
            return false;
        }
        self.sigma = (self.sigma * self.factor).max(self.sigma_floor);
        self.lr = (self.lr * self.factor).max(self.lr_floor);
        self.level.clear();
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
            delta: 0.3, loop_sum: 0.0, loop_n: 0, level: vec![] };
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
}
