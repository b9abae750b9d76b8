//! A pass cut into blocks whose boundaries depend only on its shape, and run on the stage's
//! thread and the helpers that join it ([`split`], [`split_items`]); [`Shared`] is the output
//! the blocks write in disjoint parts.

use super::cores::{StageThreads, current};
use super::helpers::Spinners;
use std::ops::Range;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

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

/// [`Spinners::run`] over `runs` of blocks, the helpers' CPU time counted to `stage`;
/// returns how many helpers joined.
fn run_on_helpers(helpers: &Spinners, stage: &Arc<StageThreads>, runs: Vec<Range<usize>>, f: &(dyn Fn(Range<usize>) + Sync)) -> usize {
    let (cpu, joined) = helpers.run(runs.len().saturating_sub(1), runs.len(), &|i| f(runs[i].clone()));
    stage.helper_cpu_ns.fetch_add((cpu * 1e9) as u64, Ordering::AcqRel);
    joined
}

/// A pointer that blocks of one pass share to write disjoint parts of one output.
#[derive(Clone, Copy)]
pub(crate) struct Shared<T>(pub *mut T);
// SAFETY: [`split`]'s callers write through it only at the elements of their own blocks,
// which no other block touches, and read nothing another block writes.
unsafe impl<T> Send for Shared<T> {}
// SAFETY: as for Send: the blocks that share it touch disjoint elements.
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
    use super::cores::Cores;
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
    use crate::compute::cores::*;
    use std::sync::atomic::AtomicUsize;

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
