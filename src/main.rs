//! The `arlpipe` binary: a thin front end over the library (see `cli.rs`).

mod cli;

fn main() {
    std::process::exit(cli::main());
}
