//! Ctrl-C during `arlpipe run` (local executor): the first one stops the run cleanly (no
//! stage starts, this process's leases and temp dirs are released, one line says what
//! finished, what was interrupted and that the next run resumes, exit code 130); a second
//! one ends the process at once, as Ctrl-C does without a handler.

use arlpipe::pipeline::exec::{Interrupt, Interrupted};
use signal_hook::consts::SIGINT;
use signal_hook::SigId;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// The exit code of a run stopped by Ctrl-C (128 + SIGINT, what a shell reports).
pub const EXIT_INTERRUPTED: i32 = 130;

/// The SIGINT handlers of one local run; dropped, they are removed again (the default
/// action, ending the process, returns for what follows the stages: the reports).
pub struct OnCtrlC {
    flag: Arc<AtomicBool>,
    ids: Vec<SigId>,
}

impl OnCtrlC {
    /// Installs the handlers; `None` (Ctrl-C keeps its default action) where they cannot be.
    pub fn install() -> Option<OnCtrlC> {
        let flag = Arc::new(AtomicBool::new(false));
        // The second Ctrl-C (the flag already set) exits at once; the first sets the flag.
        // This order is signal-hook's documented pattern for it.
        let second = signal_hook::flag::register_conditional_shutdown(SIGINT, EXIT_INTERRUPTED, Arc::clone(&flag)).ok()?;
        let first = match signal_hook::flag::register(SIGINT, Arc::clone(&flag)) {
            Ok(id) => id,
            Err(_) => {
                signal_hook::low_level::unregister(second);
                return None;
            }
        };
        Some(OnCtrlC { flag, ids: vec![second, first] })
    }

    /// What the local executor watches.
    pub fn interrupt(&self) -> Interrupt {
        Interrupt { flag: Arc::clone(&self.flag), stop }
    }
}

impl Drop for OnCtrlC {
    fn drop(&mut self) {
        for id in self.ids.drain(..) {
            signal_hook::low_level::unregister(id);
        }
        // Ctrl-C after the last stage finished, before the run returned (it may have been
        // writing the reports).
        if self.flag.load(Ordering::Relaxed) {
            eprintln!("interrupted: every stage of the run had finished and is cached; the reports may be incomplete (`arlpipe report FILE` writes them again)");
            std::process::exit(EXIT_INTERRUPTED);
        }
    }
}

/// The line an interrupted run ends with, then the exit.
fn stop(s: &Interrupted) -> ! {
    eprintln!("{}", line(s));
    std::process::exit(EXIT_INTERRUPTED);
}

/// `interrupted: 5 stages finished (cached), 2 interrupted (…), 24 not started; run the same
/// command again to resume: it computes only what is missing`.
pub fn line(s: &Interrupted) -> String {
    let running = match s.interrupted.as_slice() {
        [] => String::new(),
        ids => {
            let some: Vec<&str> = ids.iter().take(3).map(String::as_str).collect();
            format!(" ({}{})", some.join(", "), if ids.len() > 3 { ", …" } else { "" })
        }
    };
    format!(
        "interrupted: {} stage(s) finished this run and are cached, {} interrupted{running} (nothing of theirs kept), {} not started; leases and temp folders released. Run the same command again to resume: it computes only what is missing",
        s.computed,
        s.interrupted.len(),
        s.not_started
    )
}
