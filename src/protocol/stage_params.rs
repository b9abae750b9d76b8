//! The typed parameters of each stage kind: what `pipeline/graph.rs` builds and serialises
//! into a stage's key record, and what stage runners parse once, back from the record.
//!
//! Serialised, a value is a flat JSON object (the fields of [`Place`] flattened in), whose
//! canonical encoding is part of the stage key; so a field's name and form is part of every
//! key, and renaming one re-keys every stage of that kind.

use super::{ParamMap, StageError, StageKind};
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Where a stage sits: benchmark, its resolved parameters, and the pipeline seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Place {
    /// Benchmark name (`lf`, `po`, `rp`, `toy`).
    pub benchmark: String,
    /// The benchmark's resolved parameters (defaults filled in by the runner).
    pub bench: Value,
    /// The pipeline seed.
    pub seed: u64,
}

/// The method of a chain: its kind and resolved parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Method {
    /// `dqn`, `ddqn`, `sft`, `arl`, `toy_sum`, …
    pub method_kind: String,
    /// Resolved parameters (defaults filled in).
    pub method: Value,
}

/// What a learner stores as a transition's `done` when a step cap (not the benchmark's
/// terminal rule) ends an episode: LF's `max_episode_steps` in training.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Truncation {
    /// The transition is not terminal: the target bootstraps from o_{t+1} (the paper is
    /// silent; the correct rule for a time limit that is not part of the task).
    #[default]
    Bootstrap,
    /// The transition is terminal: no bootstrap (the authors' runs store `terminated or
    /// truncated` as done for every learner, RLAgent.py:206).
    Terminal,
}

impl Truncation {
    /// True for the default rule (left out of a stage's parameters, so stages from before
    /// the rule was a parameter keep their keys).
    pub fn is_default(&self) -> bool {
        *self == Truncation::Bootstrap
    }

    /// What a `truncation:` value may say.
    pub const VALUES: &'static str =
        "valid values are `bootstrap` (default: a step cap is not terminal) and `terminal` (the authors' runs: done = terminated or truncated)";

    /// The rule a `truncation:` value names.
    pub fn parse(v: &str) -> Option<Truncation> {
        match v {
            "bootstrap" => Some(Truncation::Bootstrap),
            "terminal" => Some(Truncation::Terminal),
            _ => None,
        }
    }

    /// The `done` a learner stores for a step that ended `terminal` or `truncated`.
    pub fn done(&self, terminal: bool, truncated: bool) -> bool {
        terminal || (truncated && *self == Truncation::Terminal)
    }
}

/// `babble`: `steps` random-policy transitions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BabbleParams {
    /// Where.
    #[serde(flatten)]
    pub place: Place,
    /// Env steps of babbling.
    pub steps: usize,
    /// The `done` of a truncated step ([`Truncation`]; left out at its default).
    #[serde(default, skip_serializing_if = "Truncation::is_default")]
    pub truncation: Truncation,
}

/// `init`: the agent of a method after babbling (or fresh).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitParams {
    /// Where.
    #[serde(flatten)]
    pub place: Place,
    /// Which method.
    #[serde(flatten)]
    pub method: Method,
}

/// `train`: the agent after training task `task` of the benchmark's `tasks`.
///
/// The run's number of tasks is not a parameter: nothing a train stage computes depends on
/// it (the ε schedules restart per task, ARL is not told of tasks at all), so a run
/// extended from `tasks: 2` to `tasks: 3` reuses every stage it computed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainParams {
    /// Where.
    #[serde(flatten)]
    pub place: Place,
    /// Which method.
    #[serde(flatten)]
    pub method: Method,
    /// The task trained (1-based).
    pub task: usize,
    /// The benchmark's number of tasks under its parameters (4 for lf, po and rp), which
    /// every run length shares. It held the run's number of tasks until that was found to
    /// re-key every stage of an extended run; it is kept, with the benchmark's count, so that
    /// the stages of runs over all of a benchmark's tasks (the paper's) keep their keys'
    /// random streams, and `arlpipe accept` can carry their cache over.
    pub tasks: usize,
    /// Env steps per task.
    pub task_steps: usize,
    /// The `done` of a truncated step ([`Truncation`]; left out at its default).
    #[serde(default, skip_serializing_if = "Truncation::is_default")]
    pub truncation: Truncation,
}

/// `eval`: greedy episodes on task `task` of the agent its input holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalParams {
    /// Where.
    #[serde(flatten)]
    pub place: Place,
    /// The task evaluated (1-based).
    pub task: usize,
    /// Episodes.
    pub episodes: usize,
}

/// A policy that scores a task for reference, without learning.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReferencePolicy {
    /// Uniformly random actions: a normalised score of 0.
    Random,
    /// The benchmark's scripted controller (privileged scene): a normalised score of 1.
    Scripted,
}

impl ReferencePolicy {
    /// Both, in the order they are listed.
    pub const ALL: [ReferencePolicy; 2] = [ReferencePolicy::Random, ReferencePolicy::Scripted];

    /// `random` or `scripted`.
    pub fn name(&self) -> &'static str {
        match self {
            ReferencePolicy::Random => "random",
            ReferencePolicy::Scripted => "scripted",
        }
    }
}

/// `score`: episodes of a reference policy on task `task`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScoreParams {
    /// Where.
    #[serde(flatten)]
    pub place: Place,
    /// The policy.
    pub policy: ReferencePolicy,
    /// The task scored (1-based).
    pub task: usize,
    /// Episodes.
    pub episodes: usize,
}

/// `curve`: the training of task `task` replayed from the same parent with the train stage's
/// random stream, evaluating the greedy policy on tasks 1..=`evaluated` every `every` steps.
/// The first six fields are the train stage's, spelt out rather than a flattened
/// [`TrainParams`]: that one denies unknown fields, which would refuse the last three.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurveParams {
    /// Where.
    #[serde(flatten)]
    pub place: Place,
    /// Which method.
    #[serde(flatten)]
    pub method: Method,
    /// The task trained (1-based).
    pub task: usize,
    /// The benchmark's number of tasks (as the train stage's).
    pub tasks: usize,
    /// Env steps per task.
    pub task_steps: usize,
    /// The `done` of a truncated step (as the train stage's; left out at its default).
    #[serde(default, skip_serializing_if = "Truncation::is_default")]
    pub truncation: Truncation,
    /// Env steps between evaluations (`defaults.eval_every`); the last is at `task_steps`.
    pub every: usize,
    /// Greedy episodes of each evaluation.
    pub episodes: usize,
    /// Tasks 1..=this are evaluated (the task trained, or every task with `eval_tasks: all`).
    pub evaluated: usize,
}

impl CurveParams {
    /// The curve of train stage `t`: every `every` steps, `episodes` episodes on tasks
    /// 1..=`evaluated`.
    pub fn of(t: TrainParams, every: usize, episodes: usize, evaluated: usize) -> CurveParams {
        CurveParams {
            place: t.place,
            method: t.method,
            task: t.task,
            tasks: t.tasks,
            task_steps: t.task_steps,
            truncation: t.truncation,
            every,
            episodes,
            evaluated,
        }
    }
}

/// `reference`: task `task` trained alone, as the first task of the initial agent its input
/// holds (ε from `eps_first`, no earlier task), then `episodes` greedy episodes on it; with
/// `every`, also evaluated every `every` steps of that training.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceParams {
    /// Where.
    #[serde(flatten)]
    pub place: Place,
    /// Which method.
    #[serde(flatten)]
    pub method: Method,
    /// The task trained and evaluated (1-based).
    pub task: usize,
    /// Env steps of its training (the pipeline's `task_steps`).
    pub task_steps: usize,
    /// The `done` of a truncated step (left out at its default).
    #[serde(default, skip_serializing_if = "Truncation::is_default")]
    pub truncation: Truncation,
    /// Greedy episodes of its evaluation (and of each evaluation during its training).
    pub episodes: usize,
    /// Evaluate task `task` greedily every this many env steps of its training and at its
    /// end (`curve.json`, Continual World's reference curve for FT); left out where no report
    /// asks for forward transfer, so a reference for INT alone keeps its key.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub every: Option<usize>,
}

/// The parameters of one stage, by kind.
#[derive(Debug, Clone, PartialEq)]
pub enum StageParams {
    /// See [`BabbleParams`].
    Babble(BabbleParams),
    /// See [`InitParams`].
    Init(InitParams),
    /// See [`TrainParams`].
    Train(TrainParams),
    /// See [`EvalParams`].
    Eval(EvalParams),
    /// See [`ScoreParams`].
    Score(ScoreParams),
    /// See [`CurveParams`].
    Curve(CurveParams),
    /// See [`ReferenceParams`].
    Reference(ReferenceParams),
}

fn to_map<T: Serialize>(v: &T) -> ParamMap {
    match serde_json::to_value(v) {
        Ok(Value::Object(m)) => super::from_json(m),
        _ => unreachable!("stage parameters serialise to an object"),
    }
}

fn from_map<T: serde::de::DeserializeOwned>(kind: StageKind, params: &ParamMap) -> Result<T, StageError> {
    serde_json::from_value(Value::Object(super::to_json(params))).map_err(|e| format!("{kind:?} stage parameters: {e}").into())
}

impl StageParams {
    /// The stage kind.
    pub fn kind(&self) -> StageKind {
        match self {
            StageParams::Babble(_) => StageKind::Babble,
            StageParams::Init(_) => StageKind::Init,
            StageParams::Train(_) => StageKind::Train,
            StageParams::Eval(_) => StageKind::Eval,
            StageParams::Score(_) => StageKind::Score,
            StageParams::Curve(_) => StageKind::Curve,
            StageParams::Reference(_) => StageKind::Reference,
        }
    }

    /// The flat parameter map a key record holds.
    pub fn to_map(&self) -> ParamMap {
        match self {
            StageParams::Babble(p) => to_map(p),
            StageParams::Init(p) => to_map(p),
            StageParams::Train(p) => to_map(p),
            StageParams::Eval(p) => to_map(p),
            StageParams::Score(p) => to_map(p),
            StageParams::Curve(p) => to_map(p),
            StageParams::Reference(p) => to_map(p),
        }
    }

    /// Parses the parameter map of a stage of kind `kind` (unknown fields are errors).
    pub fn parse(kind: StageKind, params: &ParamMap) -> Result<StageParams, StageError> {
        Ok(match kind {
            StageKind::Babble => StageParams::Babble(from_map(kind, params)?),
            StageKind::Init => StageParams::Init(from_map(kind, params)?),
            StageKind::Train => StageParams::Train(from_map(kind, params)?),
            StageKind::Eval => StageParams::Eval(from_map(kind, params)?),
            StageKind::Score => StageParams::Score(from_map(kind, params)?),
            StageKind::Curve => StageParams::Curve(from_map(kind, params)?),
            StageKind::Reference => StageParams::Reference(from_map(kind, params)?),
        })
    }

    /// The place of the stage.
    pub fn place(&self) -> &Place {
        match self {
            StageParams::Babble(p) => &p.place,
            StageParams::Init(p) => &p.place,
            StageParams::Train(p) => &p.place,
            StageParams::Eval(p) => &p.place,
            StageParams::Score(p) => &p.place,
            StageParams::Curve(p) => &p.place,
            StageParams::Reference(p) => &p.place,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn every_kind_round_trips_through_its_flat_map() {
        let place = Place { benchmark: "po".into(), bench: json!({"supersample": 2}), seed: 3 };
        let method = Method { method_kind: "arl".into(), method: json!({"K": 100}) };
        let all = [
            StageParams::Babble(BabbleParams { place: place.clone(), steps: 10, truncation: Truncation::Terminal }),
            StageParams::Init(InitParams { place: place.clone(), method: method.clone() }),
            StageParams::Train(TrainParams { place: place.clone(), method, task: 2, tasks: 4, task_steps: 5, truncation: Truncation::default() }),
            StageParams::Eval(EvalParams { place: place.clone(), task: 1, episodes: 25 }),
            StageParams::Score(ScoreParams { place, policy: ReferencePolicy::Scripted, task: 2, episodes: 25 }),
        ];
        for p in all {
            let map = p.to_map();
            assert!(map.contains_key("benchmark") && map.contains_key("seed"), "flat: {map:?}");
            assert_eq!(StageParams::parse(p.kind(), &map).unwrap(), p);
        }
        let mut map = StageParams::Babble(BabbleParams { place: Place { benchmark: "po".into(), bench: json!({}), seed: 1 }, steps: 1, truncation: Truncation::default() }).to_map();
        assert!(!map.contains_key("truncation"), "the default rule stays out of the key: {map:?}");
        map.insert("colour".into(), json!(1));
        assert!(StageParams::parse(StageKind::Babble, &map).unwrap_err().to_string().contains("colour"));
    }

    #[test]
    fn a_truncated_step_is_done_only_under_the_terminal_rule() {
        assert!(!Truncation::Bootstrap.done(false, true));
        assert!(Truncation::Terminal.done(false, true));
        for rule in [Truncation::Bootstrap, Truncation::Terminal] {
            assert!(rule.done(true, false), "a terminal stays terminal");
            assert!(!rule.done(false, false));
        }
    }
}
