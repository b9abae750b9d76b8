//! Dense networks with hand-derived gradients: a multi-layer perceptron (ReLU hidden layers,
//! linear output), MSE and Huber losses, Adam and plain SGD.
//!
//! Matrices are row-major `f32` slices. Every product goes through [`gemm`], which expresses
//! transposed operands by strides, so the backward pass runs at the speed of the forward one
//! (nalgebra's `tr_mul`/`gemm_tr` run about 10× slower here), and which reads the operands
//! in place where it can ([`crate::compute::product`]). A [`Workspace`] holds the activations and deltas of one batch and
//! grows only when a larger batch comes, so a training step allocates nothing.

use crate::compute::{ColumnsOfC, count_bytes, count_flops, gemm_around, wide};
use crate::rng::StageRng;
use rand::Rng;

/// Index of the first largest value (greedy actions, best-matching components).
pub fn argmax(v: &[f32]) -> usize {
    let mut best = 0;
    for (i, x) in v.iter().enumerate() {
        if *x > v[best] {
            best = i;
        }
    }
    best
}

/// The loss applied to the difference between prediction and target.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Loss {
    /// ½·d² (gradient d).
    Mse,
    /// Huber with threshold 1: ½·d² for |d| ≤ 1, |d| − ½ beyond (gradient clipped to ±1).
    Huber,
}

impl Loss {
    /// The loss of difference `d` = prediction − target and its derivative with respect to d.
    pub fn value_grad(self, d: f32) -> (f32, f32) {
        match self {
            Loss::Mse => (0.5 * d * d, d),
            Loss::Huber => {
                if d.abs() <= 1.0 {
                    (0.5 * d * d, d)
                } else {
                    (d.abs() - 0.5, d.signum())
                }
            }
        }
    }
}

/// A multi-layer perceptron: `sizes[0]` inputs, ReLU hidden layers, a linear output layer.
///
/// All weights and biases live in one flat vector (`params`), layer by layer (W as in×out
/// row-major, then b), so optimisers and checkpoints treat the network as one tensor.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    sizes: Vec<usize>,
    /// The flat parameters, layer by layer: W (in×out, row-major) then b (out).
    pub params: Vec<f32>,
    offsets: Vec<usize>,
}

/// Activations and deltas of one batch, reused from step to step.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    acts: Vec<Vec<f32>>,
    delta: Vec<f32>,
    delta_prev: Vec<f32>,
}

impl Mlp {
    /// A network of layer widths `sizes` (inputs first, outputs last), initialised like
    /// PyTorch's `Linear`: W and b uniform in ±1/√fan_in.
    pub fn new(sizes: &[usize], rng: &mut StageRng) -> Mlp {
        let mut offsets = Vec::with_capacity(sizes.len());
        let mut total = 0;
        for l in 0..sizes.len() - 1 {
            offsets.push(total);
            total += sizes[l] * sizes[l + 1] + sizes[l + 1];
        }
        offsets.push(total);
        let mut params = Vec::with_capacity(total);
        for l in 0..sizes.len() - 1 {
            let bound = 1.0 / (sizes[l] as f32).sqrt();
            for _ in 0..sizes[l] * sizes[l + 1] + sizes[l + 1] {
                params.push(rng.random_range(-bound..bound));
            }
        }
        Mlp { sizes: sizes.to_vec(), params, offsets }
    }

    /// Where each layer's W (in×out, row-major) and b (out) lie in `params`, as JSON for a
    /// checkpoint's layout: `{"sizes": [...], "layers": [{"W": {"offset", "shape"}, "b": …}]}`.
    pub fn layout(&self) -> serde_json::Value {
        let layers: Vec<serde_json::Value> = (0..self.sizes.len() - 1)
            .map(|l| {
                let (i, o, at) = (self.sizes[l], self.sizes[l + 1], self.offsets[l]);
                serde_json::json!({"W": {"offset": at, "shape": [i, o]}, "b": {"offset": at + i * o, "shape": [o]}})
            })
            .collect();
        serde_json::json!({"sizes": self.sizes, "layers": layers})
    }

    /// Rebuilds a network from its widths and flat parameters (checkpoints); None when the
    /// parameter count does not match the widths.
    pub fn from_params(sizes: &[usize], params: Vec<f32>) -> Option<Mlp> {
        let mut offsets = Vec::with_capacity(sizes.len());
        let mut total = 0;
        for l in 0..sizes.len().saturating_sub(1) {
            offsets.push(total);
            total += sizes[l] * sizes[l + 1] + sizes[l + 1];
        }
        offsets.push(total);
        (sizes.len() >= 2 && params.len() == total).then(|| Mlp { sizes: sizes.to_vec(), params, offsets })
    }

    /// The layer widths, inputs first.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// Number of outputs.
    pub fn n_out(&self) -> usize {
        *self.sizes.last().unwrap_or(&0)
    }

    fn layer(&self, l: usize) -> (&[f32], &[f32]) {
        let (i, o) = (self.sizes[l], self.sizes[l + 1]);
        let w = &self.params[self.offsets[l]..self.offsets[l] + i * o];
        let b = &self.params[self.offsets[l] + i * o..self.offsets[l + 1]];
        (w, b)
    }

    /// Floating-point operations of one forward pass of `batch` rows (2 per multiply-add).
    pub fn forward_flops(&self, batch: usize) -> u64 {
        self.sizes.windows(2).map(|w| 2 * (batch * w[0] * w[1]) as u64).sum()
    }

    /// Floating-point operations of one backward pass of `batch` rows: every layer's weight
    /// gradient, and the delta of every layer but the first.
    pub fn backward_flops(&self, batch: usize) -> u64 {
        self.forward_flops(batch) + self.sizes.windows(2).skip(1).map(|w| 2 * (batch * w[0] * w[1]) as u64).sum::<u64>()
    }

    /// Forward pass of `batch` rows of `x` (batch × inputs); returns the outputs
    /// (batch × outputs), kept in `ws` for [`Mlp::backward`].
    pub fn forward<'w>(&self, x: &[f32], batch: usize, ws: &'w mut Workspace) -> &'w [f32] {
        let n_layers = self.sizes.len() - 1;
        ws.acts.resize_with(n_layers, Vec::new);
        for l in 0..n_layers {
            let (i, o) = (self.sizes[l], self.sizes[l + 1]);
            let (w, b) = self.layer(l);
            let (before, rest) = ws.acts.split_at_mut(l);
            let out = &mut rest[0];
            if out.len() < batch * o {
                out.resize(batch * o, 0.0);
            }
            let input: &[f32] = if l == 0 { x } else { &before[l - 1][..batch * i] };
            // The bias before and the ReLU after the product, on the thread that computes
            // the columns (the same bits as whole-layer passes: each is per element).
            let bias = |own: &mut ColumnsOfC| own.fill_rows(b);
            let relu = |own: &mut ColumnsOfC| {
                if l + 1 < n_layers {
                    wide(#[inline(always)] || {
                        for r in 0..own.rows() {
                            for v in own.row(r) {
                                *v = v.max(0.0);
                            }
                        }
                    });
                }
            };
            gemm_around(batch, i, o, 1.0, input, false, w, false, 1.0, &mut out[..batch * o], &bias, &relu);
        }
        &ws.acts[n_layers - 1][..batch * self.n_out()]
    }

    /// Forward pass of one row without a workspace (acting): a vector-matrix product that
    /// streams each weight row once instead of packing the matrix as gemm would.
    pub fn forward_one(&self, x: &[f32], scratch: &mut Vec<f32>, out: &mut Vec<f32>) {
        let n_layers = self.sizes.len() - 1;
        count_flops(self.forward_flops(1) as usize);
        out.clear();
        out.extend_from_slice(x);
        // In wide registers: one acting step's product is a sequential part of every DQN
        // train stage (it cannot pay for a helper), and baseline x86-64 ran it 4 lanes wide.
        // Separate multiplies and adds in the written order: the same bits.
        wide(#[inline(always)] || {
            for l in 0..n_layers {
                let o = self.sizes[l + 1];
                let (w, b) = self.layer(l);
                scratch.clear();
                scratch.extend_from_slice(b);
                for (xi, wrow) in out.iter().zip(w.chunks_exact(o)) {
                    if *xi != 0.0 {
                        for (y, wv) in scratch.iter_mut().zip(wrow) {
                            *y += xi * wv;
                        }
                    }
                }
                if l + 1 < n_layers {
                    for v in scratch.iter_mut() {
                        *v = v.max(0.0);
                    }
                }
                std::mem::swap(scratch, out);
            }
        })
    }

    /// Backward pass for the first `batch` rows of the last [`Mlp::forward`] (which may have
    /// had more rows), given the loss gradient `dout` (batch × outputs) and the same input
    /// rows `x`; writes the parameter gradient into `grad` (same layout as `params`).
    pub fn backward(&self, x: &[f32], batch: usize, dout: &[f32], ws: &mut Workspace, grad: &mut [f32]) {
        let n_layers = self.sizes.len() - 1;
        let Workspace { acts, delta, delta_prev } = ws;
        delta.clear();
        delta.extend_from_slice(&dout[..batch * self.n_out()]);
        for l in (0..n_layers).rev() {
            let (i, o) = (self.sizes[l], self.sizes[l + 1]);
            let (gw, gb) = grad[self.offsets[l]..self.offsets[l + 1]].split_at_mut(i * o);
            let input: &[f32] = if l == 0 { x } else { &acts[l - 1][..batch * i] };
            weight_gradient(i, batch, o, input, &delta[..batch * o], gw, gb);
            if l > 0 {
                let (w, _) = self.layer(l);
                delta_prev.resize(batch * i, 0.0);
                // The ReLU's mask on the columns the thread computed.
                let below = &acts[l - 1][..batch * i];
                let mask = |own: &mut ColumnsOfC| {
                    let cols = own.cols();
                    wide(#[inline(always)] || {
                        for r in 0..own.rows() {
                            for (d, a) in own.row(r).iter_mut().zip(&below[r * i + cols.start..r * i + cols.end]) {
                                if *a <= 0.0 {
                                    *d = 0.0;
                                }
                            }
                        }
                    });
                };
                gemm_around(batch, o, i, 1.0, delta, false, w, true, 0.0, delta_prev, &|_| {}, &mask);
                std::mem::swap(delta, delta_prev);
            }
        }
    }
}

/// Rows of a layer's W per block of the passes that own W by rows: the weight gradient
/// ([`weight_gradient`]) and Adam ([`Adam::step_layers`]).
pub const ROW_BLOCK: usize = 32;

/// A layer's weight gradient gW = xᵀ·δ (i × o, laid out as W) and bias gradient gb (the
/// column sums of δ, row by row), split by W's rows in blocks of [`ROW_BLOCK`]: a thread
/// writes whole rows of gW, which lie together, and (with a second core lent, where the
/// stage's thread takes the first run) the rows whose Adam update it makes next. The first
/// run also sums the biases. Each element is matrixmultiply's same product (k = the batch,
/// one block of k), so any split gives the bits of one thread.
fn weight_gradient(i: usize, batch: usize, o: usize, x: &[f32], delta: &[f32], gw: &mut [f32], gb: &mut [f32]) {
    assert!(x.len() >= batch * i && delta.len() >= batch * o && gw.len() >= i * o && gb.len() >= o, "weight_gradient: slice too short");
    count_flops(2 * i * batch * o);
    let (gw, gb) = (crate::compute::Shared(gw.as_mut_ptr()), crate::compute::Shared(gb.as_mut_ptr()));
    let min_blocks = crate::compute::min_blocks_costing(2 * batch * o * ROW_BLOCK);
    crate::compute::split_items(i, ROW_BLOCK, min_blocks, |rows| {
        if rows.start == 0 {
            // SAFETY: the o biases, which only the first run touches.
            let gb = unsafe { gb.slice(0..o) };
            gb.fill(0.0);
            // Each bias's sum over δ's rows in row order, in wide registers across biases.
            wide(#[inline(always)] || {
                for row in delta[..batch * o].chunks_exact(o) {
                    for (g, d) in gb.iter_mut().zip(row) {
                        *g += d;
                    }
                }
            });
        }
        // (With no rows of δ, k = 0, matrixmultiply writes β·C = 0.)
        // SAFETY: A = xᵀ (element (r, k) at x[k·i + r]) from row rows.start, B = δ, C = rows
        // `rows` of gW: inside the checked slices; no other run writes these rows.
        unsafe {
            matrixmultiply::sgemm(
                rows.len(), batch, o, 1.0, x.as_ptr().add(rows.start), 1, i as isize, delta.as_ptr(), o as isize, 1, 0.0,
                gw.get().add(rows.start * o), o as isize, 1,
            );
        }
    });
}

/// Values below this are flushed to zero where they would otherwise decay into subnormals.
pub const TINY: f32 = 1e-30;

/// Adam (Kingma & Ba) over one flat parameter vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    /// Learning rate.
    pub lr: f32,
    /// Decay of the first moment.
    pub beta1: f32,
    /// Decay of the second moment.
    pub beta2: f32,
    /// Added to √v.
    pub eps: f32,
    /// Steps taken (for the bias correction).
    pub t: u64,
    /// First moments.
    pub m: Vec<f32>,
    /// Second moments.
    pub v: Vec<f32>,
}

impl Adam {
    /// Adam with PyTorch's defaults (β1 0.9, β2 0.999, ε 1e-8) for `n` parameters.
    pub fn new(lr: f32, n: usize) -> Adam {
        Adam { lr, beta1: 0.9, beta2: 0.999, eps: 1e-8, t: 0, m: vec![0.0; n], v: vec![0.0; n] }
    }

    /// One update of `params` with gradient `grad`, in blocks of the flat vector (a network
    /// trained on lent cores updates by its layers' rows instead: [`Adam::step_layers`]).
    ///
    /// Element-wise, so it splits into blocks of [`ADAM_BLOCK`] parameters where the stage
    /// has cores to spare; 28 bytes per parameter go to [`bytes_done`].
    pub fn step(&mut self, params: &mut [f32], grad: &[f32]) {
        let n = params.len();
        let k = self.begin_step(n, grad.len(), "Adam::step");
        let ptrs = [params.as_mut_ptr(), self.m.as_mut_ptr(), self.v.as_mut_ptr()].map(crate::compute::Shared);
        crate::compute::split_items(n, ADAM_BLOCK, ADAM_MIN_BLOCKS, |run| {
            let (i0, i1) = (run.start, run.end);
            // SAFETY: elements i0..i1 < n of the three arrays of n values; no other run of
            // blocks touches them.
            let [p, m, v] = ptrs.map(|p| unsafe { p.slice(i0..i1) });
            // The same element-wise IEEE operations on wider registers: bit-identical
            // results, about twice as fast as the baseline x86-64 (SSE2) build of this loop.
            wide(#[inline(always)] || adam_kernel(p, &grad[i0..i1], m, v, k));
        });
    }
}

impl Adam {
    /// One update of `net`'s parameters with gradient `grad` (laid out as `net.params`): the
    /// same bits as [`Adam::step`], cut as the weight gradient is cut.
    ///
    /// One pass over the row blocks of the tallest layer's W ([`ROW_BLOCK`] rows); a run of
    /// them updates, in every layer, the same share of W's rows that [`weight_gradient`]
    /// gives the same run (a layer too short to split whole in the first run), and the
    /// biases in the first run, beside their sums. With a second core lent, the stage's
    /// thread computes the first run of every pass ([`crate::compute`]), so each thread
    /// updates the rows of W whose gradient it has just written, which lie together and stay
    /// in its core's cache. Blocks of the flat vector ([`Adam::step`]) read half of a DQN's
    /// gradient from the other core's cache at every step, and blocks of W's columns (tried
    /// too) interleave the two cores' lines in every row: on two threads a DQN step ran no
    /// faster than on one (docs/speed.md).
    pub fn step_layers(&mut self, net: &mut Mlp, grad: &[f32]) {
        let n = net.params.len();
        let k = self.begin_step(n, grad.len(), "Adam::step_layers");
        let blocks_of = |i: usize| i.div_ceil(ROW_BLOCK);
        let ptrs = [net.params.as_mut_ptr(), self.m.as_mut_ptr(), self.v.as_mut_ptr()].map(crate::compute::Shared);
        let (sizes, offsets) = (&net.sizes, &net.offsets);
        let blocks = sizes[..sizes.len() - 1].iter().map(|&i| blocks_of(i)).max().unwrap_or(0);
        // A run must hold ADAM_MIN_BLOCKS' worth of parameters (a block holds about 1/blocks).
        let min_blocks = (ADAM_MIN_BLOCKS * ADAM_BLOCK * blocks).div_ceil(n.max(1));
        crate::compute::split(blocks, min_blocks, |run| {
            wide(#[inline(always)] || {
                for (l, &at) in offsets[..sizes.len() - 1].iter().enumerate() {
                    let (i, o) = (sizes[l], sizes[l + 1]);
                    let b = blocks_of(i);
                    // This run's blocks of the layer's rows: its share, as `threads::groups`
                    // cuts them; a layer too short to split goes whole to the first run.
                    let mine = if b < 2 {
                        if run.start == 0 { 0..b } else { 0..0 }
                    } else {
                        run.start * b / blocks..run.end * b / blocks
                    };
                    let rows = mine.start * ROW_BLOCK..(mine.end * ROW_BLOCK).min(i);
                    let w_rows = at + rows.start * o..at + rows.end * o;
                    let bias = (run.start == 0).then(|| at + i * o..at + i * o + o);
                    for seg in std::iter::once(w_rows).chain(bias) {
                        // SAFETY: rows `rows` of layer l's W (or its b), inside the n
                        // parameters; no other run of blocks touches them.
                        let [p, m, v] = ptrs.map(|p| unsafe { p.slice(seg.clone()) });
                        adam_kernel(p, &grad[seg], m, v, k);
                    }
                }
            });
        });
    }

    /// Counts the step and its bytes (p, g, m and v read, p, m and v written: 28 bytes a
    /// parameter, over 16 a parameter of arrays) for `n` parameters and `grads` gradients,
    /// which must match the moments (`what` names the caller); returns its constants.
    fn begin_step(&mut self, n: usize, grads: usize, what: &str) -> AdamConsts {
        assert!(grads == n && self.m.len() == n && self.v.len() == n, "{what}: {n} parameters, {grads} gradients, {} moments", self.m.len());
        self.t += 1;
        count_bytes(28 * n, 16 * n);
        self.consts()
    }

    /// The constants of step `self.t` (bias corrections folded in).
    fn consts(&self) -> AdamConsts {
        let t = self.t.min(i32::MAX as u64) as i32;
        let bc1 = 1.0 - self.beta1.powi(t);
        let bc2 = 1.0 - self.beta2.powi(t);
        AdamConsts { b1: self.beta1, b2: self.beta2, eps: self.eps, step: self.lr / bc1, inv_bc2: 1.0 / bc2 }
    }
}

/// Parameters per block of a threaded Adam step (boundaries fixed by the parameter count
/// alone; the update is element-wise, so any split gives the same bits).
pub const ADAM_BLOCK: usize = 8192;

/// Blocks per thread at least: 32768 parameters, 0.9 MB of traffic, about 0.1 ms.
const ADAM_MIN_BLOCKS: usize = 4;

#[derive(Clone, Copy)]
struct AdamConsts {
    b1: f32,
    b2: f32,
    eps: f32,
    step: f32,
    inv_bc2: f32,
}

#[inline(always)]
fn adam_kernel(params: &mut [f32], grad: &[f32], m: &mut [f32], v: &mut [f32], k: AdamConsts) {
    for (((p, g), m), v) in params.iter_mut().zip(grad).zip(m).zip(v) {
        let mn = k.b1 * *m + (1.0 - k.b1) * g;
        let vn = k.b2 * *v + (1.0 - k.b2) * g * g;
        // Moments of parameters whose gradient stays 0 decay geometrically into the
        // subnormal range, where every operation on them costs ~100× (a whole step ran
        // 10× slower): flush them to zero. Their update is < 1e-20 either way.
        *m = if mn.abs() < TINY { 0.0 } else { mn };
        *v = if vn < TINY { 0.0 } else { vn };
        *p -= k.step * *m / ((*v * k.inv_bc2).sqrt() + k.eps);
    }
}

/// Plain SGD: p ← p − lr·g.
pub fn sgd_step(params: &mut [f32], grad: &[f32], lr: f32) {
    for (p, g) in params.iter_mut().zip(grad) {
        *p -= lr * g;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compute::gemm;
    use crate::rng::rng_from_seed;

    fn loss_of(net: &Mlp, x: &[f32], batch: usize, target: &[f32], loss: Loss) -> f64 {
        let mut ws = Workspace::default();
        let y = net.forward(x, batch, &mut ws);
        y.iter().zip(target).map(|(a, t)| loss.value_grad(a - t).0 as f64).sum()
    }

    /// Central finite differences against the analytic gradient of every parameter of every
    /// layer, for both losses.
    #[test]
    fn backward_matches_finite_differences_for_every_layer() {
        let mut rng = rng_from_seed(3);
        for loss in [Loss::Mse, Loss::Huber] {
            let net = Mlp::new(&[5, 7, 6, 3], &mut rng);
            let batch = 4;
            let x: Vec<f32> = (0..batch * 5).map(|_| rng.random_range(-1.0..1.0)).collect();
            let target: Vec<f32> = (0..batch * 3).map(|_| rng.random_range(-2.0..2.0)).collect();
            let mut ws = Workspace::default();
            let y = net.forward(&x, batch, &mut ws).to_vec();
            let dout: Vec<f32> = y.iter().zip(&target).map(|(a, t)| loss.value_grad(a - t).1).collect();
            let mut grad = vec![0.0; net.params.len()];
            net.backward(&x, batch, &dout, &mut ws, &mut grad);
            let h = 1e-3;
            let mut worst: f64 = 0.0;
            for (p, &g) in grad.iter().enumerate() {
                let mut plus = net.clone();
                plus.params[p] += h;
                let mut minus = net.clone();
                minus.params[p] -= h;
                let numeric = (loss_of(&plus, &x, batch, &target, loss) - loss_of(&minus, &x, batch, &target, loss))
                    / (2.0 * h as f64);
                let err = (numeric - g as f64).abs() / (1e-2 + numeric.abs().max(g.abs() as f64));
                worst = worst.max(err);
            }
            assert!(worst < 2e-2, "{loss:?}: worst relative gradient error {worst}");
        }
    }

    #[test]
    fn forward_one_equals_batched_forward() {
        let mut rng = rng_from_seed(4);
        let net = Mlp::new(&[9, 16, 4], &mut rng);
        let x: Vec<f32> = (0..3 * 9).map(|_| rng.random_range(0.0..1.0)).collect();
        let mut ws = Workspace::default();
        let batched = net.forward(&x, 3, &mut ws).to_vec();
        let (mut s, mut out) = (Vec::new(), Vec::new());
        for r in 0..3 {
            net.forward_one(&x[r * 9..(r + 1) * 9], &mut s, &mut out);
            for (a, b) in out.iter().zip(&batched[r * 4..(r + 1) * 4]) {
                assert!((a - b).abs() < 1e-5, "{a} vs {b}");
            }
        }
    }

    /// A layer's bias and ReLU (forward) and its mask (backward) run on the thread that
    /// computes their columns, its weight gradient and bias sums by W's rows
    /// ([`weight_gradient`]): on 2-4 threads the outputs and every parameter's gradient keep
    /// the bits of one thread.
    #[test]
    fn forward_and_backward_give_the_bits_of_one_thread() {
        let mut rng = rng_from_seed(7);
        let net = Mlp::new(&[300, 256, 256, 4], &mut rng);
        let batch = 32;
        let x: Vec<f32> = (0..batch * 300).map(|_| rng.random_range(-1.0..1.0)).collect();
        let dout: Vec<f32> = (0..batch * 4).map(|_| rng.random_range(-1.0..1.0)).collect();
        let pass = || {
            let mut ws = Workspace::default();
            let mut bits: Vec<u32> = net.forward(&x, batch, &mut ws).iter().map(|v| v.to_bits()).collect();
            let mut grad = vec![0.0; net.params.len()];
            net.backward(&x, batch, &dout, &mut ws, &mut grad);
            bits.extend(grad.iter().map(|v| v.to_bits()));
            bits
        };
        let alone = pass();
        assert!(alone.iter().any(|&b| f32::from_bits(b) == 0.0) && alone.iter().any(|&b| f32::from_bits(b) != 0.0));
        crate::compute::same_bits_on_2_to_4_threads("network's forward and backward", &alone, pass);
    }

    #[test]
    fn gemm_transposes_by_strides() {
        // A = [[1,2],[3,4]] (2×2), B = [[5,6],[7,8]].
        let a = [1.0, 2.0, 3.0, 4.0];
        let b = [5.0, 6.0, 7.0, 8.0];
        let mut c = [0.0; 4];
        gemm(2, 2, 2, 1.0, &a, true, &b, false, 0.0, &mut c);
        assert_eq!(c, [26.0, 30.0, 38.0, 44.0]); // Aᵀ·B
        gemm(2, 2, 2, 1.0, &a, false, &b, true, 0.0, &mut c);
        assert_eq!(c, [17.0, 23.0, 39.0, 53.0]); // A·Bᵀ
    }

    #[test]
    fn adam_wide_registers_give_the_same_bits_as_the_baseline_loop() {
        let mut rng = rng_from_seed(6);
        let n = 1003;
        let mk = |rng: &mut StageRng, s: f32| (0..n).map(|_| rng.random_range(-s..s)).collect::<Vec<f32>>();
        let (p0, g) = (mk(&mut rng, 1.0), mk(&mut rng, 1e-3));
        let m0 = mk(&mut rng, 1e-3);
        let v0: Vec<f32> = mk(&mut rng, 1e-6).iter().map(|x| x.abs()).collect();
        let mut opt = Adam::new(1e-3, n);
        opt.t = 1;
        let k = opt.consts();
        opt.t = 0;
        let (mut p1, mut m1, mut v1) = (p0.clone(), m0.clone(), v0.clone());
        adam_kernel(&mut p1, &g, &mut m1, &mut v1, k);
        opt.m = m0;
        opt.v = v0;
        let mut p2 = p0.clone();
        opt.step(&mut p2, &g); // t = 1: the same constants as `k`
        assert_eq!(p1.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), p2.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
        assert_eq!(m1, opt.m);
        assert_eq!(v1, opt.v);
    }

    /// Adam by a network's layer rows updates every parameter as the flat pass does, on one
    /// thread and on 2-4 (layers of 300 and 100 rows: short last blocks; the biases in the
    /// first run).
    #[test]
    fn adam_by_layer_rows_gives_the_bits_of_the_flat_pass() {
        let mut rng = rng_from_seed(8);
        let net0 = Mlp::new(&[300, 256, 100, 4], &mut rng);
        let n = net0.params.len();
        let g: Vec<f32> = (0..n).map(|_| rng.random_range(-1e-2..1e-2)).collect();
        let mut opt0 = Adam::new(1e-3, n);
        opt0.m = (0..n).map(|_| rng.random_range(-1e-3..1e-3)).collect();
        opt0.v = (0..n).map(|_| rng.random_range(0.0..1e-6)).collect();
        let bits = |net: &Mlp, opt: &Adam| -> Vec<u32> { net.params.iter().chain(&opt.m).chain(&opt.v).map(|x| x.to_bits()).collect() };
        let (mut p, mut flat) = (net0.params.clone(), opt0.clone());
        flat.step(&mut p, &g);
        flat.step(&mut p, &g);
        let alone = bits(&Mlp::from_params(net0.sizes(), p).unwrap(), &flat);
        let by_rows = || {
            let (mut net, mut opt) = (net0.clone(), opt0.clone());
            opt.step_layers(&mut net, &g);
            opt.step_layers(&mut net, &g);
            bits(&net, &opt)
        };
        assert_eq!(by_rows(), alone, "one thread");
        crate::compute::same_bits_on_2_to_4_threads("Adam by layer rows", &alone, by_rows);
    }

    #[test]
    fn adam_fits_a_linear_map() {
        let mut rng = rng_from_seed(5);
        let net0 = Mlp::new(&[2, 1], &mut rng);
        let mut net = net0.clone();
        let mut opt = Adam::new(0.05, net.params.len());
        let mut ws = Workspace::default();
        let mut grad = vec![0.0; net.params.len()];
        let x = [0.0, 1.0, 1.0, 0.0, 1.0, 1.0, 0.5, 0.2];
        let t: Vec<f32> = x.chunks(2).map(|p| 2.0 * p[0] - p[1] + 0.5).collect();
        for _ in 0..2000 {
            let y = net.forward(&x, 4, &mut ws).to_vec();
            let d: Vec<f32> = y.iter().zip(&t).map(|(a, b)| a - b).collect();
            net.backward(&x, 4, &d, &mut ws, &mut grad);
            opt.step(&mut net.params, &grad);
        }
        assert!(loss_of(&net, &x, 4, &t, Loss::Mse) < 1e-4);
        assert!(loss_of(&net0, &x, 4, &t, Loss::Mse) > 0.1);
    }
}
