//! f32 products that read their operands where they lie, bit-identical to matrixmultiply.
//!
//! `matrixmultiply::sgemm` copies ("packs") both operands into panels at every call. The
//! learners' products are thin (32 to 256 rows) against wide weights (up to 7200 × 324), so
//! at LF's sizes the copies were a sixth of an ARL stage (perf, 2026-12-15). Here the
//! weight operand B is read in place, either row-major or in a panel layout that its owner
//! keeps up to date ([`Gmm`](crate::learn::Gmm) stores its score weights so), and A is broadcast
//! element by element from wherever it lies.
//!
//! **Same bits.** Every output element is computed as matrixmultiply's FMA kernels compute
//! it, whatever the blocking: k is cut at multiples of [`KC`] (256, its `S_KC`); within a
//! block the products are summed by a chain of fused multiply-adds from 0 in k order; the
//! block's sum is then added to C (the first block replaces C when β = 0). With α = 1 and
//! β ∈ {0, 1}, the only values the learners use, matrixmultiply's masked and unmasked
//! kernels give exactly that (its masked path rounds α·AB before adding, which is exact for
//! α = 1). So results, checkpoints and cached stages did not move when this replaced it;
//! `tests` check the bits against matrixmultiply itself.
//!
//! **Threads.** A stage with cores to spare ([`super::cores`]) splits a product's columns
//! into blocks of [`COLUMN_BLOCK`]; each run of blocks is the same product on fewer
//! columns, so the bits are those of one thread.
//!
//! The kernel holds a tile of [`MR`] rows × 32 columns of C in 24 AVX-512 registers and
//! streams B's block of 256 rows once per tile from L1. Without AVX-512 the same products
//! go to matrixmultiply (row-major B) or, for panel B, to an AVX2 kernel of 6 rows × one
//! panel (12 of the 16 YMM registers), or, without AVX2 and FMA, to a scalar loop of
//! `mul_add` in the same order; all give the same bits on any CPU with FMA. (The scalar loop
//! calls `fmaf` for every element: on an AVX2 machine without AVX-512 it made an ARL stage
//! about 20× slower, 2026-12-21.)

use super::counters::count_flops;
use super::panel::{Cols, KC, PANEL};
use super::split::{Shared, split_items};

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;


/// C (m×n, row-major with `ldc` values per row) ← A·B + β·C, for β ∈ {0, 1}; A's element
/// (i, k) is `a[i * rsa + k * csa]`, B's lies as `cols` says.
///
/// Panics (a programming error, never user input) on another β or a slice shorter than its
/// shape.
#[allow(clippy::too_many_arguments)]
pub fn product(m: usize, k: usize, n: usize, a: &[f32], rsa: usize, csa: usize, b: &[f32], cols: Cols, beta: f32, c: &mut [f32], ldc: usize) {
    product_around(m, k, n, a, rsa, csa, b, cols, beta, c, ldc, &|_| {}, &|_| {});
}

/// [`product`], with `before` called on each run's columns of C just before their product
/// and `after` just after, on the thread that computes them (a layer's bias and activation:
/// see [`ColumnsOfC`]).
#[allow(clippy::too_many_arguments)]
pub(crate) fn product_around(
    m: usize, k: usize, n: usize, a: &[f32], rsa: usize, csa: usize, b: &[f32], cols: Cols, beta: f32, c: &mut [f32], ldc: usize,
    before: &(dyn Fn(&mut ColumnsOfC) + Sync), after: &(dyn Fn(&mut ColumnsOfC) + Sync),
) {
    assert!(beta == 0.0 || beta == 1.0, "product: β = {beta}, only 0 and 1 are supported");
    if m == 0 || n == 0 {
        return;
    }
    assert!(k == 0 || a.len() > (m - 1) * rsa + (k - 1) * csa, "product: A too short");
    assert!(b.len() >= cols.len(k, n), "product: B too short");
    assert!(ldc >= n && c.len() >= (m - 1) * ldc + n, "product: C too short");
    if k == 0 {
        // SAFETY: all n columns of the checked C, on this thread alone.
        before(&mut unsafe { ColumnsOfC::new(c.as_mut_ptr(), ldc, m, 0..n) });
        if beta == 0.0 {
            for row in c.chunks_mut(ldc).take(m) {
                row[..n].fill(0.0);
            }
        }
        // SAFETY: as above.
        after(&mut unsafe { ColumnsOfC::new(c.as_mut_ptr(), ldc, m, 0..n) });
        return;
    }
    count_flops(2 * m * k * n);
    let c = Shared(c.as_mut_ptr());
    split_items(n, COLUMN_BLOCK, min_column_blocks(m, k), |run| {
        let (j0, j1) = (run.start, run.end);
        let b_at = match cols {
            Cols::RowMajor { .. } => j0,
            Cols::Panels => j0 / PANEL * PANEL * k,
        };
        // SAFETY: columns j0..j1 < n of C's m rows, inside the checked slice; no other run
        // of blocks touches them.
        let mut own = unsafe { ColumnsOfC::new(c.get(), ldc, m, j0..j1) };
        before(&mut own);
        // SAFETY: as above.
        unsafe { product_columns(m, k, j1 - j0, a, rsa, csa, &b[b_at..], cols, beta, c.get().add(j0), ldc) }
        after(&mut own);
    });
}

/// The columns of C that one run of a split product writes (all of C on one thread), for
/// the work its caller does on them just before and after the product
/// ([`product_around`], `nn::gemm_around`): done there, on the thread that computes the
/// columns, it neither waits on the stage's thread outside the pass nor moves the columns
/// between the cores' caches (a DQN layer's bias and ReLU, its backward mask).
pub(crate) struct ColumnsOfC {
    c: *mut f32,
    ldc: usize,
    m: usize,
    cols: std::ops::Range<usize>,
}

impl ColumnsOfC {
    /// Columns `cols` of the m rows of C at `c` (`ldc` values apart).
    ///
    /// # Safety
    /// The m rows hold the columns, and nothing else touches them while the value lives.
    pub(crate) unsafe fn new(c: *mut f32, ldc: usize, m: usize, cols: std::ops::Range<usize>) -> ColumnsOfC {
        ColumnsOfC { c, ldc, m, cols }
    }

    /// The columns, as indices into C's rows.
    pub fn cols(&self) -> std::ops::Range<usize> {
        self.cols.clone()
    }

    /// C's rows.
    pub fn rows(&self) -> usize {
        self.m
    }

    /// Every row's values in these columns set to `values`' same columns (a layer's bias,
    /// the GMM's constants: one value per column of C).
    pub fn fill_rows(&mut self, values: &[f32]) {
        let cols = self.cols();
        for r in 0..self.rows() {
            self.row(r).copy_from_slice(&values[cols.clone()]);
        }
    }

    /// Row `i`'s values in these columns.
    pub fn row(&mut self, i: usize) -> &mut [f32] {
        assert!(i < self.m, "ColumnsOfC::row: row {i} of {}", self.m);
        // SAFETY: the constructor's contract; the slice borrows `self`, so no two overlap.
        unsafe { std::slice::from_raw_parts_mut(self.c.add(i * self.ldc + self.cols.start), self.cols.len()) }
    }
}

/// Columns of C per block of a threaded product: the AVX-512 kernel's 32-column tile. An
/// element's bits depend on its row of A, its column of B and the blocks of k only, so
/// splitting the columns anywhere leaves them alone (`tests`). Blocks of 64 cut ARL's
/// K = 324 columns (scores, smoothing) into runs of 192 and 132 on 2 threads, so the pass
/// waited for the longer run (84 % of an even split); blocks of 32 give 160 and 164.
pub const COLUMN_BLOCK: usize = 32;

/// Floating-point operations that one thread's run of a split pass must at least have to
/// pay for a helper's joining it (about 5 µs of products). With helpers that spin between
/// passes (`threads::SPIN`) a join costs a lock and a few atomics, not a wake-up: 2¹⁹ made
/// an LF DDQN step 1.60× faster on 2 cores where 2²¹ gave 1.32×, and changed no PO step
/// (`cargo bench --bench step_threads`).
pub(crate) const MIN_SPLIT_FLOPS: usize = 1 << 19;

/// Blocks a thread's run of a split pass needs when one block takes about as long as
/// `flop_times` FLOPs of products: enough for [`MIN_SPLIT_FLOPS`].
pub(crate) fn min_blocks_costing(flop_times: usize) -> usize {
    MIN_SPLIT_FLOPS.div_ceil(flop_times.max(1))
}

/// [`min_blocks_costing`] for a pass that writes `values` values per block, each copied or
/// decoded in wide registers: about 16 FLOP-times a value.
pub(crate) fn min_blocks_writing(values: usize) -> usize {
    min_blocks_costing(16 * values)
}

/// Blocks of [`COLUMN_BLOCK`] columns per thread for an m × k product.
pub(crate) fn min_column_blocks(m: usize, k: usize) -> usize {
    min_blocks_costing(2 * m * k * COLUMN_BLOCK)
}

/// [`product`] of n columns into C at `c`, on this thread.
///
/// # Safety
/// `c` holds m rows of n values `ldc` apart that nothing else accesses meanwhile; the
/// slices hold their shapes.
#[allow(clippy::too_many_arguments)]
unsafe fn product_columns(m: usize, k: usize, n: usize, a: &[f32], rsa: usize, csa: usize, b: &[f32], cols: Cols, beta: f32, c: *mut f32, ldc: usize) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU has AVX-512F, and the caller checked the shapes.
        unsafe { avx512::product(m, k, n, a, rsa, csa, b, cols, beta, c, ldc) };
        return;
    }
    match cols {
        Cols::RowMajor { ld } => {
            // SAFETY: the caller checked the slices against the shapes and strides.
            unsafe {
                matrixmultiply::sgemm(
                    m, k, n, 1.0, a.as_ptr(), rsa as isize, csa as isize, b.as_ptr(), ld as isize, 1, beta,
                    c, ldc as isize, 1,
                )
            }
        }
        Cols::Panels => {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU has AVX2 and FMA, and the caller checked the shapes.
                unsafe { avx2::panels(m, k, n, a, rsa, csa, b, beta, c, ldc) };
                return;
            }
            // SAFETY: as for this function.
            unsafe { scalar(m, k, n, a, rsa, csa, b, cols, beta, c, ldc) }
        }
    }
}

/// Writes 16 rows of `n` values (`rows`, row-major, 16 × n) into one panel (`panel`,
/// n × 16): `panel[e * 16 + c] = rows[c * n + e]`, the layout [`Cols::Panels`] reads.
/// Blocks of 16 × 16 are transposed in registers: value by value, this was three quarters of
/// the GMM's pass over its K × D parameters.
pub fn to_panel(rows: &[f32], n: usize, panel: &mut [f32]) {
    assert!(rows.len() >= PANEL * n && panel.len() >= PANEL * n, "to_panel: slices too short");
    #[allow(unused_mut)]
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU has AVX-512F; the lengths were checked.
        unsafe { avx512::to_panel(rows, n, panel) };
        done = n / PANEL * PANEL;
    } else if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2; the lengths were checked.
        done = unsafe { avx2::to_panel(rows, n, panel) };
    }
    to_panel_from(rows, n, panel, done);
}

/// [`to_panel`]'s columns `from..n`, value by value.
fn to_panel_from(rows: &[f32], n: usize, panel: &mut [f32], from: usize) {
    for e in from..n {
        for c in 0..PANEL {
            panel[e * PANEL + c] = rows[c * n + e];
        }
    }
}

/// The reference order of every element, one at a time (`mul_add` is a fused multiply-add).
///
/// # Safety
/// As for [`product_columns`].
#[allow(clippy::too_many_arguments)]
unsafe fn scalar(m: usize, k: usize, n: usize, a: &[f32], rsa: usize, csa: usize, b: &[f32], cols: Cols, beta: f32, c: *mut f32, ldc: usize) {
    let (rsb, psb) = cols.strides(k);
    for i in 0..m {
        for j in 0..n {
            let bj = (j / PANEL) * psb + j % PANEL;
            // SAFETY: (i, j) is inside C's m × n (the caller's contract).
            let c = unsafe { &mut *c.add(i * ldc + j) };
            let mut out = *c;
            for k0 in (0..k).step_by(KC) {
                let mut acc = 0.0f32;
                for kk in k0..(k0 + KC).min(k) {
                    acc = a[i * rsa + kk * csa].mul_add(b[bj + kk * rsb], acc);
                }
                out = if k0 == 0 && beta == 0.0 { acc } else { out + acc };
            }
            *c = out;
        }
    }
}


#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::rng_from_seed;
    use rand::Rng;

    /// matrixmultiply's product of the same operands (B row-major).
    #[allow(clippy::too_many_arguments)]
    fn reference(m: usize, k: usize, n: usize, a: &[f32], rsa: usize, csa: usize, b: &[f32], beta: f32, c: &mut [f32]) {
        // SAFETY: the callers size a, b and c for m × k, k × n and m × n with these strides.
        unsafe {
            matrixmultiply::sgemm(m, k, n, 1.0, a.as_ptr(), rsa as isize, csa as isize, b.as_ptr(), n as isize, 1, beta, c.as_mut_ptr(), n as isize, 1);
        }
    }

    /// B (k×n, row-major) in the panel layout.
    fn to_panels(b: &[f32], k: usize, n: usize) -> Vec<f32> {
        let mut p = vec![0.0; n.div_ceil(PANEL) * PANEL * k];
        for kk in 0..k {
            for j in 0..n {
                p[(j / PANEL) * PANEL * k + kk * PANEL + j % PANEL] = b[kk * n + j];
            }
        }
        p
    }

    fn has_fma() -> bool {
        #[cfg(target_arch = "x86_64")]
        return std::arch::is_x86_feature_detected!("fma");
        #[cfg(not(target_arch = "x86_64"))]
        return true;
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// Shapes around every edge (rows around 12, columns around 16 and 32, k around 256,
    /// transposed and plain A, both β) give matrixmultiply's bits, in both layouts of B
    /// and through the scalar fallback and the AVX2 kernel.
    #[test]
    fn products_give_the_bits_of_matrixmultiply() {
        let mut rng = rng_from_seed(5);
        let shapes = [(1, 1, 1), (3, 5, 4), (12, 256, 32), (13, 257, 33), (25, 700, 17), (64, 1200, 40), (7, 513, 324), (40, 32, 5), (11, 255, 16)];
        for &(m, k, n) in &shapes {
            for transposed_a in [false, true] {
                for beta in [0.0, 1.0] {
                    let a: Vec<f32> = (0..m * k).map(|_| rng.random_range(-1.0..1.0)).collect();
                    let b: Vec<f32> = (0..k * n).map(|_| rng.random_range(-1.0..1.0)).collect();
                    let c0: Vec<f32> = (0..m * n).map(|_| rng.random_range(-1.0..1.0)).collect();
                    let (rsa, csa) = if transposed_a { (1, m) } else { (k, 1) };
                    let mut want = c0.clone();
                    reference(m, k, n, &a, rsa, csa, &b, beta, &mut want);
                    let mut got = c0.clone();
                    product(m, k, n, &a, rsa, csa, &b, Cols::RowMajor { ld: n }, beta, &mut got, n);
                    assert_eq!(bits(&got), bits(&want), "row-major B, {m}×{k}×{n}, Aᵀ {transposed_a}, β {beta}");
                    let panels = to_panels(&b, k, n);
                    let mut got = c0.clone();
                    product(m, k, n, &a, rsa, csa, &panels, Cols::Panels, beta, &mut got, n);
                    assert_eq!(bits(&got), bits(&want), "panel B, {m}×{k}×{n}, Aᵀ {transposed_a}, β {beta}");
                    // matrixmultiply fuses multiply and add only where the CPU can.
                    if has_fma() {
                        let mut got = c0.clone();
                        // SAFETY: `got` holds m × n values, the operands their shapes in these layouts.
                        unsafe { scalar(m, k, n, &a, rsa, csa, &panels, Cols::Panels, beta, got.as_mut_ptr(), n) };
                        assert_eq!(bits(&got), bits(&want), "scalar, {m}×{k}×{n}, Aᵀ {transposed_a}, β {beta}");
                    }
                    // The AVX2 kernel, which `product` takes only where AVX-512 is missing.
                    #[cfg(target_arch = "x86_64")]
                    if std::arch::is_x86_feature_detected!("avx2") && has_fma() {
                        let mut got = c0.clone();
                        // SAFETY: the CPU has AVX2 and FMA (checked above); shapes as for `scalar`.
                        unsafe { avx2::panels(m, k, n, &a, rsa, csa, &panels, beta, got.as_mut_ptr(), n) };
                        assert_eq!(bits(&got), bits(&want), "AVX2 kernel, {m}×{k}×{n}, Aᵀ {transposed_a}, β {beta}");
                    }
                }
            }
        }
    }

    /// Products large enough to split give the same bits on 1 to 4 threads, in both
    /// layouts of B, through `product` and through `gemm`'s matrixmultiply path (a
    /// transposed B, a short k), as they do on the stage's thread alone.
    #[test]
    fn split_products_give_the_bits_of_one_thread() {
        use crate::compute::{Cores, StageThreads};
        let mut rng = rng_from_seed(7);
        let mut helped = 0;
        for &(m, k, n) in &[(32, 1200, 256), (64, 700, 330), (300, 32, 257), (32, 256, 1200)] {
            let a: Vec<f32> = (0..m * k).map(|_| rng.random_range(-1.0..1.0)).collect();
            let b: Vec<f32> = (0..k * n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let c0: Vec<f32> = (0..m * n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let panels = to_panels(&b, k, n);
            let run = |beta: f32| {
                let mut outs = Vec::new();
                let mut c = c0.clone();
                product(m, k, n, &a, k, 1, &b, Cols::RowMajor { ld: n }, beta, &mut c, n);
                outs.push(bits(&c));
                let mut c = c0.clone();
                product(m, k, n, &a, 1, m, &panels, Cols::Panels, beta, &mut c, n);
                outs.push(bits(&c));
                for (ta, tb) in [(false, true), (true, false)] {
                    let mut c = c0.clone();
                    crate::compute::gemm(m, k, n, 1.0, &a, ta, &b, tb, beta, &mut c);
                    outs.push(bits(&c));
                }
                outs
            };
            for beta in [0.0, 1.0] {
                let alone = run(beta);
                for threads in 2..=4 {
                    let cores = Cores::new(threads);
                    let stage = StageThreads::start(&cores, threads);
                    let got = stage.run(|| run(beta));
                    // A helper claims runs only once the OS schedules it; on a busy machine the
                    // stage's thread may compute every run itself, so helping is counted over
                    // all cases, not asserted per case.
                    helped += (stage.helped().helper_cpu_seconds > 0.0) as usize;
                    assert_eq!(got, alone, "{m}×{k}×{n}, β {beta}, {threads} threads");
                }
            }
        }
        assert!(helped > 0, "no case of 24 used a helper thread: the products were never split");
    }

    /// Rows go to the panel transposed, in the vector blocks and the scalar tail.
    #[test]
    fn rows_go_to_their_panel_transposed() {
        for n in [1, 15, 16, 17, 48, 53] {
            let rows: Vec<f32> = (0..PANEL * n).map(|i| i as f32).collect();
            let check = |panel: &[f32], path: &str| {
                for e in 0..n {
                    for c in 0..PANEL {
                        assert_eq!(panel[e * PANEL + c], rows[c * n + e], "{path}: n {n}, column {e}, row {c}");
                    }
                }
            };
            let mut panel = vec![-1.0; PANEL * n];
            to_panel(&rows, n, &mut panel);
            check(&panel, "to_panel");
            // The AVX2 blocks, which `to_panel` takes only where AVX-512 is missing.
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                let mut panel = vec![-1.0; PANEL * n];
                // SAFETY: the CPU has AVX2 (checked above); `panel` holds one panel of n rows.
                let done = unsafe { avx2::to_panel(&rows, n, &mut panel) };
                to_panel_from(&rows, n, &mut panel, done);
                check(&panel, "AVX2");
            }
        }
    }

    /// A product into the middle of a wider C leaves the columns beside it alone.
    #[test]
    fn a_product_writes_only_its_columns_of_c() {
        let mut rng = rng_from_seed(6);
        let (m, k, n, ldc) = (13, 300, 20, 37);
        let a: Vec<f32> = (0..m * k).map(|_| rng.random_range(-1.0..1.0)).collect();
        let b: Vec<f32> = (0..k * n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut c = vec![7.0f32; m * ldc];
        product(m, k, n, &a, k, 1, &b, Cols::RowMajor { ld: n }, 0.0, &mut c, ldc);
        for i in 0..m {
            assert!(c[i * ldc + n..(i + 1) * ldc].iter().all(|&v| v == 7.0), "row {i}");
            assert!(c[i * ldc..i * ldc + n].iter().all(|&v| v != 7.0), "row {i}");
        }
    }
}
