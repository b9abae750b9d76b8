//! What the learners' passes did on this thread: the FLOPs of their products and the bytes
//! of their memory-bound passes, by working set. A stage reads them before and after it runs
//! (its record's `flops` and `bytes`) and `arlpipe calibrate` measures the speeds they are
//! divided by.

use std::cell::Cell;

thread_local! {
    /// Floating-point operations of the products done on this thread (see [`flops_done`]).
    static FLOPS: Cell<u64> = const { Cell::new(0) };
    /// Bytes moved by the memory-bound passes started on this thread, by the working set
    /// they ran in (see [`bytes_by_working_set`]).
    static BYTES: [Cell<u64>; 3] = const { [Cell::new(0), Cell::new(0), Cell::new(0)] };
}

/// The working sets (bytes) at which `arlpipe calibrate` measures the memory bandwidth, and
/// by which the memory-bound passes' bytes are counted: a pass whose arrays fit in
/// `WORKING_SETS[i]` and not in the one before counts at level i, a larger one at the last.
/// A pass over data that stays in a core's cache runs several times faster than one over
/// DRAM: Adam over a DDQN's 1.2 MB of parameters (5 MB with its gradient and moments) is
/// not a stream from memory, and counting it at the DRAM bandwidth made a roofline longer
/// than the stage itself (docs/speed.md, "Roofline").
pub const WORKING_SETS: [usize; 3] = [768 << 10, 12 << 20, 192 << 20];

/// The level of [`WORKING_SETS`] a pass over `working_set` bytes counts at.
pub fn working_set_level(working_set: usize) -> usize {
    WORKING_SETS.iter().position(|&w| working_set <= w).unwrap_or(WORKING_SETS.len() - 1)
}

/// The bytes that the learners' memory-bound passes started on this thread moved so far,
/// read plus written, as the roofline counts them: Adam's 28 per parameter (p, g, m, v read,
/// p, m, v written), the GMM's pass over its K × D parameters and its rows [x | x²], the
/// replay's gathers of batch rows. Products are not counted (they are compute-bound at the
/// learners' sizes: [`flops_done`] counts them). Like the FLOPs, a pass split over helper
/// threads is counted once, on the stage's thread.
pub fn bytes_done() -> u64 {
    bytes_by_working_set().iter().sum()
}

/// [`bytes_done`] by the level of [`WORKING_SETS`] each pass ran in.
pub fn bytes_by_working_set() -> [u64; 3] {
    BYTES.with(|b| [b[0].get(), b[1].get(), b[2].get()])
}

/// Adds `n` bytes of a pass over arrays of `working_set` bytes in all to this thread's
/// count (see [`bytes_done`]).
pub(crate) fn count_bytes(n: usize, working_set: usize) {
    BYTES.with(|b| {
        let c = &b[working_set_level(working_set)];
        c.set(c.get() + n as u64)
    });
}

/// The floating-point operations of every product the learners did on this thread so far:
/// 2 per multiply-add of [`gemm`] and of the one-row products (acting, TD errors), the same
/// count as the learn bench's `step_flops`. Elementwise work (activations, exp, log,
/// optimiser updates) is not counted here ([`bytes_done`] counts the memory-bound passes).
/// A pass split over helper threads ([`super::threads`]) is counted on the thread that
/// started it, so the difference of two readings around a stage is the stage's work.
pub fn flops_done() -> u64 {
    FLOPS.with(Cell::get)
}

/// Adds `n` operations to this thread's count (see [`flops_done`]).
pub(crate) fn count_flops(n: usize) {
    FLOPS.with(|c| c.set(c.get() + n as u64));
}
