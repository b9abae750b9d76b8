//! One continual-RL run: babbling, training task by task, greedy evaluation after each task,
//! and the measures `P[m][n]`, P and F of the paper (section 2.4).
//!
//! The seam to the pipeline engine is [`StageRunner`]: the engine knows stage kinds, keys and
//! the cache; the runner knows what a stage computes. Parameters cross the seam as a
//! [`ParamMap`] (name → JSON value) so the engine can hash, diff and print them without
//! knowing the typed configs of `bench` and `learn`.

mod error;
pub mod logs;
mod measures;
mod paper_stages;
pub mod run;
mod stage_params;

pub use error::ProtocolError;
pub use measures::PerformanceMatrix;
pub use paper_stages::{EvalSummary, PaperStages, TrainSummary, read_images};
pub use stage_params::{BabbleParams, EvalParams, InitParams, Method, Place, StageParams, TrainParams};

use crate::fingerprint::Component;
use crate::rng::StageRng;

/// The code of the computing stages: the stage functions, the episode loops, the
/// transition and log files, and the crates that shape those files' bytes. `mod.rs` (this
/// seam) keys nothing; `measures.rs` keys only reports ([`MEASURES`]).
pub const COMPONENT: Component = Component {
    name: "protocol",
    sources: &["src/protocol/run.rs", "src/protocol/paper_stages.rs", "src/protocol/logs.rs"],
    crates: &["polars", "zstd", "zstd-sys", "safetensors", "serde_json"],
};

/// The paper's measures P[m][n], P and F: only reports use them, so editing them re-renders
/// reports and re-runs no training.
pub const MEASURES: Component = Component { name: "protocol/measures", sources: &["src/protocol/measures.rs"], crates: &[] };
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Any error a stage raises, carried through the engine with its source chain intact.
pub type StageError = Box<dyn std::error::Error + Send + Sync>;

/// Parameters by name, as written in a pipeline (after grid expansion).
pub type ParamMap = BTreeMap<String, serde_json::Value>;

/// A parameter map as a JSON object (what typed configs deserialize from).
pub fn to_json(params: &ParamMap) -> serde_json::Map<String, serde_json::Value> {
    params.iter().map(|(k, v)| (k.clone(), v.clone())).collect()
}

/// A JSON object as a parameter map (what a typed config serializes to).
pub fn from_json(map: serde_json::Map<String, serde_json::Value>) -> ParamMap {
    map.into_iter().collect()
}

/// The computing stage kinds of design.md (reports are the engine's own kind).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StageKind {
    /// Transitions of a random policy (simulator output).
    Babble,
    /// The agent after the babbling phase (or fresh, for methods without babbling).
    Init,
    /// The agent after training task k, with its training log.
    Train,
    /// Per-episode returns of the greedy policy of a trained agent on one task.
    Eval,
}

impl StageKind {
    /// `babble`, `init`, `train` or `eval`.
    pub fn name(&self) -> &'static str {
        match self {
            StageKind::Babble => "babble",
            StageKind::Init => "init",
            StageKind::Train => "train",
            StageKind::Eval => "eval",
        }
    }
}

/// One input of a stage: the kind of the input stage and the directory of its outputs.
#[derive(Debug, Clone)]
pub struct StageInput {
    /// The input stage's kind.
    pub kind: StageKind,
    /// Its published output directory in the cache.
    pub dir: PathBuf,
}

/// What a stage kind computes, as the pipeline engine calls it.
pub trait StageRunner: Sync {
    /// Checks a method's parameters (`kind` is e.g. `arl`, `ddqn`) and fills in defaults, so
    /// the stage key sees every value; errors name the parameter and its valid range.
    fn resolve_method(&self, kind: &str, params: &ParamMap) -> Result<ParamMap, StageError>;
    /// The same for a benchmark (`lf`, `po`, `rp`) and its parameters.
    fn resolve_benchmark(&self, name: &str, params: &ParamMap) -> Result<ParamMap, StageError>;
    /// How many tasks benchmark `name` has under its resolved parameters `bench` (a
    /// pipeline's `tasks` may not exceed it).
    fn n_tasks(&self, name: &str, bench: &ParamMap) -> Result<usize, StageError>;
    /// Babbling steps of a method (resolved parameters), or `None` when the method does not
    /// babble; the engine then gives its `init` stage no `babble` input. Default: no babbling.
    fn babble_steps(&self, _method_kind: &str, _method_params: &ParamMap) -> Option<usize> {
        None
    }
    /// The code a stage runs (its files and crates key the stage, see `crate::fingerprint`);
    /// `method_kind` is the method of the chain the stage belongs to (`None` for babble).
    /// Every benchmark and method the runner accepts must be matched exhaustively: an
    /// unknown one is an error, never a fallback to another's code.
    fn components(&self, kind: StageKind, benchmark: &str, method_kind: Option<&str>) -> Result<Vec<&'static Component>, StageError>;
    /// Random-policy transitions of one benchmark (stage kind `babble`).
    fn babble(&self, p: &BabbleParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError>;
    /// The agent after babbling, or fresh (stage kind `init`).
    fn init(&self, p: &InitParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError>;
    /// The agent after training one task, with its logs (stage kind `train`).
    fn train(&self, p: &TrainParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError>;
    /// Greedy episodes of a trained agent on one task (stage kind `eval`).
    fn eval(&self, p: &EvalParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError>;

    /// Computes one stage: reads `inputs`, writes its outputs into `out_dir` (an empty
    /// temporary directory the engine publishes afterwards), drawing randomness from `rng`.
    /// The one dispatch by stage kind is [`StageRunner::dispatch`]; a runner may wrap it.
    fn run(&self, params: &StageParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError> {
        self.dispatch(params, inputs, out_dir, rng)
    }

    /// Calls the method of the stage kind of `params`.
    fn dispatch(&self, params: &StageParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError> {
        match params {
            StageParams::Babble(p) => self.babble(p, inputs, out_dir, rng),
            StageParams::Init(p) => self.init(p, inputs, out_dir, rng),
            StageParams::Train(p) => self.train(p, inputs, out_dir, rng),
            StageParams::Eval(p) => self.eval(p, inputs, out_dir, rng),
        }
    }
}
