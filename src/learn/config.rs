//! The method configuration the protocol builds from a pipeline's `kind` and `params`, and the
//! constructors of agents from it or from a checkpoint.

use super::arl::{ArlAgent, ArlConfig};
use super::dqn::{DqnAgent, DqnConfig, DqnVariant, ReplayKind};
use super::python::{PythonAgent, PythonConfig};
use super::{Agent, LearnError, invalid};
use crate::rng::StageRng;
use serde_json::{Map, Value};
use std::path::Path;

/// A method's full configuration: its kind and every parameter, defaults filled in.
#[derive(Debug, Clone, PartialEq)]
pub enum MethodConfig {
    /// DQN without target network (kind `dqn`).
    Dqn(DqnConfig),
    /// Double DQN (kind `ddqn`), with ER or PER of M transitions.
    Ddqn(DqnConfig),
    /// Sequential fine-tuning (kind `sft`): double DQN, no buffer, lr / 10.
    Sft(DqnConfig),
    /// Adiabatic reinforcement learning (kind `arl`).
    Arl(ArlConfig),
    /// A user's Python agent (kind `python`).
    Python(PythonConfig),
}

fn parse<T: serde::de::DeserializeOwned + serde::Serialize>(kind: &str, defaults: &T, params: &Map<String, Value>) -> Result<T, LearnError> {
    let perr = |e: serde_json::Error| LearnError::Params { kind: kind.to_string(), message: e.to_string() };
    let Value::Object(mut merged) = serde_json::to_value(defaults).map_err(perr)? else {
        return Err(LearnError::Params { kind: kind.into(), message: "defaults are not a map".into() });
    };
    for (k, v) in params {
        merged.insert(k.clone(), v.clone());
    }
    serde_json::from_value(Value::Object(merged)).map_err(perr)
}

impl MethodConfig {
    /// Builds and checks the config of `kind` (`dqn`, `ddqn`, `sft`, `arl`) from `params`;
    /// unknown kinds and parameters are errors naming the valid ones.
    pub fn from_parts(kind: &str, params: &Map<String, Value>) -> Result<MethodConfig, LearnError> {
        let cfg = match kind.parse::<MethodKind>()? {
            MethodKind::Dqn => MethodConfig::Dqn(parse(kind, &DqnConfig::default(), params)?),
            MethodKind::Ddqn => MethodConfig::Ddqn(parse(kind, &DqnConfig::default(), params)?),
            MethodKind::Sft => MethodConfig::Sft(parse(kind, &DqnConfig::sft_default(), params)?),
            MethodKind::Arl => MethodConfig::Arl(parse(kind, &ArlConfig::default(), params)?),
            MethodKind::Python => MethodConfig::Python(PythonConfig::from_params(params)?),
        };
        cfg.check()?;
        Ok(cfg)
    }

    /// Every parameter with defaults filled in (what the pipeline hashes).
    pub fn to_params(&self) -> Map<String, Value> {
        let v = match self {
            MethodConfig::Dqn(c) | MethodConfig::Ddqn(c) | MethodConfig::Sft(c) => serde_json::to_value(c),
            MethodConfig::Arl(c) => serde_json::to_value(c),
            MethodConfig::Python(c) => serde_json::to_value(c),
        };
        match v {
            Ok(Value::Object(m)) => m,
            _ => Map::new(),
        }
    }

    /// The method kind: `dqn`, `ddqn`, `sft` or `arl`.
    pub fn kind(&self) -> &'static str {
        let kind = match self {
            MethodConfig::Dqn(_) => MethodKind::Dqn,
            MethodConfig::Ddqn(_) => MethodKind::Ddqn,
            MethodConfig::Sft(_) => MethodKind::Sft,
            MethodConfig::Arl(_) => MethodKind::Arl,
            MethodConfig::Python(_) => MethodKind::Python,
        };
        kind.name()
    }

    /// Rejects invalid values, naming the parameter and its valid range.
    pub fn check(&self) -> Result<(), LearnError> {
        match self {
            MethodConfig::Dqn(c) | MethodConfig::Ddqn(c) => c.check(),
            MethodConfig::Sft(c) => {
                c.check()?;
                if !matches!(c.replay, ReplayKind::None | ReplayKind::Window) {
                    return Err(invalid("replay", format!("{:?}", c.replay).to_lowercase(), "none or window for sft (use ddqn for a buffer)"));
                }
                Ok(())
            }
            MethodConfig::Arl(c) => c.check(),
            MethodConfig::Python(c) => c.check(),
        }
    }

    /// Steps of random-policy babbling before the first task (ARL only).
    pub fn babble_steps(&self) -> Option<usize> {
        match self {
            MethodConfig::Arl(c) => Some(c.babble_steps),
            _ => None,
        }
    }

    /// Whether the protocol tells the agent where tasks start (the baselines may reset
    /// exploration there, paper 2.2; ARL is never told).
    pub fn informed_of_task_onsets(&self) -> bool {
        match self {
            MethodConfig::Dqn(_) | MethodConfig::Ddqn(_) | MethodConfig::Sft(_) => super::dqn::INFORMED_OF_TASK_ONSETS,
            MethodConfig::Arl(_) => super::arl::INFORMED_OF_TASK_ONSETS,
            MethodConfig::Python(_) => super::python::INFORMED_OF_TASK_ONSETS,
        }
    }

    /// ε of ε-greedy at step `step_in_task` of task `task` (0-based) of `task_steps` steps
    /// (each learner's schedule: [`DqnConfig::epsilon`], [`ArlConfig::epsilon`]).
    pub fn epsilon(&self, task: usize, step_in_task: usize, task_steps: usize) -> f32 {
        match self {
            MethodConfig::Dqn(c) | MethodConfig::Ddqn(c) | MethodConfig::Sft(c) => c.epsilon(task, step_in_task, task_steps),
            MethodConfig::Arl(c) => c.epsilon(task, step_in_task, task_steps),
            MethodConfig::Python(c) => c.epsilon(task, step_in_task, task_steps),
        }
    }
}

/// The method kinds, the one exhaustive list: parsing a pipeline's `kind:`, the code that
/// keys a method's stages, and the registration test all go through it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum MethodKind {
    /// DQN without target network.
    Dqn,
    /// Double DQN with ER or PER.
    Ddqn,
    /// Sequential fine-tuning.
    Sft,
    /// Adiabatic reinforcement learning.
    Arl,
    /// A user's Python agent.
    Python,
}

impl MethodKind {
    /// Every kind.
    pub const ALL: [MethodKind; 5] = [MethodKind::Dqn, MethodKind::Ddqn, MethodKind::Sft, MethodKind::Arl, MethodKind::Python];

    /// The pipeline name (`dqn`, `ddqn`, `sft`, `arl`, `python`).
    pub fn name(&self) -> &'static str {
        match self {
            MethodKind::Dqn => "dqn",
            MethodKind::Ddqn => "ddqn",
            MethodKind::Sft => "sft",
            MethodKind::Arl => "arl",
            MethodKind::Python => "python",
        }
    }

    /// The learner's own code (its stages are keyed by it and `learn::COMPONENT`).
    pub fn component(&self) -> &'static crate::fingerprint::Component {
        match self {
            MethodKind::Dqn | MethodKind::Ddqn | MethodKind::Sft => &super::dqn::COMPONENT,
            MethodKind::Arl => &super::arl::COMPONENT,
            MethodKind::Python => &super::python::COMPONENT,
        }
    }
}

impl std::str::FromStr for MethodKind {
    type Err = LearnError;

    fn from_str(s: &str) -> Result<MethodKind, LearnError> {
        MethodKind::ALL.into_iter().find(|k| k.name() == s).ok_or_else(|| LearnError::UnknownKind { kind: s.to_string() })
    }
}

/// A fresh agent of `cfg` for observations of `obs_len` values and `n_actions` actions.
pub fn make_agent(cfg: &MethodConfig, obs_len: usize, n_actions: usize, rng: &mut StageRng) -> Result<Box<dyn Agent>, LearnError> {
    cfg.check()?;
    Ok(match cfg {
        MethodConfig::Dqn(c) => Box::new(DqnAgent::new(DqnVariant::Dqn, c, obs_len, n_actions, rng)?),
        MethodConfig::Ddqn(c) => Box::new(DqnAgent::new(DqnVariant::Ddqn, c, obs_len, n_actions, rng)?),
        MethodConfig::Sft(c) => Box::new(DqnAgent::new(DqnVariant::Sft, c, obs_len, n_actions, rng)?),
        MethodConfig::Arl(c) => Box::new(ArlAgent::new(c, obs_len, n_actions, rng)?),
        MethodConfig::Python(c) => Box::new(PythonAgent::new(c, obs_len, n_actions, rng)?),
    })
}

impl MethodConfig {
    /// The agent this config describes, restored from the checkpoint in `dir` (a train
    /// stage's parent): the parameters are this config's, parsed once by the stage; the
    /// checkpoint must hold the same ones. Only a Python agent draws from `rng` (its seed:
    /// the native learners' checkpoints hold their generators' states).
    pub fn resume(&self, dir: &Path, rng: &mut StageRng) -> Result<Box<dyn Agent>, LearnError> {
        Ok(match self {
            MethodConfig::Dqn(c) => Box::new(DqnAgent::resume(dir, DqnVariant::Dqn, c)?),
            MethodConfig::Ddqn(c) => Box::new(DqnAgent::resume(dir, DqnVariant::Ddqn, c)?),
            MethodConfig::Sft(c) => Box::new(DqnAgent::resume(dir, DqnVariant::Sft, c)?),
            MethodConfig::Arl(c) => Box::new(ArlAgent::resume(dir, c)?),
            MethodConfig::Python(c) => Box::new(PythonAgent::resume(dir, c, rng)?),
        })
    }
}

#[derive(serde::Deserialize)]
struct KindOnly {
    kind: String,
}

/// Restores the agent saved in `dir` (its `agent.json` says which kind, and its parameters),
/// where no stage parameters say what it is (an eval stage, a user's script).
pub fn load_agent(dir: &Path) -> Result<Box<dyn Agent>, LearnError> {
    let meta: KindOnly = super::checkpoint::read_meta(dir)?;
    match meta.kind.as_str() {
        "dqn" | "ddqn" | "sft" => Ok(Box::new(DqnAgent::load(dir)?)),
        "arl" => Ok(Box::new(ArlAgent::load(dir)?)),
        "python" => Ok(Box::new(PythonAgent::load(dir)?)),
        other => Err(super::checkpoint::invalid(dir, format!("unknown agent kind `{other}`"))),
    }
}
