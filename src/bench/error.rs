//! Errors of the benchmarks: bad names, indices and parameters, each naming the valid range.

/// What can go wrong when building or driving a benchmark env.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// A benchmark name that is not one of the paper's.
    #[error("unknown benchmark `{0}` (valid: lf, po, rp)")]
    UnknownBenchmark(String),
    /// A task index outside 0..n_tasks.
    #[error("task {task} out of range: {benchmark} has tasks 1..={n_tasks}")]
    TaskOutOfRange {
        /// The benchmark's short name.
        benchmark: &'static str,
        /// The task asked for (1-based, as users write it).
        task: usize,
        /// Number of tasks.
        n_tasks: usize,
    },
    /// An action outside 0..n_actions.
    #[error("action {action} out of range: {benchmark} has actions 0..{n_actions}")]
    ActionOutOfRange {
        /// The benchmark's short name.
        benchmark: &'static str,
        /// The action given.
        action: usize,
        /// Number of actions.
        n_actions: usize,
    },
    /// A parameter outside its valid range.
    #[error("invalid parameter `{name}` = {value}: {expected}")]
    InvalidParam {
        /// The parameter's name.
        name: &'static str,
        /// The value given.
        value: String,
        /// The valid range.
        expected: String,
    },
    /// A parameter that exists, but not for this benchmark.
    #[error("parameter `{name}` does not belong to benchmark {benchmark} (its parameters: {owned})")]
    NotOwned {
        /// The benchmark's short name.
        benchmark: &'static str,
        /// The parameter given.
        name: String,
        /// The benchmark's parameters, comma-separated.
        owned: String,
    },
    /// Parameters that do not parse (an unknown name, a wrong type).
    #[error("{0}")]
    Params(String),
}
