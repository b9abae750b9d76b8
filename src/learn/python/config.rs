//! The configuration of a Python method (kind `python`): the agent's entry and the probe's
//! record of what it runs, the protocol's ε schedule, and the agent's own parameters, which
//! the engine passes through as the pipeline wrote them.

use crate::pybridge::PythonRecord;
use crate::learn::{LearnError, explore, invalid};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// Names of a Python method's parameters that the engine owns; every other parameter is the
/// agent's.
pub const ENGINE_PARAMS: [&str; 5] = ["entry", "python", "eps_first", "eps_later", "eps_end"];

/// A Python method's full configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PythonConfig {
    /// `FILE.py:Name` (beside the pipeline) or `package.module:Name`.
    pub entry: String,
    /// What its stages run (filled in by the engine's probe at plan time; a checkpoint leaves
    /// it out, as a native one holds no code fingerprint, so a pure refactor of the agent
    /// keeps its bytes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub python: Option<PythonRecord>,
    /// ε at the start of the first task (the baselines' schedule, paper 2.2: 1.0).
    #[serde(default = "eps_first")]
    pub eps_first: f32,
    /// ε at the start of later tasks (paper: 0.5).
    #[serde(default = "eps_later")]
    pub eps_later: f32,
    /// ε at the end of each task (paper: 0.2).
    #[serde(default = "eps_end")]
    pub eps_end: f32,
    /// The agent's own parameters, as the pipeline wrote them (after its grid).
    #[serde(flatten)]
    pub params: Map<String, Value>,
}

fn eps_first() -> f32 {
    1.0
}
fn eps_later() -> f32 {
    0.5
}
fn eps_end() -> f32 {
    0.2
}

impl PythonConfig {
    /// Parses a Python method's parameters; `entry` and `python` come from the engine.
    pub fn from_params(params: &Map<String, Value>) -> Result<PythonConfig, LearnError> {
        for needed in ["entry", "python"] {
            if !params.contains_key(needed) {
                return Err(LearnError::Params { kind: "python".into(), message: format!("`{needed}` is missing (a method of kind python names its agent with `entry: FILE.py:Name`)") });
            }
        }
        PythonConfig::from_checkpoint(params)
    }

    /// Parses the parameters a checkpoint holds (no `python` record).
    pub fn from_checkpoint(params: &Map<String, Value>) -> Result<PythonConfig, LearnError> {
        let cfg: PythonConfig = serde_json::from_value(Value::Object(params.clone()))
            .map_err(|e| LearnError::Params { kind: "python".into(), message: e.to_string() })?;
        cfg.check()?;
        Ok(cfg)
    }

    /// This config as a checkpoint holds it: without the probe's record.
    pub fn as_written(&self) -> PythonConfig {
        PythonConfig { python: None, ..self.clone() }
    }

    /// The engine's own parameters at their defaults (the ε schedule), for `arlpipe list`.
    pub fn schedule_defaults() -> Map<String, Value> {
        [("eps_first", eps_first()), ("eps_later", eps_later()), ("eps_end", eps_end())]
            .into_iter()
            .map(|(k, v)| (k.to_string(), Value::from(v)))
            .collect()
    }

    /// Rejects an ε outside [0, 1].
    pub fn check(&self) -> Result<(), LearnError> {
        for (name, v) in [("eps_first", self.eps_first), ("eps_later", self.eps_later), ("eps_end", self.eps_end)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(invalid(name, v, "in [0, 1]"));
            }
        }
        Ok(())
    }

    /// ε at step `step_in_task` of task `task` (0-based): the baselines' schedule.
    pub fn epsilon(&self, task: usize, step_in_task: usize, task_steps: usize) -> f32 {
        explore::per_task(self.eps_first, self.eps_later, self.eps_end, task, step_in_task, task_steps)
    }
}

/// A Python agent is told where tasks start (its `on_task_start`, where it has one), as the
/// baselines are: it may ignore it.
pub const INFORMED_OF_TASK_ONSETS: bool = true;
