//! C ← α·op(A)·op(B) + β·C for row-major slices: the one product call of the learners, which
//! sends what it can to [`super::product`] (operands read in place) and the rest to
//! matrixmultiply, split into column blocks on a stage's lent cores.

use super::counters::count_flops;
use super::product::{COLUMN_BLOCK, ColumnsOfC};

/// C (m×n) ← alpha·op(A)·op(B) + beta·C for row-major slices; `ta`/`tb` say that A is stored
/// as k×m (B as n×k) and is used transposed.
///
/// With B used as stored (`tb` false), α = 1 and β ∈ {0, 1} (every product of the learners
/// but the backward pass's δ·Wᵀ), it goes to [`product`](super::product::product), which
/// reads the operands in place and gives matrixmultiply's bits; the rest goes to
/// matrixmultiply, which packs both operands (B's transpose too).
///
/// Panics (a programming error, never user input) when a slice is shorter than its shape.
#[allow(clippy::too_many_arguments)]
pub fn gemm(m: usize, k: usize, n: usize, alpha: f32, a: &[f32], ta: bool, b: &[f32], tb: bool, beta: f32, c: &mut [f32]) {
    gemm_around(m, k, n, alpha, a, ta, b, tb, beta, c, &|_| {}, &|_| {});
}

/// [`gemm`], with `before` called on each run's columns of C just before their product and
/// `after` just after, on the thread that computes them ([`ColumnsOfC`]).
#[allow(clippy::too_many_arguments)]
pub(crate) fn gemm_around(
    m: usize, k: usize, n: usize, alpha: f32, a: &[f32], ta: bool, b: &[f32], tb: bool, beta: f32, c: &mut [f32],
    before: &(dyn Fn(&mut ColumnsOfC) + Sync), after: &(dyn Fn(&mut ColumnsOfC) + Sync),
) {
    assert!(a.len() >= m * k && b.len() >= k * n && c.len() >= m * n, "gemm: slice too short");
    if m == 0 || n == 0 {
        return;
    }
    let (rsa, csa) = if ta { (1, m as isize) } else { (k as isize, 1) };
    // A transposed over a short k (a DQN layer's weight gradient, k = the batch of 32) runs
    // faster through matrixmultiply (138 against 118 GFLOP/s, learn bench `product/`); both
    // give the same bits, so this is a choice of speed only.
    let packs_faster = ta && k < 64;
    if !tb && !packs_faster && alpha == 1.0 && (beta == 0.0 || beta == 1.0) {
        let cols = super::panel::Cols::RowMajor { ld: n };
        return super::product::product_around(m, k, n, a, rsa as usize, csa as usize, b, cols, beta, c, n, before, after);
    }
    count_flops(2 * m * k * n);
    let (rsb, csb) = if tb { (1, k) } else { (n, 1) };
    // Split into column blocks only where α = 1, as for `product`: matrixmultiply's masked
    // edge tiles round α·AB before adding it, so with another α the columns that end up in
    // an edge tile would depend on the split.
    let (per_block, min_blocks) = if alpha == 1.0 { (COLUMN_BLOCK, super::product::min_column_blocks(m, k)) } else { (n, 1) };
    let c = super::split::Shared(c.as_mut_ptr());
    super::split::split_items(n, per_block, min_blocks, |run| {
        let (j0, j1) = (run.start, run.end);
        // SAFETY: the lengths were checked above against the strides chosen for the shapes;
        // this run touches columns j0..j1 of C's m rows only, which no other run touches.
        let mut own = unsafe { ColumnsOfC::new(c.get(), n, m, j0..j1) };
        before(&mut own);
        // SAFETY: as above.
        unsafe {
            matrixmultiply::sgemm(
                m, k, j1 - j0, alpha, a.as_ptr(), rsa, csa, b.as_ptr().add(j0 * csb), rsb as isize, csb as isize, beta,
                c.get().add(j0), n as isize, 1,
            );
        }
        after(&mut own);
    });
}
