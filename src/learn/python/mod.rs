//! Python methods (kind `python`): a user's agent in a worker process behind the `Agent`
//! seam, the plan-time probe of its entry, and the runtime (interpreter, pipeline folder) the
//! engine hands each of its stages.

mod agent;
mod bridge;
mod config;
mod probe;
mod runtime;

pub use agent::{AGENT_FOLDER, PythonAgent};
pub use bridge::PROTOCOL;
pub use config::{ENGINE_PARAMS, INFORMED_OF_TASK_ONSETS, PythonConfig};
pub use probe::{ProbeError, PythonRecord, probe};
pub use runtime::{HOW_TO_POINT, InterpreterSource, PythonRuntime, current_runtime, with_runtime};

/// The code of a Python method's stages on the Rust side: the worker's frames, the agent
/// behind the seam, its config. The agent's own code, the worker as installed and the
/// interpreter key them through the probe's record, a parameter (`python`).
pub const COMPONENT: crate::fingerprint::Component = crate::fingerprint::Component {
    name: "learn/python",
    sources: &["src/learn/python/agent.rs", "src/learn/python/bridge.rs", "src/learn/python/config.rs"],
    crates: &["serde_json"],
};
