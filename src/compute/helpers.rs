//! The helper threads that join a stage's split passes: a pass's runs and who claims them
//! ([`Runs`]), the spinning helpers of one [`Cores`](super::Cores) ([`Spinners`]), and the
//! same claiming over a rayon pool for the Python binding's vectorised env ([`on_helpers`]).

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::Instant;

/// Takes one of the `free` tokens, if there is one.
pub(super) fn try_take_one(free: &AtomicUsize) -> bool {
    free.fetch_update(Ordering::AcqRel, Ordering::Acquire, |f| f.checked_sub(1)).is_ok()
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
pub(super) struct Spinners {
    shared: Arc<Offers>,
    pub(super) threads: Vec<std::thread::JoinHandle<()>>,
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
    pub(super) fn start(n: usize, free: Arc<AtomicUsize>, wanted: Arc<AtomicUsize>, spin: std::time::Duration) -> Option<Spinners> {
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
    pub(super) fn run(&self, helpers: usize, runs: usize, f: &(dyn Fn(usize) + Sync)) -> (f64, usize) {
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
