//! Python methods (kind `python`): a user's agent in a worker process behind the `Agent`
//! seam, and its parameters. The worker, the probe of its entry and the runtime the engine
//! hands each of its stages are `crate::pybridge`'s.

mod agent;
mod config;

pub use agent::{AGENT_FOLDER, PythonAgent};
pub use config::{ENGINE_PARAMS, INFORMED_OF_TASK_ONSETS, PythonConfig};

/// The code of a Python method's stages on the Rust side: the agent behind the seam, its
/// config, the worker's frames. The agent's own code, the worker as installed and the
/// interpreter key them through the probe's record, a parameter (`python`).
pub const COMPONENT: crate::fingerprint::Component = crate::fingerprint::Component {
    name: "learn/python",
    sources: &["src/learn/python/agent.rs", "src/learn/python/config.rs", "src/pybridge/process.rs"],
    crates: &["serde_json"],
};
