//! The AVX-512 kernels of [`super::product`](crate::compute::product): the product of a tile of
//! [`MR`] rows × 32 columns of C, and the transposition into panels.

use crate::compute::panel::{Cols, KC, MR, PANEL};
use std::arch::x86_64::*;

/// See [`super::product`].
///
/// # Safety
/// The CPU has AVX-512F; `a`, `b` (in layout `cols`) and C (m × n, `ldc` values per row from
/// `c`) hold their shapes (the caller checked them), and nothing else accesses C's m × n
/// meanwhile.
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
            // SAFETY: the stripe's two panels start inside B, which the caller checked.
            let (mut b0, mut b1) = unsafe { (b.add(panel(0)), if m1 != 0 { b.add(panel(1)) } else { b.add(panel(0)) }) };
            let mut rsb = rsb;
            if copy_stripes {
                let (s0, s1) = stripe.0.split_at_mut(KC * PANEL);
                for kk in 0..kc {
                    // SAFETY: kk < kc ≤ KC rows of the stripe's panels, and B's rows as above.
                    unsafe {
                        _mm512_storeu_ps(s0.as_mut_ptr().add(kk * PANEL), _mm512_maskz_loadu_ps(m0, b0.add(kk * rsb)));
                        _mm512_storeu_ps(s1.as_mut_ptr().add(kk * PANEL), _mm512_maskz_loadu_ps(m1, b1.add(kk * rsb)));
                    }
                }
                (b0, b1, rsb) = (s0.as_ptr(), s1.as_ptr(), PANEL);
            }
            for i0 in (0..m).step_by(MR) {
                let rows = MR.min(m - i0);
                // SAFETY: row tile i0 < m of A (or of its copied block) and of C, inside the
                // slices the caller checked.
                let (ta, trsa, tcsa) = if copy_a { (unsafe { a_block.as_ptr().add(i0 * KC) }, 1, MR) } else { (unsafe { a.add(i0 * rsa + k0 * csa) }, rsa, csa) };
                // SAFETY: as above, the tile's first element of C.
                let t = Tile { a: ta, rsa: trsa, csa: tcsa, b0, b1, rsb, m0, m1, kc, replace, c: unsafe { c.add(i0 * ldc + j0) }, ldc };
                // SAFETY: the tile's pointers lie inside the operands for its `rows` rows, kc
                // steps of k and its two masked panels; this function runs with AVX-512F.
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
///
/// # Safety
/// The CPU has AVX-512F; `rows` holds 16 rows of `n` values and `panel` 16 × n.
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
    /// The tile's product for `rows` (1..=MR) rows of C.
    ///
    /// # Safety
    /// The CPU has AVX-512F, and the tile's pointers are valid for `rows` rows (see [`Tile`]).
    #[target_feature(enable = "avx512f")]
    unsafe fn run_rows<const NV: usize>(&self, rows: usize) {
        // SAFETY: this function's own contract.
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

    /// The tile's product for ROWS rows of C, NV (1 or 2) masked panels of B.
    ///
    /// # Safety
    /// As for [`Tile::run_rows`] with `rows` = ROWS.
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
