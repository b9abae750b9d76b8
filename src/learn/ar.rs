//! The adiabatic-replay learner (Krawczyk & Gepperth 2024): a generator (the SGD GMM) and a
//! solver (an affine readout Q = Γ·W + b on the generator's responsibilities Γ), trained on
//! separate losses (the solver's gradient never reaches the GMM), and selective replay from a
//! frozen copy.

use super::gmm::{Gmm, GmmScratch};
use crate::compute::gemm;
use crate::rng::StageRng;
use rand_distr::{Distribution, StandardNormal};

/// The solver: Q (B×A) = Γ (B×K) · W (K×A) + b; b stays at 0 (authors: not learned).
#[derive(Debug, Clone, PartialEq)]
pub struct Readout {
    /// Inputs K.
    pub k: usize,
    /// Actions A.
    pub n_actions: usize,
    /// Weights (K×A, row-major).
    pub w: Vec<f32>,
    /// Bias (A).
    pub b: Vec<f32>,
}

impl Readout {
    /// W from a normal of std 1/√K truncated at 2 std, b = 0.
    pub fn new(k: usize, n_actions: usize, rng: &mut StageRng) -> Readout {
        let std = 1.0 / (k as f32).sqrt();
        let w = (0..k * n_actions)
            .map(|_| loop {
                let z: f32 = StandardNormal.sample(rng);
                if z.abs() <= 2.0 {
                    break z * std;
                }
            })
            .collect();
        Readout { k, n_actions, w, b: vec![0.0; n_actions] }
    }

    /// Q values (B×A) of responsibilities `resp` (B×K) into `q`.
    pub fn forward(&self, resp: &[f32], b: usize, q: &mut Vec<f32>) {
        q.resize(b * self.n_actions, 0.0);
        for row in q.chunks_exact_mut(self.n_actions) {
            row.copy_from_slice(&self.b);
        }
        gemm(b, self.k, self.n_actions, 1.0, resp, false, &self.w, false, 1.0, q);
    }

    /// The loss Σ_r w_r (Q_r,a_r − y_r)² of `b` rows and its gradient ∂/∂W into `grad` (K×A);
    /// `dq` is scratch.
    #[allow(clippy::too_many_arguments)]
    pub fn loss_grad(&self, resp: &[f32], b: usize, actions: &[usize], targets: &[f32], weights: &[f32], dq: &mut Vec<f32>, grad: &mut Vec<f32>) -> f32 {
        let na = self.n_actions;
        let mut q = Vec::new();
        self.forward(resp, b, &mut q);
        dq.clear();
        dq.resize(b * na, 0.0);
        let mut loss = 0.0;
        for r in 0..b {
            let d = q[r * na + actions[r]] - targets[r];
            loss += weights[r] * d * d;
            dq[r * na + actions[r]] = 2.0 * weights[r] * d;
        }
        grad.resize(self.k * na, 0.0);
        gemm(self.k, b, na, 1.0, resp, true, dq, false, 0.0, grad);
        loss
    }
}

/// Generator + solver.
#[derive(Debug, Clone, PartialEq)]
pub struct ArLearner {
    /// The generator.
    pub generator: Gmm,
    /// The solver.
    pub solver: Readout,
}

/// Scratch of an [`ArLearner`]'s batch computations.
#[derive(Debug, Clone, Default)]
pub struct ArScratch {
    /// Generator scratch (its `scores` keep the raw log-scores of the last batch).
    pub gmm: GmmScratch,
    /// Responsibilities of the last batch (B×K).
    pub resp: Vec<f32>,
    /// Q values of the last batch (B×A).
    pub q: Vec<f32>,
}

impl ArLearner {
    /// Q values of `b` rows of `x` into `s.q`; the log-scores stay in `s.gmm.scores`, the
    /// responsibilities in `s.resp`.
    pub fn q_values(&self, x: &[f32], b: usize, s: &mut ArScratch) {
        let k = self.generator.k;
        self.generator.log_scores(x, b, &mut s.gmm);
        s.resp.clear();
        s.resp.extend_from_slice(&s.gmm.scores[..b * k]);
        Gmm::softmax_rows(&mut s.resp, k);
        self.solver.forward(&s.resp, b, &mut s.q);
    }

    /// The component with the largest log-score for one observation (`scratch` holds the K
    /// log-scores): a selective-replay query's component (see [`ArLearner::selective_sample`]).
    pub fn best_component_one(&self, x: &[f32], scratch: &mut Vec<f32>) -> usize {
        self.generator.log_scores_one(x, scratch);
        super::nn::argmax(scratch)
    }

    /// The best components of `b` rows of `x` into `out`, batched (`s` is scratch).
    pub fn best_components(&self, x: &[f32], b: usize, s: &mut ArScratch, out: &mut Vec<usize>) {
        self.generator.log_scores(x, b, &mut s.gmm);
        self.generator.best_components(b, &s.gmm, out);
    }

    /// Selective replay (this learner as the frozen L): generated row i takes query i mod B,
    /// whose best-matching component under this learner is `best[i mod B]`, jittered on the
    /// grid; a sample of that component goes to `out_x` and L's Q value for the query's
    /// action to `out_y` (pseudo-target), the action to `out_a`. The caller keeps each
    /// query's component, since L does not change between sleeps.
    #[allow(clippy::too_many_arguments)]
    pub fn selective_sample(
        &self,
        best: &[usize],
        actions: &[usize],
        n_gen: usize,
        clip: bool,
        rng: &mut StageRng,
        s: &mut ArScratch,
        out_x: &mut Vec<f32>,
        out_a: &mut Vec<usize>,
        out_y: &mut Vec<f32>,
    ) {
        let (d, b) = (self.generator.dim, best.len());
        out_x.resize(n_gen * d, 0.0);
        out_a.clear();
        out_y.clear();
        if n_gen == 0 || b == 0 {
            return;
        }
        for i in 0..n_gen {
            let c = self.generator.jitter(best[i % b], rng);
            self.generator.sample(c, clip, rng, &mut out_x[i * d..(i + 1) * d]);
            out_a.push(actions[i % b]);
        }
        self.q_values(out_x, n_gen, s);
        let na = self.solver.n_actions;
        out_y.extend((0..n_gen).map(|i| s.q[i * na + out_a[i]]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::rng_from_seed;
    use rand::Rng;

    #[test]
    fn readout_gradient_matches_finite_differences() {
        let mut rng = rng_from_seed(12);
        let ro = Readout::new(6, 3, &mut rng);
        let b = 4;
        let resp: Vec<f32> = (0..b * 6).map(|_| rng.random_range(0.0..1.0)).collect();
        let actions = [0, 2, 1, 2];
        let targets = [0.5, -1.0, 2.0, 0.1];
        let weights = [0.25, 0.25, 0.5, 0.5];
        let (mut dq, mut grad) = (Vec::new(), Vec::new());
        ro.loss_grad(&resp, b, &actions, &targets, &weights, &mut dq, &mut grad);
        let h = 1e-3;
        for (i, &g) in grad.iter().enumerate() {
            let f = |d: f32| {
                let mut r = ro.clone();
                r.w[i] += d;
                r.loss_grad(&resp, b, &actions, &targets, &weights, &mut Vec::new(), &mut Vec::new()) as f64
            };
            let n = (f(h) - f(-h)) / (2.0 * h as f64);
            assert!((n - g as f64).abs() < 1e-2 * (1.0 + n.abs()), "W[{i}]: {n} vs {g}");
        }
    }

    #[test]
    fn selective_samples_come_from_jittered_neighbours_of_the_query_component() {
        let mut rng = rng_from_seed(13);
        // 5×5 grid; component (r, c) sits at the point (r, c).
        let mut g = Gmm::new(25, 2, 0.0, 10.0, &mut rng);
        for k in 0..25 {
            g.mu[2 * k] = (k / 5) as f32;
            g.mu[2 * k + 1] = (k % 5) as f32;
        }
        g.prec.fill(5.0);
        g.refresh();
        let l = ArLearner { solver: Readout::new(25, 2, &mut rng), generator: g };
        let q = [2.0f32, 2.0];
        let n = 2000;
        let (mut x, mut a, mut y) = (Vec::new(), Vec::new(), Vec::new());
        let best = l.best_component_one(&q, &mut Vec::new());
        assert_eq!(best, 2 * 5 + 2, "the query (2, 2) matches component (2, 2)");
        l.selective_sample(&[best], &[1], n, false, &mut rng, &mut ArScratch::default(), &mut x, &mut a, &mut y);
        let comp = |s: &[f32]| (s[0].round() as i64, s[1].round() as i64);
        let own = x.chunks(2).filter(|s| comp(s) == (2, 2)).count() as f64 / n as f64;
        let near = x.chunks(2).filter(|s| (comp(s).0 - 2).abs() <= 1 && (comp(s).1 - 2).abs() <= 1).count() as f64 / n as f64;
        // round(N(0,1)) = 0 with p = 0.383, |.| ≤ 1 with p = 0.866, independently per axis.
        assert!((own - 0.383 * 0.383).abs() < 0.03, "own component {own}");
        assert!((near - 0.866 * 0.866).abs() < 0.04, "neighbourhood {near}");
        assert!(a.iter().all(|&ai| ai == 1));
        assert_eq!(y.len(), n);
    }
}
