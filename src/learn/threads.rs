//! Threads inside a stage: the learners' large passes split into fixed blocks and run on the
//! cores that no other stage is using, with the same bits as one thread.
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

use std::cell::RefCell;
use std::ops::Range;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::Instant;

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
    helpers: Option<Spinners>,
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

/// Takes one of the `free` tokens, if there is one.
fn try_take_one(free: &AtomicUsize) -> bool {
    free.fetch_update(Ordering::AcqRel, Ordering::Acquire, |f| f.checked_sub(1)).is_ok()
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
    cores: Arc<Cores>,
    share: AtomicUsize,
    /// Time the helper threads spent on this stage's blocks (ns; see [`Runs::work`]).
    helper_cpu_ns: AtomicU64,
    /// Wall time of this stage's passes large enough to split (ns), and the same times the
    /// threads each ran on.
    split_wall_ns: AtomicU64,
    split_thread_ns: AtomicU64,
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

/// The runs of `blocks` blocks that `threads` threads compute: contiguous, in order, as
/// even as they go (the first ones one block more). Which thread computes a block never
/// changes what the block holds.
pub fn groups(blocks: usize, threads: usize) -> impl Iterator<Item = Range<usize>> {
    let t = threads.clamp(1, blocks.max(1));
    (0..t).map(move |g| g * blocks / t..(g + 1) * blocks / t).filter(|r| !r.is_empty())
}

/// Runs `f` over `0..blocks`, in runs of whole blocks: on the calling thread alone unless
/// it computes a stage whose share is more than one core and the pass has at least
/// `2 · min_blocks` blocks (a thread's run of blocks must pay for a helper's joining it);
/// then in `share` runs, which the stage's thread and the helpers that join claim one at a
/// time ([`Spinners::run`]). `f` must compute each block the same way whatever run it is
/// called with (the callers' blocks share no sums).
pub(crate) fn split(blocks: usize, min_blocks: usize, f: impl Fn(Range<usize>) + Sync) {
    let min_blocks = min_blocks.max(1);
    let stage = if blocks >= 2 * min_blocks { current() } else { None };
    let Some(stage) = stage else { return f(0..blocks) };
    let want = stage.share().min(blocks / min_blocks);
    let clock = Instant::now();
    let joined = match stage.cores.helpers.as_ref() {
        Some(helpers) if want > 1 => run_on_helpers(helpers, &stage, groups(blocks, want).collect(), &f),
        _ => {
            f(0..blocks);
            0
        }
    };
    let ns = clock.elapsed().as_nanos() as u64;
    stage.split_wall_ns.fetch_add(ns, Ordering::AcqRel);
    stage.split_thread_ns.fetch_add(ns * (1 + joined) as u64, Ordering::AcqRel);
}

/// [`split`] over `items` items (rows, components, parameters) in blocks of `per_block`:
/// `f` gets each run's items, the last block ending at `items`.
pub(crate) fn split_items(items: usize, per_block: usize, min_blocks: usize, f: impl Fn(Range<usize>) + Sync) {
    let per_block = per_block.max(1);
    split(items.div_ceil(per_block), min_blocks, |run| f(run.start * per_block..(run.end * per_block).min(items)))
}

/// The runs of one pass: the first is the calling thread's, the others are claimed one at a
/// time by whichever thread comes first (the caller too, once its own is done).
///
/// The caller's run is fixed so that, with one helper (a stage lent a second core), the same
/// thread computes the same blocks pass after pass: the rows of a DQN layer's W whose
/// gradient a thread writes are those whose Adam update it makes next
/// ([`super::nn::Adam::step_layers`]), and a GMM's components stay with one thread, so
/// they stay in that core's cache. With runs claimed as they came, which thread took which
/// was a race at every pass (docs/speed.md).
struct Runs {
    runs: usize,
    /// The next run to claim: runs 1.. (run 0 is the caller's).
    next: AtomicUsize,
    /// Helpers between announcing a claim and finishing its run (or failing to claim).
    in_flight: AtomicUsize,
    /// Helpers that joined the pass.
    joined: AtomicUsize,
    /// A helper's run panicked.
    panicked: std::sync::atomic::AtomicBool,
    /// The helpers' time in this pass's runs (ns; see [`Runs::work`]).
    cpu_ns: AtomicU64,
}

impl Runs {
    fn new(runs: usize) -> Runs {
        Runs { runs, next: AtomicUsize::new(1), in_flight: AtomicUsize::new(0), joined: AtomicUsize::new(0), panicked: Default::default(), cpu_ns: AtomicU64::new(0) }
    }

    fn claim(&self) -> Option<usize> {
        let i = self.next.fetch_add(1, Ordering::SeqCst);
        (i < self.runs).then_some(i)
    }

    /// The calling thread's part of the pass: run 0, then it claims runs until none is left.
    fn work_here(&self, f: &(dyn Fn(usize) + Sync)) {
        if self.runs > 0 {
            f(0);
        }
        while let Some(run) = self.claim() {
            f(run);
        }
    }

    /// Closes the claims, so that no thread starts a run after this.
    fn close(&self) {
        self.next.fetch_add(self.runs, Ordering::SeqCst);
    }

    /// Waits (`pause` between looks) until no helper is inside a run.
    fn wait_for_helpers(&self, pause: impl Fn()) {
        while self.in_flight.load(Ordering::SeqCst) > 0 {
            pause();
        }
    }

    /// After the pass: the helpers' CPU seconds; panics if a helper's run panicked.
    fn helpers_cpu_seconds(&self) -> f64 {
        assert!(!self.panicked.load(Ordering::SeqCst), "a run of a split pass panicked on a helper thread");
        self.cpu_ns.load(Ordering::SeqCst) as f64 * 1e-9
    }

    /// A helper inside the pass (already counted in `in_flight`): claims runs until none is
    /// left, then leaves.
    ///
    /// Its time in the runs is read on the monotonic clock, not the thread's CPU clock: an
    /// awake helper holds a core token (or a pool thread its core) while it works, so the
    /// two agree unless the OS takes the core away, and the CPU clock is a system call
    /// (1.2 µs a read on the AVX2 VM of docs/speed.md, against 30 ns) that sat twice on
    /// every pass's critical path, between a helper's joining and its first block and
    /// between its last block and the end of the pass.
    fn work(&self, f: Erased) {
        let clock = Instant::now();
        while let Some(run) = self.claim() {
            // SAFETY: a run was claimed, so the caller is still waiting (`Erased`).
            let f = unsafe { &*f.0 };
            if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(run))).is_err() {
                self.panicked.store(true, Ordering::SeqCst);
            }
        }
        self.cpu_ns.fetch_add(clock.elapsed().as_nanos() as u64, Ordering::SeqCst);
        self.in_flight.fetch_sub(1, Ordering::SeqCst);
    }
}

/// `f`, erased to 'static for the helpers' jobs: dereferenced only inside a claimed run, and
/// [`on_helpers`] and [`Spinners::run`] return only once no helper is inside one or can
/// claim one.
#[derive(Clone, Copy)]
struct Erased(*const (dyn Fn(usize) + Sync + 'static));
// SAFETY: it points at a Sync closure; see the type's comment for its lifetime.
unsafe impl Send for Erased {}

impl Erased {
    /// # Safety
    /// The caller returns only once the pass's runs are closed and no helper is inside one
    /// (a drop guard that calls [`Runs::close`] and [`Runs::wait_for_helpers`]), so `f`
    /// outlives every use.
    unsafe fn new(f: &(dyn Fn(usize) + Sync)) -> Erased {
        // SAFETY: only the lifetime is erased; the caller keeps `f` alive (see above).
        Erased(unsafe { std::mem::transmute::<*const (dyn Fn(usize) + Sync + '_), *const (dyn Fn(usize) + Sync + 'static)>(f) })
    }
}

/// Runs `f(0)`, …, `f(runs − 1)` on the calling thread and on up to `helpers` threads of
/// `pool`: the calling thread computes run 0, and every thread claims the next unclaimed run
/// until none is left, so a helper the OS
/// has not scheduled yet (a busy machine, a sleeping pool) never holds up the pass: the
/// calling thread computes the runs itself, and waits only for runs already in progress.
/// Returns the helpers' CPU seconds. `f` must give the same result whichever thread runs it.
/// (Public for the Python binding's vectorised env, which steps its envs this way.)
pub fn on_helpers(pool: &rayon::ThreadPool, helpers: usize, runs: usize, f: &(dyn Fn(usize) + Sync)) -> f64 {
    let helpers = helpers.min(runs.saturating_sub(1));
    let state = Arc::new(Runs::new(runs));
    // SAFETY: `Wait` below closes the runs and waits for the helpers before this returns.
    let erased = unsafe { Erased::new(f) };
    for _ in 0..helpers {
        let state = state.clone();
        pool.spawn(move || {
            let erased = erased;
            state.in_flight.fetch_add(1, Ordering::SeqCst);
            state.work(erased);
        });
    }
    /// Closes the claims and waits for the helpers inside a run, also when `f` panics on
    /// the calling thread (so that no helper outlives the borrow of `f`).
    struct Wait<'a>(&'a Runs);
    impl Drop for Wait<'_> {
        fn drop(&mut self) {
            self.0.close();
            self.0.wait_for_helpers(std::thread::yield_now);
        }
    }
    let wait = Wait(&state);
    state.work_here(f);
    drop(wait);
    state.helpers_cpu_seconds()
}

/// [`Spinners::run`] over `runs` of blocks, the helpers' CPU time counted to `stage`;
/// returns how many helpers joined.
fn run_on_helpers(helpers: &Spinners, stage: &Arc<StageThreads>, runs: Vec<Range<usize>>, f: &(dyn Fn(Range<usize>) + Sync)) -> usize {
    let (cpu, joined) = helpers.run(runs.len().saturating_sub(1), runs.len(), &|i| f(runs[i].clone()));
    stage.helper_cpu_ns.fetch_add((cpu * 1e9) as u64, Ordering::AcqRel);
    joined
}

/// How long an awake helper keeps looking for the next pass after its last run before it
/// gives its core token back and sleeps. A stage's passes come in quick succession (a DDQN
/// minibatch is a dozen products of 0.1-0.3 ms, an ARL wake step a few passes between two
/// simulator steps); a sleeping thread takes tens of µs to wake on a VM, about what such a
/// pass is worth, so a helper woken for every pass came too late to do its share
/// (docs/speed.md). A stage that waits for a token for its own thread ends the spinning at
/// once.
pub const SPIN: std::time::Duration = std::time::Duration::from_millis(20);

/// The helper threads of one [`Cores`]: a pass offers places on its runs ([`Spinners::run`]),
/// helpers take them. A helper is asleep, holding nothing, or awake, holding one core
/// token: it takes one to wake for a pass, keeps it while it works and while it spins for
/// the next pass ([`SPIN`]), and gives it back when it goes to sleep, or as soon as a stage
/// waits for a token. Busy threads, stages' and helpers', so never outnumber the tokens.
struct Spinners {
    shared: Arc<Offers>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

/// The passes that want helpers now.
struct Offers {
    /// Each pass's runs and how many helper places it still offers.
    open: std::sync::Mutex<Vec<Offer>>,
    /// The places on offer (the sum over `open`), what a spinning helper polls.
    places: AtomicUsize,
    /// Helpers asleep on `wake`.
    sleeping: AtomicUsize,
    wake: std::sync::Condvar,
    stop: std::sync::atomic::AtomicBool,
    /// The cores' free tokens ([`Cores::free`]) and the stages waiting for one.
    free: Arc<AtomicUsize>,
    wanted: Arc<AtomicUsize>,
    spin: std::time::Duration,
}

struct Offer {
    runs: Arc<Runs>,
    f: Erased,
    places: usize,
}

impl Spinners {
    /// Starts `n` helpers; None if a thread cannot be started.
    fn start(n: usize, free: Arc<AtomicUsize>, wanted: Arc<AtomicUsize>, spin: std::time::Duration) -> Option<Spinners> {
        let shared = Arc::new(Offers {
            open: std::sync::Mutex::new(Vec::new()),
            places: AtomicUsize::new(0),
            sleeping: AtomicUsize::new(0),
            wake: std::sync::Condvar::new(),
            stop: Default::default(),
            free,
            wanted,
            spin,
        });
        let mut threads = Vec::with_capacity(n);
        for i in 0..n {
            let mine = shared.clone();
            match std::thread::Builder::new().name(format!("arlpipe-helper-{i}")).spawn(move || helper(&mine)) {
                Ok(t) => threads.push(t),
                Err(_) => {
                    // Dropping what started stops it.
                    drop(Spinners { shared: shared.clone(), threads });
                    return None;
                }
            }
        }
        Some(Spinners { shared, threads })
    }

    /// Runs `f(0)`, …, `f(runs − 1)` on the calling thread and on up to `helpers` helpers:
    /// the calling thread computes run 0 ([`Runs`]), and every thread claims the next
    /// unclaimed run until none is left, so a helper that comes
    /// late never holds up the pass; the caller waits only for runs already in progress.
    /// Returns the helpers' CPU seconds and how many joined.
    fn run(&self, helpers: usize, runs: usize, f: &(dyn Fn(usize) + Sync)) -> (f64, usize) {
        let helpers = helpers.min(runs.saturating_sub(1));
        let state = Arc::new(Runs::new(runs));
        // SAFETY: `Withdraw` below closes the runs, takes the offer back and waits for the
        // helpers before this returns.
        let erased = unsafe { Erased::new(f) };
        let o = &*self.shared;
        if helpers > 0 {
            lock(&o.open).push(Offer { runs: state.clone(), f: erased, places: helpers });
            o.places.fetch_add(helpers, Ordering::SeqCst);
            if o.sleeping.load(Ordering::SeqCst) > 0 && o.free.load(Ordering::SeqCst) > 0 {
                // Under the lock, so that a helper about to sleep either saw the offer or is
                // waiting already.
                let _open = lock(&o.open);
                o.wake.notify_all();
            }
        }
        /// Closes the claims, takes the offer back and waits for the helpers inside a run,
        /// also when `f` panics on the calling thread (no helper outlives the borrow of `f`).
        struct Withdraw<'a>(&'a Offers, &'a Arc<Runs>);
        impl Drop for Withdraw<'_> {
            fn drop(&mut self) {
                let (o, state) = (self.0, self.1);
                state.close();
                {
                    let mut open = lock(&o.open);
                    if let Some(at) = open.iter().position(|x| Arc::ptr_eq(&x.runs, state)) {
                        let left = open.remove(at).places;
                        o.places.fetch_sub(left, Ordering::SeqCst);
                    }
                }
                // Helpers join a run only under the lock (`take`), so those that did are
                // counted in `in_flight` by now.
                state.wait_for_helpers(std::hint::spin_loop);
            }
        }
        let withdraw = Withdraw(o, &state);
        state.work_here(f);
        drop(withdraw);
        (state.helpers_cpu_seconds(), state.joined.load(Ordering::SeqCst))
    }
}

impl Drop for Spinners {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        {
            let _open = lock(&self.shared.open);
            self.shared.wake.notify_all();
        }
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

fn lock<T>(m: &std::sync::Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Offers {
    /// Takes a place on the first pass that offers one: counted in its `in_flight` before
    /// the lock is let go.
    fn take(&self) -> Option<(Arc<Runs>, Erased)> {
        let mut open = lock(&self.open);
        let offer = open.iter_mut().find(|x| x.places > 0)?;
        offer.places -= 1;
        self.places.fetch_sub(1, Ordering::SeqCst);
        offer.runs.in_flight.fetch_add(1, Ordering::SeqCst);
        offer.runs.joined.fetch_add(1, Ordering::SeqCst);
        let taken = (offer.runs.clone(), offer.f);
        open.retain(|x| x.places > 0);
        Some(taken)
    }
}

/// A helper's life: asleep until a pass offers a place and a token is free; then awake,
/// with the token, taking places on passes and spinning between them for `spin`; the token
/// goes back when the spinning ends or a stage waits for one (or the cores go).
fn helper(o: &Offers) {
    let give_back = || {
        o.free.fetch_add(1, Ordering::AcqRel);
    };
    loop {
        // Asleep, holding nothing.
        {
            let mut open = lock(&o.open);
            o.sleeping.fetch_add(1, Ordering::SeqCst);
            loop {
                if o.stop.load(Ordering::SeqCst) {
                    o.sleeping.fetch_sub(1, Ordering::SeqCst);
                    return;
                }
                if open.iter().any(|x| x.places > 0) && o.wanted.load(Ordering::SeqCst) == 0 && try_take_one(&o.free) {
                    break;
                }
                open = o.wake.wait(open).unwrap_or_else(|p| p.into_inner());
            }
            o.sleeping.fetch_sub(1, Ordering::SeqCst);
        }
        // Awake, holding a token.
        let mut idle_since = Instant::now();
        loop {
            if o.stop.load(Ordering::SeqCst) {
                give_back();
                return;
            }
            if o.wanted.load(Ordering::SeqCst) > 0 {
                break;
            }
            if o.places.load(Ordering::SeqCst) > 0
                && let Some((runs, f)) = o.take()
            {
                runs.work(f);
                idle_since = Instant::now();
                continue;
            }
            if idle_since.elapsed() >= o.spin {
                break;
            }
            std::hint::spin_loop();
        }
        give_back();
    }
}

/// A pointer that blocks of one pass share to write disjoint parts of one output.
#[derive(Clone, Copy)]
pub(crate) struct Shared<T>(pub *mut T);
// SAFETY: [`split`]'s callers write through it only at the elements of their own blocks,
// which no other block touches, and read nothing another block writes.
unsafe impl<T> Send for Shared<T> {}
unsafe impl<T> Sync for Shared<T> {}

impl<T> Shared<T> {
    /// The pointer (a method, so that closures capture the whole `Shared`, which is Sync),
    /// for blocks that are not one run of elements (a product's columns of C).
    pub fn get(self) -> *mut T {
        self.0
    }

    /// Elements `range` of the buffer the pointer starts.
    ///
    /// # Safety
    /// `range` lies inside the buffer, and while the slice lives no other thread touches
    /// its elements: a block of a split pass takes only its own.
    pub unsafe fn slice<'a>(self, range: Range<usize>) -> &'a mut [T] {
        // SAFETY: the caller's promise above.
        unsafe { std::slice::from_raw_parts_mut(self.0.add(range.start), range.len()) }
    }
}

/// For the split passes' tests: runs `pass` 20 times inside a stage of 2, 3 and 4 threads;
/// every run must give the bits `alone`, which it gave on the stage's thread alone, and a
/// helper must have joined in at least one stage (`what` names the pass).
#[cfg(test)]
pub(crate) fn same_bits_on_2_to_4_threads(what: &str, alone: &[u32], pass: impl Fn() -> Vec<u32>) {
    let mut helped = 0;
    for threads in 2..=4 {
        let cores = Cores::new(threads);
        let stage = StageThreads::start(&cores, threads);
        let got = stage.run(|| (0..20).map(|_| pass()).collect::<Vec<_>>());
        // as in the products' test: a helper that the OS schedules late joins no run
        helped += (stage.helped().helper_cpu_seconds > 0.0) as usize;
        assert!(got.iter().all(|b| b == alone), "{what}, {threads} threads");
    }
    assert!(helped > 0, "no helper joined: the {what} were never split");
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs cover every block once, in order, whatever the thread count.
    #[test]
    fn runs_of_blocks_cover_every_block_once_in_order() {
        for blocks in 0..40 {
            for threads in 0..12 {
                let runs: Vec<_> = groups(blocks, threads).collect();
                let flat: Vec<usize> = runs.iter().flat_map(|r| r.clone()).collect();
                assert_eq!(flat, (0..blocks).collect::<Vec<_>>(), "{blocks} blocks on {threads} threads");
                assert!(runs.len() <= threads.max(1));
                let (lo, hi) = (runs.iter().map(|r| r.len()).min(), runs.iter().map(|r| r.len()).max());
                assert!(hi.unwrap_or(0) - lo.unwrap_or(0) <= 1, "{runs:?}");
            }
        }
    }

    /// The shares of the running stages sum to the cores (never more), each at least one.
    #[test]
    fn lent_shares_never_exceed_the_cores() {
        for cores in 1..=33 {
            for running in 1..=cores {
                let shares = lend(cores, running);
                assert_eq!(shares.len(), running);
                assert!(shares.iter().all(|&s| s >= 1));
                assert_eq!(shares.iter().sum::<usize>(), cores, "{cores} cores, {running} running: {shares:?}");
            }
        }
        assert_eq!(lend(4, 1), vec![4]);
        assert_eq!(lend(4, 3), vec![2, 1, 1]);
    }

    /// Stages on their own threads whose passes split, with shares changing under them,
    /// never keep more threads busy than the cores; with one stage, its pass uses them all.
    #[test]
    fn busy_threads_never_exceed_the_cores() {
        let cores = Cores::new(3);
        let busy = AtomicUsize::new(0);
        let most = AtomicUsize::new(0);
        let busy_for = |micros: u64| {
            let (busy, most) = (&busy, &most);
            move |_: Range<usize>| {
                let now = busy.fetch_add(1, Ordering::AcqRel) + 1;
                most.fetch_max(now, Ordering::AcqRel);
                std::thread::sleep(std::time::Duration::from_micros(micros));
                busy.fetch_sub(1, Ordering::AcqRel);
            }
        };
        let block = busy_for(200);
        // Alone, a stage's pass spreads over its share. Its runs are claimed by whichever
        // thread comes first, so a run must outlast a helper's wake-up (20 ms: the other tests
        // keep the cores busy) for all three threads to take one.
        let alone = StageThreads::start(&cores, 3);
        alone.run(|| split(6, 1, busy_for(20_000)));
        assert_eq!(most.load(Ordering::Acquire), 3, "one stage with 3 cores used {} threads", most.load(Ordering::Acquire));
        drop(alone);
        most.store(0, Ordering::Release);
        std::thread::scope(|s| {
            for i in 0..3 {
                let (cores, block) = (&cores, &block);
                s.spawn(move || {
                    for round in 0..20 {
                        // Every stage believes it may use all the cores half the time.
                        let stage = StageThreads::start(cores, if (round + i) % 2 == 0 { 3 } else { 1 });
                        stage.run(|| {
                            for _ in 0..3 {
                                split(8, 1, |r| {
                                    for b in r {
                                        block(b..b + 1)
                                    }
                                });
                            }
                        });
                    }
                });
            }
        });
        // Each stage's own thread counts as busy only while inside a block; the tokens cap
        // the threads in blocks at the cores.
        assert!(most.load(Ordering::Acquire) <= 3, "{} busy threads on 3 cores", most.load(Ordering::Acquire));
        // The helpers give theirs back once their spin time after the last pass is over.
        let clock = std::time::Instant::now();
        while cores.free() != 3 && clock.elapsed() < std::time::Duration::from_secs(2) {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        assert_eq!(cores.free(), 3, "every token came back");
    }

    /// A helper keeps polling for the next pass for its spin time after a pass, then gives
    /// its token back and sleeps; it gives the token back at once when a stage waits for
    /// one; while no token is free it does not wake at all (it would take a core that a
    /// stage's thread holds). Measured on the helper's own CPU clock.
    #[test]
    fn a_helper_spins_only_briefly_after_a_pass_and_not_while_no_token_is_free() {
        use std::os::unix::thread::JoinHandleExt;
        use std::time::Duration;
        let (free, wanted) = (Arc::new(AtomicUsize::new(1)), Arc::new(AtomicUsize::new(0)));
        let helpers = Spinners::start(1, free.clone(), wanted.clone(), Duration::from_millis(20)).unwrap();
        let cpu = || {
            let mut clock: libc::clockid_t = 0;
            let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
            // SAFETY: the thread is alive until `helpers` is dropped; both out-pointers are valid.
            unsafe {
                assert_eq!(libc::pthread_getcpuclockid(helpers.threads[0].as_pthread_t(), &mut clock), 0);
                assert_eq!(libc::clock_gettime(clock, &mut t), 0);
            }
            t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
        };
        let pass = |helpers: &Spinners| {
            let done = AtomicUsize::new(0);
            helpers.run(1, 4, &|_| {
                std::thread::sleep(Duration::from_millis(2));
                done.fetch_add(1, Ordering::SeqCst);
            });
            assert_eq!(done.load(Ordering::SeqCst), 4, "every run ran once");
        };
        pass(&helpers);
        let before = cpu();
        std::thread::sleep(Duration::from_millis(300));
        let spun = cpu() - before;
        assert!(spun < 0.15, "the helper spun {spun:.3} s of 0.3 s after a pass (spin time 0.02 s)");
        assert_eq!(free.load(Ordering::SeqCst), 1, "the helper's token came back");
        // Spinning after a pass, the helper gives its token to a stage that waits for one,
        // well before its spin time ends.
        let mut handed = false;
        for _ in 0..20 {
            pass(&helpers);
            wanted.store(1, Ordering::SeqCst);
            let clock = std::time::Instant::now();
            while free.load(Ordering::SeqCst) == 0 && clock.elapsed() < Duration::from_millis(50) {
                std::hint::spin_loop();
            }
            wanted.store(0, Ordering::SeqCst);
            if clock.elapsed() < Duration::from_millis(10) && free.load(Ordering::SeqCst) == 1 {
                handed = true;
                break;
            }
        }
        assert!(handed, "a waiting stage never got the spinning helper's token before its spin time ended");
        std::thread::sleep(Duration::from_millis(50));
        free.store(0, Ordering::SeqCst);
        pass(&helpers);
        let before = cpu();
        std::thread::sleep(Duration::from_millis(300));
        let spun = cpu() - before;
        assert!(spun < 0.01, "the helper spun {spun:.3} s while no token was free");
    }

    /// Outside a stage, and on a stage's helpers, a pass runs on the calling thread.
    #[test]
    fn a_pass_outside_a_stage_runs_on_its_thread() {
        let me = std::thread::current().id();
        split(100, 1, |r| {
            assert_eq!(r, 0..100);
            assert_eq!(std::thread::current().id(), me);
        });
    }
}
