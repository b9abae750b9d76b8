//! A benchmark of kind `gymnasium`: a sequence of Gymnasium envs, one per task, stepped in a
//! worker process (`python -m arlpipe.worker`, the `EnvMake`/`EnvTask`/`EnvReset`/`EnvStep`
//! frames) behind the [`Env`] seam, so that every learner, native or Python, runs the
//! protocol on it as on the paper's benchmarks.
//!
//! ```yaml
//! benchmarks: [minigrid]
//! bench:
//!   minigrid:
//!     kind: gymnasium
//!     tasks:
//!       - {id: "minigrid:MiniGrid-Empty-5x5-v0", wrappers: ["minigrid.wrappers:ImgObsWrapper"]}
//!       - {id: "minigrid:MiniGrid-DoorKey-5x5-v0", wrappers: ["minigrid.wrappers:ImgObsWrapper"], kwargs: {}}
//! ```
//!
//! Observations become f32 vectors the learners' byte buffers hold exactly (a uint8 Box:
//! value / 255; Discrete: one-hot; MultiBinary: 0/1), actions must be Discrete, and every task
//! must share both: the probe checks this at plan time. Every episode is reset with a seed
//! drawn from the stage's stream, so a stage's episodes follow from what it means.

use super::{BenchError, Env, ObsShape, Step, Ending};
use crate::pybridge::{Op, PythonRecord, Worker, current_runtime};
use crate::rng::StageRng;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// One task of a sequence: a Gymnasium env id (`module:EnvId` imports the module that
/// registers it), its keyword arguments, and wrappers applied in order (`FILE.py:Name`
/// beside the pipeline, or `module:Name`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GymTask {
    /// The env id, as `gymnasium.make` takes it.
    pub id: String,
    /// Keyword arguments of `gymnasium.make`.
    #[serde(default, skip_serializing_if = "serde_json::Map::is_empty")]
    pub kwargs: serde_json::Map<String, serde_json::Value>,
    /// Wrappers, innermost first.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub wrappers: Vec<String>,
}

/// The parameters of a benchmark of kind `gymnasium`, resolved: the tasks as written, and
/// what the plan-time probe found (the record that keys its stages, the shape, the caps).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GymConfig {
    /// Always `gymnasium`.
    pub kind: String,
    /// The tasks, in order.
    pub tasks: Vec<GymTask>,
    /// The step cap of an evaluation episode (default: the longest of the tasks' own caps,
    /// their spec's `max_episode_steps` or the env's `max_steps`; 1000 where none is known).
    pub eval_max_steps: usize,
    /// What its stages run (the probe's record: gymnasium's and the envs' packages'
    /// versions, the wrappers' sources, the worker, the interpreter).
    pub python: PythonRecord,
    /// Values of one flattened observation.
    pub obs_size: usize,
    /// Discrete actions.
    pub n_actions: usize,
}

impl GymConfig {
    /// The resolved config of a pipeline's `bench.<name>` of kind gymnasium (`tasks`, and
    /// optionally `eval_max_steps`) with what the engine's probe added (`python`,
    /// `obs_size`, `n_actions`, `caps`); errors name the parameter.
    pub fn resolve(params: &serde_json::Map<String, serde_json::Value>) -> Result<GymConfig, BenchError> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Written {
            kind: String,
            tasks: Vec<GymTask>,
            #[serde(default)]
            eval_max_steps: Option<usize>,
            python: PythonRecord,
            obs_size: usize,
            n_actions: usize,
            #[serde(default)]
            caps: Vec<usize>,
        }
        let w: Written = serde_json::from_value(serde_json::Value::Object(params.clone()))
            .map_err(|e| BenchError::Params(format!("a benchmark of kind gymnasium takes `tasks` (each {{id, kwargs, wrappers}}) and `eval_max_steps`: {e}")))?;
        if w.tasks.is_empty() {
            return Err(BenchError::Params("a benchmark of kind gymnasium needs at least one task in `tasks`".into()));
        }
        if w.eval_max_steps == Some(0) {
            return Err(BenchError::Params("invalid parameter `eval_max_steps` = 0: ≥ 1".into()));
        }
        let known = w.caps.iter().copied().filter(|&c| c > 0).max();
        Ok(GymConfig {
            kind: w.kind,
            tasks: w.tasks,
            eval_max_steps: w.eval_max_steps.or(known).unwrap_or(DEFAULT_EVAL_MAX_STEPS),
            python: w.python,
            obs_size: w.obs_size,
            n_actions: w.n_actions,
        })
    }
}

/// The step cap of an evaluation episode where no task says its own.
pub const DEFAULT_EVAL_MAX_STEPS: usize = 1000;

/// The code of a gymnasium benchmark's stages on the Rust side: this file and the worker's
/// frames (the envs' own code keys them through the probe's record, a parameter).
pub const COMPONENT: crate::fingerprint::Component =
    crate::fingerprint::Component { name: "bench/gymnasium", sources: &[file!(), "src/pybridge/process.rs"], crates: &[] };

fn python_err(message: impl std::fmt::Display) -> BenchError {
    BenchError::Params(format!("gymnasium: {message}"))
}

/// A task sequence in its worker.
pub struct GymEnv {
    worker: Worker,
    obs_size: usize,
    n_actions: usize,
    n_tasks: usize,
    /// A reset's error (the seam's `reset` returns none), returned by the next step.
    failed: Option<BenchError>,
}

impl std::fmt::Debug for GymEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GymEnv").field("worker", &self.worker).field("tasks", &self.n_tasks).finish()
    }
}

fn f32s(bytes: &[u8]) -> Vec<f32> {
    bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

impl GymEnv {
    /// Starts the worker of `cfg`'s tasks under the stage's Python runtime and makes task 1.
    pub fn new(cfg: &GymConfig) -> Result<GymEnv, BenchError> {
        let rt = current_runtime().ok_or_else(|| python_err("no Python runtime is set for this stage (the engine sets one for pipelines with gymnasium benchmarks)"))?;
        let mut worker = Worker::start(&rt, "gymnasium").map_err(|e| python_err(e.message))?;
        let make = serde_json::json!({"root": rt.root, "tasks": cfg.tasks});
        let reply = worker.call(Op::EnvMake, |b| b.extend_from_slice(make.to_string().as_bytes())).map_err(|e| python_err(e.message))?;
        #[derive(Deserialize)]
        struct Made {
            obs_size: usize,
            n_actions: usize,
        }
        let made: Made = serde_json::from_slice(reply).map_err(|e| python_err(format!("the worker's answer to EnvMake: {e}")))?;
        if (made.obs_size, made.n_actions) != (cfg.obs_size, cfg.n_actions) {
            return Err(python_err(format!(
                "task 1 now has {} observation values and {} actions; the plan probed {} and {} (did an env package change since?)",
                made.obs_size, made.n_actions, cfg.obs_size, cfg.n_actions
            )));
        }
        Ok(GymEnv { worker, obs_size: cfg.obs_size, n_actions: cfg.n_actions, n_tasks: cfg.tasks.len(), failed: None })
    }

}

fn observation(bytes: &[u8], obs_size: usize) -> Result<Vec<f32>, BenchError> {
    if bytes.len() != 4 * obs_size {
        return Err(python_err(format!("an observation of {} bytes, not {obs_size} values", bytes.len())));
    }
    Ok(f32s(bytes))
}

impl Env for GymEnv {
    fn reset(&mut self, rng: &mut StageRng) -> Vec<f32> {
        let seed: u64 = rng.random();
        let obs = self.worker.call(Op::EnvReset, |b| b.extend_from_slice(&seed.to_le_bytes())).map_err(|e| python_err(e.message));
        let obs_size = self.obs_size;
        match obs.and_then(|bytes| observation(bytes, obs_size)) {
            Ok(obs) => obs,
            Err(e) => {
                // the seam's reset cannot fail: the next step says why it did
                self.failed.get_or_insert(e);
                vec![0.0; self.obs_size]
            }
        }
    }

    fn step(&mut self, action: usize) -> Result<Step, BenchError> {
        if let Some(e) = self.failed.take() {
            return Err(e);
        }
        super::check_action("gymnasium", action, self.n_actions)?;
        let obs_size = self.obs_size;
        let reply = self.worker.call(Op::EnvStep, |b| b.extend_from_slice(&(action as u32).to_le_bytes())).map_err(|e| python_err(e.message))?;
        if reply.len() < 8 {
            return Err(python_err("a short answer to EnvStep"));
        }
        let (flags, reward) = (reply[0], f32::from_le_bytes([reply[4], reply[5], reply[6], reply[7]]));
        let obs = observation(&reply[8..], obs_size)?;
        let (terminal, truncated) = (flags & 1 != 0, flags & 2 != 0);
        let ending = if terminal { Some(Ending::Terminated) } else if truncated { Some(Ending::StepCap) } else { None };
        Ok(Step { obs, reward, terminal, truncated, ending })
    }

    fn set_task(&mut self, task: usize) -> Result<(), BenchError> {
        super::check_task("gymnasium", task, self.n_tasks)?;
        self.worker.call(Op::EnvTask, |b| b.extend_from_slice(&(task as u32).to_le_bytes())).map_err(|e| python_err(e.message))?;
        Ok(())
    }

    fn obs_shape(&self) -> ObsShape {
        ObsShape { height: 1, width: self.obs_size, channels: 1 }
    }

    fn n_actions(&self) -> usize {
        self.n_actions
    }

    fn n_tasks(&self) -> usize {
        self.n_tasks
    }
}
