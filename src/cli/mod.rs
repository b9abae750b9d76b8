//! The clap front end: parses arguments, calls the library, maps errors to exit codes
//! (0 success, 1 a run failed, 2 usage or input error). One file per group of verbs.

mod cache_status;
mod calibrate;
mod global;
mod interrupt;
mod list;
mod pipeline;
mod report;
mod session;
mod sim;

pub use global::{Failure, Global, Places};

use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// The same flags before the verb, for every verb.
#[derive(Debug, clap::Args)]
struct TopPlaces {
    /// Cache directory (stage outputs, manifests, leases).
    #[arg(long, env = "ARLPIPE_CACHE", default_value = "cache")]
    cache: PathBuf,
    /// Report output directory.
    #[arg(long, env = "ARLPIPE_REPORTS", default_value = "reports")]
    reports: PathBuf,
}

/// arlpipe: declarative pipelines for continual reinforcement learning experiments.
#[derive(Debug, Parser)]
#[command(name = "arlpipe", version = arlpipe::VERSION, about)]
struct Cli {
    #[command(flatten)]
    top: TopPlaces,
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
    /// The P/F tables of several pipelines side by side, from the cache (`--out DIR` keeps
    /// them as Markdown, CSV and LaTeX); nothing is computed.
    Compare(report::CompareArgs),
    /// Remove cache entries not reachable from the named pipelines.
    Gc(pipeline::GcArgs),
    /// Run episodes of one benchmark task and write what the robot sees (PNG, GIF, CSV).
    Sim(sim::SimArgs),
    /// After a code change believed pure: re-run a sample of the re-keyed stages, and if
    /// every output is identical, carry the older entries over to the new keys.
    Accept(pipeline::AcceptArgs),
    /// The benchmarks and methods, with every parameter, its default and its meaning.
    List(list::ListArgs),
    /// Measure this machine's yardstick (single-thread f32 product, GFLOP/s) and keep it in
    /// the cache.
    Calibrate(calibrate::CalibrateArgs),
    /// Run one stage from the cache (used by cluster jobs).
    Worker(pipeline::WorkerArgs),
    /// Progress of a pipeline from the store (and the cluster, for detached runs).
    Status(pipeline::StatusArgs),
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
    let places = match &cli.verb {
        Verb::Run(a) => Some(&a.places),
        Verb::Plan(a) => Some(&a.places),
        Verb::Why(a) => Some(&a.places),
        Verb::Show(a) => Some(&a.places),
        Verb::Report(a) => Some(&a.places),
        Verb::Compare(a) => Some(&a.places),
        Verb::Gc(a) => Some(&a.places),
        Verb::Worker(a) => Some(&a.places),
        Verb::Accept(a) => Some(&a.places),
        Verb::Status(a) => Some(&a.places),
        Verb::Calibrate(a) => Some(&a.places),
        Verb::Sim(_) | Verb::List(_) => None,
    };
    // a verb's own flag wins over the top-level one, which is the env or the default
    let global = Global {
        cache: places.and_then(|p| p.cache.clone()).unwrap_or_else(|| cli.top.cache.clone()),
        reports: places.and_then(|p| p.reports.clone()).unwrap_or_else(|| cli.top.reports.clone()),
    };
    let result = match cli.verb {
        Verb::Run(a) => pipeline::run(&global, a),
        Verb::Plan(a) => pipeline::plan(&global, a),
        Verb::Why(a) => pipeline::why(&global, a),
        Verb::Show(a) => pipeline::show(&global, a),
        Verb::Report(a) => report::report(&global, a),
        Verb::Compare(a) => report::compare(&global, a),
        Verb::Gc(a) => pipeline::gc(&global, a),
        Verb::Sim(a) => sim::sim(&global, a),
        Verb::Worker(a) => pipeline::worker(&global, a),
        Verb::Accept(a) => pipeline::accept(&global, a),
        Verb::List(a) => list::list(a),
        Verb::Calibrate(a) => calibrate::calibrate(&global, a),
        Verb::Status(a) => pipeline::status(&global, a),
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
