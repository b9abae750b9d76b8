//! f32 products that read their operands where they lie, bit-identical to matrixmultiply.
//!
//! `matrixmultiply::sgemm` copies ("packs") both operands into panels at every call. The
//! learners' products are thin (32 to 256 rows) against wide weights (up to 7200 × 324), so
//! at LF's sizes the copies were a sixth of an ARL stage (perf, 2026-12-15). Here the
//! weight operand B is read in place, either row-major or in a panel layout that its owner
//! keeps up to date ([`Gmm`](super::Gmm) stores its score weights so), and A is broadcast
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
//! **Threads.** A stage with cores to spare ([`super::threads`]) splits a product's columns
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

use super::threads::{Shared, split_items};

/// Rows of k summed per block before the block's sum is added to C (matrixmultiply's
/// `S_KC`): it fixes the rounding, so it is not a tuning knob.
pub const KC: usize = 256;

/// Rows of C per register tile.
const MR: usize = 12;

/// Columns per panel of a [`Cols::Panels`] operand (one AVX-512 register of f32).
pub const PANEL: usize = 16;

/// Where B's element (k, j) lies in its slice.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cols {
    /// Row-major with `ld` values per row: `b[k * ld + j]`.
    RowMajor {
        /// Values per row.
        ld: usize,
    },
    /// Panels of [`PANEL`] columns, each k rows of 16 values, panel after panel:
    /// `b[(j / 16) * 16 * k_rows + k * 16 + j % 16]`, with `k_rows` the product's inner
    /// dimension. The last panel is padded to 16 columns.
    Panels,
}

impl Cols {
    /// (row stride, panel stride) of B for an inner dimension of `k` rows.
    fn strides(self, k: usize) -> (usize, usize) {
        match self {
            Cols::RowMajor { ld } => (ld, PANEL),
            Cols::Panels => (PANEL, PANEL * k),
        }
    }

    /// The shortest slice that holds a k × n operand in this layout.
    fn len(self, k: usize, n: usize) -> usize {
        match self {
            Cols::RowMajor { ld } if k > 0 && n > 0 => (k - 1) * ld + n,
            Cols::RowMajor { .. } => 0,
            Cols::Panels => n.div_ceil(PANEL) * PANEL * k,
        }
    }
}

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
    super::nn::count_flops(2 * m * k * n);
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

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{KC, PANEL};
    use std::arch::x86_64::*;

    /// Rows of C per tile: 6 rows × 2 registers of 8 columns (one panel) of accumulators,
    /// two registers of B and one broadcast of A fit in the 16 YMM registers.
    const ROWS: usize = 6;

    /// [`super::product`] for a B in [`super::Cols::Panels`]: every element the chain of
    /// FMAs from 0 over each block of [`KC`], in k order, added to C block by block, as
    /// the AVX-512 kernel and matrixmultiply compute it.
    ///
    /// # Safety
    /// The CPU has AVX2 and FMA; the caller checked the shapes, and nothing else accesses
    /// C's m × n meanwhile. B's last panel is padded to 16 columns, so its loads stay inside
    /// B; only C's n columns are read and written.
    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn panels(m: usize, k: usize, n: usize, a: &[f32], rsa: usize, csa: usize, b: &[f32], beta: f32, c: *mut f32, ldc: usize) {
        let (a, b) = (a.as_ptr(), b.as_ptr());
        for k0 in (0..k).step_by(KC) {
            let kc = KC.min(k - k0);
            let replace = k0 == 0 && beta == 0.0;
            for j0 in (0..n).step_by(PANEL) {
                let width = PANEL.min(n - j0);
                // SAFETY: panel j0 / 16 at row k0, inside the checked B.
                let bp = unsafe { b.add(j0 / PANEL * PANEL * k + k0 * PANEL) };
                for i0 in (0..m).step_by(ROWS) {
                    // SAFETY: rows i0.. < m and columns k0.. < k of the checked A; C's tile
                    // at (i0, j0) inside its m × n.
                    let t = Tile { a: unsafe { a.add(i0 * rsa + k0 * csa) }, rsa, csa, b: bp, kc, replace, width, c: unsafe { c.add(i0 * ldc + j0) }, ldc };
                    unsafe {
                        match ROWS.min(m - i0) {
                            6 => t.run::<6>(),
                            5 => t.run::<5>(),
                            4 => t.run::<4>(),
                            3 => t.run::<3>(),
                            2 => t.run::<2>(),
                            _ => t.run::<1>(),
                        }
                    }
                }
            }
        }
    }

    /// Blocks of 8 × 8 of [`super::to_panel`], transposed in registers; returns the columns
    /// done (n rounded down to 8), the caller does the rest.
    ///
    /// # Safety
    /// The CPU has AVX2; `rows` and `panel` hold 16 × n values.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn to_panel(rows: &[f32], n: usize, panel: &mut [f32]) -> usize {
        let (src, dst) = (rows.as_ptr(), panel.as_mut_ptr());
        let done = n / 8 * 8;
        for e0 in (0..done).step_by(8) {
            for half in 0..2 {
                // SAFETY: rows 8·half + i < 16 at columns e0..e0 + 8 ≤ n.
                let r: [__m256; 8] = std::array::from_fn(|i| unsafe { _mm256_loadu_ps(src.add((half * 8 + i) * n + e0)) });
                // Per 128-bit lane q: t[2p] holds columns 4q, 4q + 1 of rows 2p, 2p + 1
                // interleaved, t[2p + 1] columns 4q + 2, 4q + 3.
                let t: [__m256; 8] = std::array::from_fn(|i| {
                    let (p, hi) = (i / 2 * 2, i % 2 == 1);
                    if hi { _mm256_unpackhi_ps(r[p], r[p + 1]) } else { _mm256_unpacklo_ps(r[p], r[p + 1]) }
                });
                // s[w] (w < 4): column 4q + w of rows 0..4 in lane q; s[4 + w] of rows 4..8.
                let s: [__m256; 8] = std::array::from_fn(|i| {
                    let (g, w) = (i / 4 * 4, i % 4);
                    let (a, b) = (t[g + w / 2], t[g + 2 + w / 2]);
                    if w % 2 == 0 { _mm256_shuffle_ps::<0x44>(a, b) } else { _mm256_shuffle_ps::<0xee>(a, b) }
                });
                for w in 0..4 {
                    // Columns w (low lanes) and 4 + w (high lanes) of the 8 rows.
                    let (low, high) = (_mm256_permute2f128_ps::<0x20>(s[w], s[4 + w]), _mm256_permute2f128_ps::<0x31>(s[w], s[4 + w]));
                    // SAFETY: columns e0 + w, e0 + 4 + w < n of the panel, rows 8·half..+8.
                    unsafe {
                        _mm256_storeu_ps(dst.add((e0 + w) * PANEL + half * 8), low);
                        _mm256_storeu_ps(dst.add((e0 + 4 + w) * PANEL + half * 8), high);
                    }
                }
            }
        }
        done
    }

    /// One tile of C: up to [`ROWS`] rows × one panel, over one block of k.
    struct Tile {
        a: *const f32,
        rsa: usize,
        csa: usize,
        b: *const f32,
        kc: usize,
        replace: bool,
        width: usize,
        c: *mut f32,
        ldc: usize,
    }

    impl Tile {
        #[target_feature(enable = "avx2,fma")]
        #[inline]
        unsafe fn run<const R: usize>(&self) {
            let mut acc = [[_mm256_setzero_ps(); 2]; R];
            let (mut a, mut b) = (self.a, self.b);
            for _ in 0..self.kc {
                // SAFETY: one row of the panel (16 values, padded) and R values of A's
                // column, inside the operands.
                unsafe {
                    let bv = [_mm256_loadu_ps(b), _mm256_loadu_ps(b.add(8))];
                    for (r, acc_r) in acc.iter_mut().enumerate() {
                        let av = _mm256_set1_ps(*a.add(r * self.rsa));
                        acc_r[0] = _mm256_fmadd_ps(av, bv[0], acc_r[0]);
                        acc_r[1] = _mm256_fmadd_ps(av, bv[1], acc_r[1]);
                    }
                    a = a.add(self.csa);
                    b = b.add(PANEL);
                }
            }
            for (r, acc_r) in acc.iter().enumerate() {
                let mut sums = [0.0f32; PANEL];
                // SAFETY: a local array of 16 values.
                unsafe {
                    _mm256_storeu_ps(sums.as_mut_ptr(), acc_r[0]);
                    _mm256_storeu_ps(sums.as_mut_ptr().add(8), acc_r[1]);
                }
                // SAFETY: row r < R of C's tile, its first `width` columns.
                let row = unsafe { std::slice::from_raw_parts_mut(self.c.add(r * self.ldc), self.width) };
                for (out, sum) in row.iter_mut().zip(sums) {
                    *out = if self.replace { sum } else { *out + sum };
                }
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{Cols, KC, MR, PANEL};
    use std::arch::x86_64::*;

    /// See [`super::product`]; the caller checked the shapes and the CPU, and nothing else
    /// accesses C's m × n meanwhile.
    #[target_feature(enable = "avx512f")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn product(m: usize, k: usize, n: usize, a: &[f32], rsa: usize, csa: usize, b: &[f32], cols: Cols, beta: f32, c: *mut f32, ldc: usize) {
        let (rsb, psb) = cols.strides(k);
        let (a, b) = (a.as_ptr(), b.as_ptr());
        // A row-major B whose rows lie far apart (the GMM gradient's [X | X²], 28.8 KB per
        // row on LF) makes every step of k touch another page: when enough row tiles share
        // a stripe, it is first copied into two contiguous panels, which L1 then serves.
        // Copying moves no value, so the bits are the same.
        let copy_stripes = matches!(cols, Cols::RowMajor { .. }) && m >= 4 * MR;
        let mut stripe = Stripe([0.0; 2 * KC * PANEL]);
        // A's rows far apart too (the scores' [X | X²]: 12 pages per step of k): when B has
        // several stripes, each block of A is first copied tile by tile, k-major, so that
        // the broadcasts read one stream.
        let copy_a = csa == 1 && rsa > 64 && n > 2 * PANEL;
        let mut a_block = if copy_a { A_BLOCK.take() } else { Vec::new() };
        a_block.resize(if copy_a { m.div_ceil(MR) * MR * KC } else { 0 }, 0.0);
        // Blocks of k outermost: a tile adds its block's sums to C, so C holds the running
        // total between blocks exactly as matrixmultiply's does. Within a block, B's 256 ×
        // 32 stripe is read from L1 by every row tile.
        for k0 in (0..k).step_by(KC) {
            let kc = KC.min(k - k0);
            let replace = k0 == 0 && beta == 0.0;
            if copy_a {
                for (t, tile) in a_block.chunks_exact_mut(MR * KC).enumerate() {
                    for r in 0..MR.min(m - t * MR) {
                        // SAFETY: row t·MR + r < m, columns k0..k0 + kc ≤ k of the checked A.
                        let row = unsafe { std::slice::from_raw_parts(a.add((t * MR + r) * rsa + k0), kc) };
                        for (kk, v) in row.iter().enumerate() {
                            tile[kk * MR + r] = *v;
                        }
                    }
                }
            }
            for j0 in (0..n).step_by(2 * PANEL) {
                let cols_left = n - j0;
                let mask = |from: usize| -> __mmask16 {
                    let w = cols_left.saturating_sub(from).min(PANEL);
                    if w == PANEL { 0xffff } else { (1u16 << w) - 1 }
                };
                let (m0, m1) = (mask(0), mask(PANEL));
                let panel = |p: usize| (j0 / PANEL + p) * psb + k0 * rsb;
                // SAFETY (all pointer offsets below): inside the slices the caller checked.
                let (mut b0, mut b1) = unsafe { (b.add(panel(0)), if m1 != 0 { b.add(panel(1)) } else { b.add(panel(0)) }) };
                let mut rsb = rsb;
                if copy_stripes {
                    let (s0, s1) = stripe.0.split_at_mut(KC * PANEL);
                    for kk in 0..kc {
                        unsafe {
                            _mm512_storeu_ps(s0.as_mut_ptr().add(kk * PANEL), _mm512_maskz_loadu_ps(m0, b0.add(kk * rsb)));
                            _mm512_storeu_ps(s1.as_mut_ptr().add(kk * PANEL), _mm512_maskz_loadu_ps(m1, b1.add(kk * rsb)));
                        }
                    }
                    (b0, b1, rsb) = (s0.as_ptr(), s1.as_ptr(), PANEL);
                }
                for i0 in (0..m).step_by(MR) {
                    let rows = MR.min(m - i0);
                    let (ta, trsa, tcsa) = if copy_a { (unsafe { a_block.as_ptr().add(i0 * KC) }, 1, MR) } else { (unsafe { a.add(i0 * rsa + k0 * csa) }, rsa, csa) };
                    let t = Tile { a: ta, rsa: trsa, csa: tcsa, b0, b1, rsb, m0, m1, kc, replace, c: unsafe { c.add(i0 * ldc + j0) }, ldc };
                    unsafe {
                        if m1 != 0 { t.run_rows::<2>(rows) } else { t.run_rows::<1>(rows) }
                    }
                }
            }
        }
        if copy_a {
            A_BLOCK.set(a_block);
        }
    }

    thread_local! {
        /// The copied block of A, kept between products so that its pages stay mapped.
        static A_BLOCK: std::cell::Cell<Vec<f32>> = const { std::cell::Cell::new(Vec::new()) };
    }

    /// Blocks of 16 × 16 of [`super::to_panel`]; the caller does the last n mod 16 columns.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn to_panel(rows: &[f32], n: usize, panel: &mut [f32]) {
        let (src, dst) = (rows.as_ptr(), panel.as_mut_ptr());
        let (lo, hi) = (|a: __m512, b: __m512| _mm512_unpacklo_ps(a, b), |a: __m512, b: __m512| _mm512_unpackhi_ps(a, b));
        let (lo2, hi2) = (
            |a: __m512, b: __m512| _mm512_castpd_ps(_mm512_unpacklo_pd(_mm512_castps_pd(a), _mm512_castps_pd(b))),
            |a: __m512, b: __m512| _mm512_castpd_ps(_mm512_unpackhi_pd(_mm512_castps_pd(a), _mm512_castps_pd(b))),
        );
        for e0 in (0..n / PANEL * PANEL).step_by(PANEL) {
            // SAFETY: rows c < 16 at columns e0..e0 + 16 ≤ n, inside the checked slices.
            let r: [__m512; 16] = std::array::from_fn(|c| unsafe { _mm512_loadu_ps(src.add(c * n + e0)) });
            // 32-bit interleave of row pairs, then 64-bit of pair pairs: per 128-bit lane q,
            // u[4g + i] holds column 4q + i of rows 4g..4g + 4.
            let t: [__m512; 16] = std::array::from_fn(|i| if i % 2 == 0 { lo(r[i], r[i + 1]) } else { hi(r[i - 1], r[i]) });
            let u: [__m512; 16] = std::array::from_fn(|i| {
                let (g, w) = (i / 4 * 4, i % 4);
                let (a, b) = (t[g + w / 2], t[g + 2 + w / 2]);
                if w % 2 == 0 { lo2(a, b) } else { hi2(a, b) }
            });
            // 128-bit lanes: v[i] (i < 4) holds columns i and i + 8 of rows 0..8, v[4 + i]
            // columns 4 + i and 12 + i; v[8..] the same of rows 8..16.
            let v: [__m512; 16] = std::array::from_fn(|i| {
                let (half, w) = (i / 8, i % 8);
                let (a, b) = (u[8 * half + w % 4], u[8 * half + 4 + w % 4]);
                if w < 4 { _mm512_shuffle_f32x4::<0x88>(a, b) } else { _mm512_shuffle_f32x4::<0xdd>(a, b) }
            });
            for col in 0..8 {
                // Column col of all 16 rows from the even lanes of v[col] and v[8 + col],
                // column col + 8 from their odd lanes.
                let (a, b) = (v[col], v[8 + col]);
                let (first, second) = (_mm512_shuffle_f32x4::<0x88>(a, b), _mm512_shuffle_f32x4::<0xdd>(a, b));
                // SAFETY: columns e0 + col and e0 + col + 8 < n, inside the checked panel.
                unsafe {
                    _mm512_storeu_ps(dst.add((e0 + col) * PANEL), first);
                    _mm512_storeu_ps(dst.add((e0 + col + 8) * PANEL), second);
                }
            }
        }
    }

    /// Two panels of one block of k, aligned to cache lines.
    #[repr(align(64))]
    struct Stripe([f32; 2 * KC * PANEL]);

    /// One tile of C: `ROWS` rows × `NV` registers of 16 columns, over one block of k.
    struct Tile {
        a: *const f32,
        rsa: usize,
        csa: usize,
        b0: *const f32,
        b1: *const f32,
        rsb: usize,
        m0: __mmask16,
        m1: __mmask16,
        kc: usize,
        replace: bool,
        c: *mut f32,
        ldc: usize,
    }

    impl Tile {
        #[target_feature(enable = "avx512f")]
        unsafe fn run_rows<const NV: usize>(&self, rows: usize) {
            unsafe {
                match rows {
                    12 => self.run::<12, NV>(),
                    11 => self.run::<11, NV>(),
                    10 => self.run::<10, NV>(),
                    9 => self.run::<9, NV>(),
                    8 => self.run::<8, NV>(),
                    7 => self.run::<7, NV>(),
                    6 => self.run::<6, NV>(),
                    5 => self.run::<5, NV>(),
                    4 => self.run::<4, NV>(),
                    3 => self.run::<3, NV>(),
                    2 => self.run::<2, NV>(),
                    _ => self.run::<1, NV>(),
                }
            }
        }

        #[target_feature(enable = "avx512f")]
        #[inline]
        unsafe fn run<const ROWS: usize, const NV: usize>(&self) {
            let mut acc = [[_mm512_setzero_ps(); NV]; ROWS];
            let (mut a, mut b0, mut b1) = (self.a, self.b0, self.b1);
            for _ in 0..self.kc {
                // SAFETY: the masked loads touch only the columns inside B; every pointer
                // stays inside the operands (checked by `product`).
                unsafe {
                    let bv = [_mm512_maskz_loadu_ps(self.m0, b0), _mm512_maskz_loadu_ps(self.m1, b1)];
                    for (r, acc_r) in acc.iter_mut().enumerate() {
                        let av = _mm512_set1_ps(*a.add(r * self.rsa));
                        for v in 0..NV {
                            acc_r[v] = _mm512_fmadd_ps(av, bv[v], acc_r[v]);
                        }
                    }
                    a = a.add(self.csa);
                    b0 = b0.add(self.rsb);
                    b1 = b1.add(self.rsb);
                }
            }
            let masks = [self.m0, self.m1];
            for (r, acc_r) in acc.iter().enumerate() {
                for v in 0..NV {
                    // SAFETY: row r < ROWS of C's tile; the masks keep to its n columns.
                    unsafe {
                        let p = self.c.add(r * self.ldc + v * PANEL);
                        let out = if self.replace { acc_r[v] } else { _mm512_add_ps(_mm512_maskz_loadu_ps(masks[v], p), acc_r[v]) };
                        _mm512_mask_storeu_ps(p, masks[v], out);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::rng_from_seed;
    use rand::Rng;

    /// matrixmultiply's product of the same operands (B row-major).
    fn reference(m: usize, k: usize, n: usize, a: &[f32], rsa: usize, csa: usize, b: &[f32], beta: f32, c: &mut [f32]) {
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
                        unsafe { scalar(m, k, n, &a, rsa, csa, &panels, Cols::Panels, beta, got.as_mut_ptr(), n) };
                        assert_eq!(bits(&got), bits(&want), "scalar, {m}×{k}×{n}, Aᵀ {transposed_a}, β {beta}");
                    }
                    // The AVX2 kernel, which `product` takes only where AVX-512 is missing.
                    #[cfg(target_arch = "x86_64")]
                    if std::arch::is_x86_feature_detected!("avx2") && has_fma() {
                        let mut got = c0.clone();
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
        use crate::learn::threads::{Cores, StageThreads};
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
                    crate::learn::nn::gemm(m, k, n, 1.0, &a, ta, &b, tb, beta, &mut c);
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
