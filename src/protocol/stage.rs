//! The words the engine and the stages share: a stage's kind, its parameters as a sorted map,
//! its inputs, and the error it raises.

use std::collections::BTreeMap;
use std::path::PathBuf;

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
    /// Per-episode returns of a reference policy (random or scripted) on one task: the 0
    /// and 1 of normalised scores.
    Score,
    /// The training of one task replayed (its train stage's random stream), with the greedy
    /// policy evaluated every K steps: the points of an evaluation curve (`eval_every`).
    Curve,
    /// One task trained alone from the method's initial agent, then evaluated on it: the
    /// reference run that intransigence is measured against.
    Reference,
}

impl StageKind {
    /// `babble`, `init`, `train` or `eval`.
    pub fn name(&self) -> &'static str {
        match self {
            StageKind::Babble => "babble",
            StageKind::Init => "init",
            StageKind::Train => "train",
            StageKind::Eval => "eval",
            StageKind::Score => "score",
            StageKind::Curve => "curve",
            StageKind::Reference => "reference",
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
