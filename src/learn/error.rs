//! What goes wrong in a learner: an invalid parameter, a diverged training, a checkpoint
//! that cannot be read or written.

/// An [`LearnError::InvalidParam`] for parameter `name` with `value` and its valid range.
pub(crate) fn invalid(name: &'static str, value: impl std::fmt::Display, expected: impl Into<String>) -> LearnError {
    LearnError::InvalidParam { name, value: value.to_string(), expected: expected.into() }
}

/// Errors of the learners: invalid parameters, diverged training, unreadable checkpoints.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    /// A parameter outside its valid range.
    #[error("invalid parameter `{name}` = {value}: {expected}")]
    InvalidParam {
        /// The parameter's name as in the YAML/paper.
        name: &'static str,
        /// The value given.
        value: String,
        /// The valid range or choices.
        expected: String,
    },
    /// A method kind that does not exist.
    #[error("unknown method kind `{kind}`; valid kinds: dqn, ddqn, sft, arl, python")]
    UnknownKind {
        /// The kind given.
        kind: String,
    },
    /// Parameters that do not parse for the kind (unknown name, wrong type).
    #[error("parameters of `{kind}`: {message}")]
    Params {
        /// The method kind.
        kind: String,
        /// What is wrong, listing the valid parameter names where one is unknown.
        message: String,
    },
    /// Training produced a NaN or infinite value.
    #[error("training diverged at step {step}: {what} is {value}")]
    Diverged {
        /// The agent's step counter when it happened.
        step: u64,
        /// What became non-finite (e.g. "TD loss").
        what: &'static str,
        /// The value (NaN or inf).
        value: f32,
    },
    /// A Python method's worker failed: its agent raised (the message holds the traceback),
    /// or the process could not start or died.
    #[error("python agent `{entry}`: {message}")]
    Python {
        /// The method's entry (`agents/linear_q.py:Agent`).
        entry: String,
        /// What happened, with the traceback and the tail of the worker's stderr.
        message: String,
    },
    /// A checkpoint could not be read or written.
    #[error("checkpoint {path}: {message}")]
    Checkpoint {
        /// The file or directory.
        path: String,
        /// What went wrong.
        message: String,
    },
}
