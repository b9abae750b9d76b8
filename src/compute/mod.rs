//! The compute floor: the learners' products and their large passes, split into fixed blocks
//! and run on the cores that no other stage is using, with the same bits as one thread.
//! It knows nothing of learners, stages or the engine: `learn` computes with it, and the
//! executors (`pipeline::exec`), `arlpipe calibrate` and the Python binding lend it cores.
//!
//! - [`cores`](Cores): a process's core tokens, a stage's share of them ([`lend`], [`StageThreads`]);
//! - `helpers`: the helper threads that join a split pass, and [`on_helpers`] over a rayon pool;
//! - `split`: a pass cut into blocks by its shape ([`split`], [`split_items`], [`Shared`]);
//! - `product` (with its AVX2 and AVX-512 kernels) and `panel`: f32 products that read their
//!   operands in place, bit-identical to matrixmultiply; `gemm`: the one product call;
//! - `counters`: FLOPs and bytes the passes did on this thread ([`flops_done`], [`bytes_done`]);
//! - `wide`: elementwise passes in the widest registers, with the bits of any width.
//!
//! **Same bytes for any thread count.** A pass (a product, Adam's update, the GMM's pass
//! over its components) is cut into blocks whose boundaries depend only on its shape
//! (32 columns of a product, 32 rows of a DQN layer's weight gradient and of its Adam
//! update, 16 components, 8 rows of a softmax, of the GMM's rows [x | x²] or of a gathered
//! minibatch, 8192 parameters of a flat Adam update), never on the threads; each block is
//! computed by the same sequential code as before, and no value is summed across blocks,
//! so every output element comes out of one unchanged order of operations. Threads only
//! decide which thread computes which run of blocks. Random streams never come here.
//!
//! **Who gets how many threads.** A process's run owns [`Cores`]: `total` tokens (the `-j`
//! of the local executor, a Slurm job's `cpus`) and `total − 1` helper threads of its own
//! (`Spinners`; never a global pool). A stage holds one token for its own thread while it
//! runs ([`StageThreads::start`]). The executor sets each running stage's share of the cores
//! ([`lend`]) whenever a stage starts or ends; a pass reads its stage's share when it
//! starts, cuts its blocks into `share` runs and offers `share − 1` places on them. A helper
//! holds a token while it is awake: it takes a free one to wake for a pass, keeps it while
//! it works and while it spins for the stage's next pass ([`SPIN`]), and gives it back when
//! the spin ends or a stage waits for a token. Tokens bound the busy threads, so there are
//! never more than `total` (stage threads plus awake helpers), also while shares change: a
//! stage that starts waits at most for one run of a pass for its own token. The thread count
//! is read nowhere else, and so enters no stage key.


mod cores;
mod counters;
mod gemm;
mod helpers;
mod panel;
mod product;
mod split;
mod wide;

pub use cores::{Cores, Helped, StageThreads, current, lend, thread_cpu_seconds};
pub use counters::{WORKING_SETS, bytes_by_working_set, bytes_done, flops_done, working_set_level};
pub(crate) use counters::{count_bytes, count_flops};
pub use gemm::gemm;
pub(crate) use gemm::gemm_around;
pub use helpers::{SPIN, on_helpers};
pub use panel::{Cols, KC, PANEL};
pub use product::{COLUMN_BLOCK, product, to_panel};
pub(crate) use product::{ColumnsOfC, min_blocks_costing, min_blocks_writing, product_around};
pub use split::groups;
pub(crate) use split::{Shared, split, split_items};
#[cfg(test)]
pub(crate) use split::same_bits_on_2_to_4_threads;
pub use wide::wide_pass;
pub(crate) use wide::wide;

/// The code of every learner's products and split passes (the learners' own files are
/// theirs): a stage that learns is keyed by these files too.
pub const COMPONENT: crate::fingerprint::Component = crate::fingerprint::Component {
    name: "compute",
    sources: &[
        "src/compute/cores.rs",
        "src/compute/counters.rs",
        "src/compute/gemm.rs",
        "src/compute/helpers.rs",
        "src/compute/panel.rs",
        "src/compute/product.rs",
        "src/compute/product/avx2.rs",
        "src/compute/product/avx512.rs",
        "src/compute/split.rs",
        "src/compute/wide.rs",
    ],
    crates: &["matrixmultiply"],
};
