//! Where a product's operand B lies: row-major or in panels of [`PANEL`] columns, and the
//! blocking constants every kernel shares (k cut at [`KC`], tiles of [`MR`] rows).

/// Rows of k summed per block before the block's sum is added to C (matrixmultiply's
/// `S_KC`): it fixes the rounding, so it is not a tuning knob.
pub const KC: usize = 256;

/// Rows of C per register tile.
pub(crate) const MR: usize = 12;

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
    pub(crate) fn strides(self, k: usize) -> (usize, usize) {
        match self {
            Cols::RowMajor { ld } => (ld, PANEL),
            Cols::Panels => (PANEL, PANEL * k),
        }
    }

    /// The shortest slice that holds a k × n operand in this layout.
    pub(crate) fn len(self, k: usize, n: usize) -> usize {
        match self {
            Cols::RowMajor { ld } if k > 0 && n > 0 => (k - 1) * ld + n,
            Cols::RowMajor { .. } => 0,
            Cols::Panels => n.div_ceil(PANEL) * PANEL * k,
        }
    }
}
