//! The clap front end: parses arguments, calls the library, maps errors to exit codes
//! (0 success, 1 a run failed, 2 usage or input error). One file per group of verbs.

mod list;
mod pipeline;
mod report;
mod sim;

use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// Options every verb takes.
#[derive(Debug, clap::Args)]
pub struct Global {
    /// Cache directory (stage outputs, manifests, leases).
    #[arg(long, global = true, env = "ARLPIPE_CACHE", default_value = "cache")]
    pub cache: PathBuf,
    /// Report output directory.
    #[arg(long, global = true, env = "ARLPIPE_REPORTS", default_value = "reports")]
    pub reports: PathBuf,
}

/// arlpipe: declarative pipelines for continual reinforcement learning experiments.
#[derive(Debug, Parser)]
#[command(name = "arlpipe", version, about)]
struct Cli {
    #[command(flatten)]
    global: Global,
    #[command(subcommand)]
    verb: Verb,
}

#[derive(Debug, Subcommand)]
enum Verb {
    /// Run a pipeline: compute every stage that is not cached, then write its reports.
    Run(pipeline::RunArgs),
    /// List every stage of a pipeline as cached / to run, with the reason, running nothing.
    Plan(pipeline::PlanArgs),
    /// Explain a stage's key field by field against the closest cached one.
    Why(pipeline::WhyArgs),
    /// Show a cached stage: manifest, outputs, timings.
    Show(pipeline::ShowArgs),
    /// Re-render a pipeline's reports from the cache without running anything.
    Report(report::ReportArgs),
    /// Remove cache entries not reachable from the named pipelines.
    Gc(pipeline::GcArgs),
    /// Run episodes of one benchmark task and write what the robot sees (PNG, GIF, CSV).
    Sim(sim::SimArgs),
    /// After a code change believed pure: re-run a sample of the re-keyed stages, and if
    /// every output is identical, carry the older entries over to the new keys.
    Accept(pipeline::AcceptArgs),
    /// The benchmarks and methods, with every parameter, its default and its meaning.
    List(list::ListArgs),
    /// Run one stage from the cache (used by cluster jobs).
    Worker(pipeline::WorkerArgs),
    /// Progress of a pipeline from the store (and the cluster, for detached runs).
    Status(pipeline::StatusArgs),
}

/// Why a verb failed, which fixes the exit code.
#[derive(Debug)]
pub enum Failure {
    /// Bad arguments or input files (exit 2).
    Usage(anyhow::Error),
    /// The work itself failed (exit 1).
    Run(anyhow::Error),
}

impl Failure {
    /// A usage error from anything displayable.
    pub fn usage(e: impl Into<anyhow::Error>) -> Self {
        Failure::Usage(e.into())
    }
    /// A run failure from anything displayable.
    pub fn run(e: impl Into<anyhow::Error>) -> Self {
        Failure::Run(e.into())
    }
}

/// Parses the command line, runs the verb and returns the process exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    let result = match cli.verb {
        Verb::Run(a) => pipeline::run(&cli.global, a),
        Verb::Plan(a) => pipeline::plan(&cli.global, a),
        Verb::Why(a) => pipeline::why(&cli.global, a),
        Verb::Show(a) => pipeline::show(&cli.global, a),
        Verb::Report(a) => report::report(&cli.global, a),
        Verb::Gc(a) => pipeline::gc(&cli.global, a),
        Verb::Sim(a) => sim::sim(&cli.global, a),
        Verb::Worker(a) => pipeline::worker(&cli.global, a),
        Verb::Accept(a) => pipeline::accept(&cli.global, a),
        Verb::List(a) => list::list(a),
        Verb::Status(a) => pipeline::status(&cli.global, a),
    };
    match result {
        Ok(()) => 0,
        Err(Failure::Usage(e)) => {
            eprintln!("error: {e:#}");
            2
        }
        Err(Failure::Run(e)) => {
            eprintln!("error: {e:#}");
            1
        }
    }
}
