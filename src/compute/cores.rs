//! A process's cores and each running stage's claim on them: the core tokens ([`Cores`]),
//! the share the executor lends a stage ([`lend`], [`StageThreads`]) and the thread the
//! stage's passes run on ([`current`]). The module doc of [`crate::compute`] says how tokens,
//! shares and helpers fit together.

use super::helpers::{SPIN, Spinners, try_take_one};
use std::cell::RefCell;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

/// The cores a process may keep busy: `total` tokens and the helper threads that spend them.
pub struct Cores {
    total: usize,
    /// Tokens held by neither a stage's thread nor an awake helper; shared with the
    /// helpers, each of which takes one to wake (`Spinners`).
    free: Arc<AtomicUsize>,
    /// Stages waiting for a token for their own thread: awake helpers then give theirs back.
    wanted: Arc<AtomicUsize>,
    /// `total − 1` helpers (None for one core, or where a thread could not be started: then
    /// every pass runs on its stage's thread).
    pub(super) helpers: Option<Spinners>,
}

impl std::fmt::Debug for Cores {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Cores").field("total", &self.total).field("free", &self.free.load(Ordering::Relaxed)).finish()
    }
}

impl Cores {
    /// `total` (≥ 1) cores, with `total − 1` helper threads.
    pub fn new(total: usize) -> Arc<Cores> {
        let total = total.max(1);
        let (free, wanted) = (Arc::new(AtomicUsize::new(total)), Arc::new(AtomicUsize::new(0)));
        let helpers = (total > 1).then(|| Spinners::start(total - 1, free.clone(), wanted.clone(), SPIN)).flatten();
        Arc::new(Cores { total, free, wanted, helpers })
    }

    /// The number of cores.
    pub fn total(&self) -> usize {
        self.total
    }

    /// Takes one token for a stage's own thread, waiting while others hold them all (awake
    /// helpers give theirs back when they see a stage waiting, within one run of a pass).
    fn take_one(&self) {
        self.wanted.fetch_add(1, Ordering::SeqCst);
        while !try_take_one(&self.free) {
            std::thread::yield_now();
        }
        self.wanted.fetch_sub(1, Ordering::SeqCst);
    }

    fn give(&self, n: usize) {
        self.free.fetch_add(n, Ordering::AcqRel);
    }

    /// Tokens held by neither a stage's thread nor an awake helper (for tests).
    pub fn free(&self) -> usize {
        self.free.load(Ordering::Acquire)
    }
}

/// Each running stage's share of `cores` when `running` stages run: the cores split as
/// evenly as they go, the first `cores mod running` stages one more; every stage at least
/// one (more stages than cores never happens with the local executor, and then each gets
/// its own thread only). The shares sum to `cores` when `running ≤ cores`.
pub fn lend(cores: usize, running: usize) -> Vec<usize> {
    let cores = cores.max(1);
    (0..running).map(|i| (cores / running + usize::from(i < cores % running)).max(1)).collect()
}

/// One running stage's claim on the [`Cores`]: its own token, and the share of the cores its
/// passes may use, which the executor changes while it runs.
#[derive(Debug)]
pub struct StageThreads {
    pub(super) cores: Arc<Cores>,
    share: AtomicUsize,
    /// Time the helper threads spent on this stage's blocks (ns; see [`Runs::work`]).
    pub(super) helper_cpu_ns: AtomicU64,
    /// Wall time of this stage's passes large enough to split (ns), and the same times the
    /// threads each ran on.
    pub(super) split_wall_ns: AtomicU64,
    pub(super) split_thread_ns: AtomicU64,
}

thread_local! {
    /// The stage this thread computes, while it does ([`StageThreads::run`]).
    static CURRENT: RefCell<Option<Arc<StageThreads>>> = const { RefCell::new(None) };
}

impl StageThreads {
    /// Takes a token of `cores` for the stage's own thread (waiting at most for a pass of
    /// another stage to end) with a share of `share` cores; the token is given back when the
    /// last handle is dropped.
    pub fn start(cores: &Arc<Cores>, share: usize) -> Arc<StageThreads> {
        cores.take_one();
        Arc::new(StageThreads {
            cores: cores.clone(),
            share: AtomicUsize::new(share.max(1)),
            helper_cpu_ns: AtomicU64::new(0),
            split_wall_ns: AtomicU64::new(0),
            split_thread_ns: AtomicU64::new(0),
        })
    }

    /// Sets the cores the stage's next passes may use (the executor's [`lend`]).
    pub fn set_share(&self, share: usize) {
        self.share.store(share.max(1), Ordering::Release);
    }

    /// The cores the stage's next pass may use.
    pub fn share(&self) -> usize {
        self.share.load(Ordering::Acquire)
    }

    /// Runs `f` (the stage) on this thread with this claim: its large passes may use helpers.
    pub fn run<R>(self: &Arc<Self>, f: impl FnOnce() -> R) -> R {
        struct Reset(Option<Arc<StageThreads>>);
        impl Drop for Reset {
            fn drop(&mut self) {
                CURRENT.with(|c| *c.borrow_mut() = self.0.take());
            }
        }
        let _reset = Reset(CURRENT.with(|c| c.borrow_mut().replace(self.clone())));
        f()
    }

    /// What the helpers did for this stage so far.
    pub fn helped(&self) -> Helped {
        let s = |a: &AtomicU64| a.load(Ordering::Acquire) as f64 * 1e-9;
        Helped { helper_cpu_seconds: s(&self.helper_cpu_ns), split_seconds: s(&self.split_wall_ns), split_thread_seconds: s(&self.split_thread_ns) }
    }
}

impl Drop for StageThreads {
    fn drop(&mut self) {
        self.cores.give(1);
    }
}

/// What a stage's passes did with threads ([`StageThreads::helped`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Helped {
    /// Seconds the helper threads spent on the stage's blocks (their CPU time while they
    /// keep their cores; see `Runs::work`).
    pub helper_cpu_seconds: f64,
    /// Wall seconds of the passes large enough to split (on however many threads they got).
    pub split_seconds: f64,
    /// The same, each pass's seconds times its threads.
    pub split_thread_seconds: f64,
}

/// The current stage's claim, if this thread computes one.
pub fn current() -> Option<Arc<StageThreads>> {
    CURRENT.with(|c| c.borrow().clone())
}

/// CPU time of the calling thread (seconds; 0 where the clock cannot be read).
pub fn thread_cpu_seconds() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `t` is a valid timespec for clock_gettime to write.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    if rc == 0 { t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9 } else { 0.0 }
}
