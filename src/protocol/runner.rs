//! The seam between the engine and what computes its stages: the [`StageRunner`] trait.

use super::stage::{ParamMap, StageError, StageInput, StageKind};
use super::stage_params::{BabbleParams, CurveParams, EvalParams, InitParams, ReferenceParams, ScoreParams, StageParams, TrainParams};
use crate::fingerprint::Component;
use crate::rng::StageRng;
use std::path::Path;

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
    /// Episodes of a reference policy on one task (stage kind `score`). Default: the runner
    /// has no reference policies (its `components` refuses the kind too).
    fn score(&self, p: &ScoreParams, _inputs: &[StageInput], _out_dir: &Path, _rng: &mut StageRng) -> Result<(), StageError> {
        Err(format!("benchmark `{}` has no reference policies to score", p.place.benchmark).into())
    }
    /// A train stage replayed with evaluations every K steps (stage kind `curve`). Default:
    /// the runner draws no evaluation curves.
    fn curve(&self, p: &CurveParams, _inputs: &[StageInput], _out_dir: &Path, _rng: &mut StageRng) -> Result<(), StageError> {
        Err(format!("benchmark `{}` draws no evaluation curves (`eval_every`)", p.place.benchmark).into())
    }
    /// One task trained alone from the initial agent and evaluated (stage kind `reference`).
    /// Default: the runner has no reference runs.
    fn reference(&self, p: &ReferenceParams, _inputs: &[StageInput], _out_dir: &Path, _rng: &mut StageRng) -> Result<(), StageError> {
        Err(format!("benchmark `{}` has no reference runs (the metric INT)", p.place.benchmark).into())
    }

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
            StageParams::Score(p) => self.score(p, inputs, out_dir, rng),
            StageParams::Curve(p) => self.curve(p, inputs, out_dir, rng),
            StageParams::Reference(p) => self.reference(p, inputs, out_dir, rng),
        }
    }
}
