//! The `arlpipe` binary: a thin front end over the library (see `cli/mod.rs`).
#![warn(clippy::undocumented_unsafe_blocks, clippy::missing_safety_doc)]

mod cli;

fn main() {
    // Rust ignores SIGPIPE, which turns `arlpipe gc … | head -3` into a panic on the next
    // print; the default action ends the process quietly, as every Unix tool does.
    #[cfg(unix)]
    // SAFETY: called once at start, before any thread exists; SIG_DFL is a valid handler.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    std::process::exit(cli::main());
}
