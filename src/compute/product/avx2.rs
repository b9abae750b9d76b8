//! The AVX2 + FMA kernels of [`super::product`](crate::compute::product): panel products of 6 rows × one
//! panel and the transposition into panels, for CPUs without AVX-512.

use crate::compute::panel::{KC, PANEL};
use std::arch::x86_64::*;

/// Rows of C per tile: 6 rows × 2 registers of 8 columns (one panel) of accumulators,
/// two registers of B and one broadcast of A fit in the 16 YMM registers.
const ROWS: usize = 6;

/// [`super::product`] for a B in [`crate::compute::panel::Cols::Panels`]: every element the chain of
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
                // SAFETY: the tile's pointers are valid for its rows, kc steps of k and one
                // panel of B (above); this function runs with AVX2 and FMA.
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
    /// The tile's product for R rows of C.
    ///
    /// # Safety
    /// The CPU has AVX2 and FMA, and the tile's pointers are valid for R rows, kc steps of k
    /// and one padded panel of B (the caller, [`panels`], checked the operands).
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
