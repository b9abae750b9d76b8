//! [`PaperStages`]: the stage runner of the paper's benchmarks (lf, po, rp) and methods
//! (dqn, ddqn, sft, arl). This file resolves parameters and dispatches; each stage kind is
//! one file of `stages/` (keyed by itself and the shared stage code), built on the episode
//! loops of `run.rs`. It keys no stage itself: what a stage computes is in those files and in
//! its resolved parameters.
//!
//! Outputs of each stage kind (file names are the contract with reports):
//!
//! | kind   | files |
//! |--------|-------|
//! | babble | `transitions.safetensors.zst` (a `learn::replay::Store`: u8 `obs`, `next_obs` [N, L], u32 `action`, f32 `reward`, u8 `terminal` [N]; zstd) |
//! | init   | `agent/` (the agent's checkpoint), `centroids.safetensors` (ARL; f32 `images` [K, h, w, c]) |
//! | train  | `agent/`, `train_log.parquet`, `episodes.parquet` (see [`logs`](super::logs)), `summary.json`, `centroids.safetensors` and `top_td.safetensors` (ARL) |
//! | eval   | `returns.json` ([`EvalSummary`]), `episodes.parquet` |
//! | score  | `returns.json` ([`EvalSummary`]), `episodes.parquet`: a reference policy's |
//! | reference | `episodes.parquet` (its training), `returns.json` ([`EvalSummary`]) of its task |
//! | curve  | `curve.json` ([`CurvePoints`](super::stages::CurvePoints)): the replayed training's evaluations every K steps |

use super::stages::{self, components};
use super::{from_json, to_json, BabbleParams, CurveParams, EvalParams, ReferenceParams, InitParams, ParamMap, ScoreParams, StageError, StageInput, StageKind, StageRunner, TrainParams};
use crate::bench::gymnasium::GymConfig;
use crate::bench::{BenchConfig, BenchmarkId};
use crate::fingerprint::Component;
use crate::learn::{self, MethodConfig, MethodKind};
use crate::rng::StageRng;
use serde_json::Value;
use std::path::Path;

/// The name a benchmark of kind gymnasium is served under (the registry's, and the one its
/// stages' code is looked up by).
pub const GYMNASIUM: &str = "gymnasium";

/// Whether a benchmark's parameters make it a Gymnasium task sequence (`kind: gymnasium`).
pub fn is_gymnasium(params: &ParamMap) -> bool {
    params.get("kind").and_then(Value::as_str) == Some(GYMNASIUM)
}

/// The runner of the paper's benchmarks and methods.
#[derive(Debug, Clone, Copy, Default)]
pub struct PaperStages;

impl StageRunner for PaperStages {
    fn resolve_method(&self, kind: &str, params: &ParamMap) -> Result<ParamMap, StageError> {
        Ok(from_json(MethodConfig::from_parts(kind, &to_json(params))?.to_params()))
    }

    fn resolve_benchmark(&self, name: &str, params: &ParamMap) -> Result<ParamMap, StageError> {
        if is_gymnasium(params) {
            let cfg = GymConfig::resolve(&to_json(params))?;
            return match serde_json::to_value(&cfg)? {
                Value::Object(m) => Ok(from_json(m)),
                _ => Err("benchmark config did not serialize to a mapping".into()),
            };
        }
        let id: BenchmarkId = name.parse()?;
        let cfg = BenchConfig::from_params(id, &to_json(params))?;
        match serde_json::to_value(&*cfg)? {
            Value::Object(m) => Ok(from_json(m)),
            _ => Err("benchmark config did not serialize to a mapping".into()),
        }
    }

    fn n_tasks(&self, name: &str, bench: &ParamMap) -> Result<usize, StageError> {
        if is_gymnasium(bench) {
            return Ok(bench.get("tasks").and_then(Value::as_array).map_or(0, Vec::len));
        }
        let id: BenchmarkId = name.parse()?;
        // `bench` is resolved (`resolve_benchmark`): every parameter, checked already.
        let cfg: BenchConfig = serde_json::from_value(Value::Object(to_json(bench)))?;
        Ok(cfg.n_tasks(id))
    }

    fn babble_steps(&self, method_kind: &str, method_params: &ParamMap) -> Option<usize> {
        MethodConfig::from_parts(method_kind, &to_json(method_params)).ok()?.babble_steps()
    }

    fn components(&self, kind: StageKind, benchmark: &str, method_kind: Option<&str>) -> Result<Vec<&'static Component>, StageError> {
        // a Gymnasium sequence is served under the name `gymnasium`, whatever its pipeline calls it
        let bench_code = if benchmark == GYMNASIUM {
            if kind == StageKind::Score {
                return Err("a gymnasium benchmark has no scripted controller to normalise by".into());
            }
            &crate::bench::gymnasium::COMPONENT
        } else {
            benchmark.parse::<BenchmarkId>()?.component()
        };
        let own = match kind {
            StageKind::Babble => &components::BABBLE,
            StageKind::Init => &components::INIT,
            StageKind::Train => &components::TRAIN,
            StageKind::Eval => &components::EVAL,
            StageKind::Score => &components::SCORE,
            StageKind::Curve => &components::CURVE,
            StageKind::Reference => &components::REFERENCE,
        };
        let mut parts = vec![&crate::fingerprint::RNG];
        // a Gymnasium sequence simulates nothing of arlpipe's own world
        if benchmark != GYMNASIUM {
            parts.push(&crate::sim::COMPONENT);
        }
        parts.extend([&crate::bench::COMPONENT, bench_code, &COMPONENT, own]);
        // babbling and reference scores belong to no method: the world's code alone keys them
        if !matches!(kind, StageKind::Babble | StageKind::Score) {
            let method: MethodKind = method_kind.ok_or("a stage of a method's chain without its method kind")?.parse()?;
            parts.extend([&crate::compute::COMPONENT, &learn::COMPONENT, method.component()]);
        }
        // a curve replays what a train stage computes: its code keys the curve too
        if kind == StageKind::Curve {
            parts.push(&components::TRAIN);
        }
        // a reference evaluates during its training through the curve stage's wrapper
        if kind == StageKind::Reference {
            parts.push(&components::CURVE);
        }
        Ok(parts)
    }

    fn babble(&self, p: &BabbleParams, _inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError> {
        Ok(stages::babble(p, out_dir, rng)?)
    }

    fn init(&self, p: &InitParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError> {
        Ok(stages::init(p, inputs, out_dir, rng)?)
    }

    fn train(&self, p: &TrainParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError> {
        Ok(stages::train(p, inputs, out_dir, rng)?)
    }

    fn eval(&self, p: &EvalParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError> {
        Ok(stages::eval(p, inputs, out_dir, rng)?)
    }

    fn curve(&self, p: &CurveParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError> {
        Ok(stages::curve(p, inputs, out_dir, rng)?)
    }

    fn reference(&self, p: &ReferenceParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError> {
        Ok(stages::reference(p, inputs, out_dir, rng)?)
    }

    fn score(&self, p: &ScoreParams, _inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError> {
        Ok(stages::score(p, out_dir, rng)?)
    }
}

/// The code every computing stage shares: the episode loops, the stages' files, the
/// transition and log files, and the crates that shape those files' bytes; each stage kind is
/// also keyed by its own file (`stages::components`). `mod.rs`, `runner.rs`, `stage.rs` (the
/// seam) and this dispatch key nothing; `measures.rs` keys only reports ([`MEASURES`]).
pub const COMPONENT: Component = Component {
    name: "protocol",
    sources: &["src/protocol/run.rs", "src/protocol/stages/files.rs", "src/protocol/logs.rs"],
    crates: &["polars", "zstd", "zstd-sys", "safetensors", "serde_json"],
};

/// The paper's measures P[m][n], P and F: only reports use them, so editing them re-renders
/// reports and re-runs no training.
pub const MEASURES: Component = Component { name: "protocol/measures", sources: &["src/protocol/measures.rs"], crates: &[] };
