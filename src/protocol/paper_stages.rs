//! [`PaperStages`]: the stage runner of the paper's benchmarks (lf, po, rp) and methods
//! (dqn, ddqn, sft, arl). Each stage kind is one function of `run.rs`; this file only maps
//! the engine's parameter maps to typed configs and writes the outputs.
//!
//! Outputs of each stage kind (file names are the contract with reports):
//!
//! | kind   | files |
//! |--------|-------|
//! | babble | `transitions.safetensors.zst` (a `learn::replay::Store`: u8 `obs`, `next_obs` [N, L], u32 `action`, f32 `reward`, u8 `terminal` [N]; zstd) |
//! | init   | `agent/` (the agent's checkpoint), `centroids.safetensors` (ARL; f32 `images` [K, h, w, c]) |
//! | train  | `agent/`, `train_log.parquet`, `episodes.parquet` (see [`logs`](super::logs)), `summary.json`, `centroids.safetensors` and `top_td.safetensors` (ARL) |
//! | eval   | `returns.json` ([`EvalSummary`]), `episodes.parquet` |

use super::logs;
use super::run::{self, EpisodeRecord, mean_return};
use super::{
    from_json, to_json, BabbleParams, EvalParams, InitParams, Method, ParamMap, Place, ProtocolError, StageError, StageInput, StageKind,
    StageRunner, TrainParams,
};
use crate::learn::replay::{Store, StoreNames};
use crate::bench::{BenchConfig, BenchmarkId, ObsShape, ValidBench, env_of};
use crate::fingerprint::Component;
use crate::learn::{self, Agent, MethodConfig, MethodKind};
use crate::rng::StageRng;
use safetensors::{Dtype, tensor::TensorView};
use serde_json::Value;
use std::path::Path;

/// The runner of the paper's benchmarks and methods.
#[derive(Debug, Clone, Copy, Default)]
pub struct PaperStages;

/// What an eval stage writes to `returns.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EvalSummary {
    /// The evaluated task m (1-based).
    pub task: usize,
    /// Mean undiscounted return over the episodes: the cell P[m][n].
    pub mean_return: f64,
    /// Every episode.
    pub episodes: Vec<EpisodeRecord>,
}

/// What a train stage writes to `summary.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainSummary {
    /// The trained task (1-based).
    pub task: usize,
    /// Env steps of the task.
    pub steps: usize,
    /// Episodes that ended during the task.
    pub episodes: usize,
    /// Their mean return (`None` when none ended).
    pub mean_return: Option<f64>,
    /// `memory_bytes()` of the agent after the task.
    pub memory_bytes: usize,
}

fn object(v: &Value, what: &str) -> Result<serde_json::Map<String, Value>, ProtocolError> {
    match v {
        Value::Object(m) => Ok(m.clone()),
        Value::Null => Ok(serde_json::Map::new()),
        other => Err(ProtocolError::Params(format!("`{what}` must be a mapping, got {other}"))),
    }
}

/// The benchmark's config, checked once for the stage (the engine resolved it already; it
/// is checked again because the stage may run from a record another build wrote).
fn bench_of(place: &Place) -> Result<ValidBench, ProtocolError> {
    let id: BenchmarkId = place.benchmark.parse()?;
    let cfg: BenchConfig = serde_json::from_value(Value::Object(object(&place.bench, "bench")?))
        .map_err(|e| ProtocolError::Params(format!("bench: {e}")))?;
    Ok(cfg.check_for(id)?)
}

fn method_config(m: &Method) -> Result<MethodConfig, ProtocolError> {
    Ok(MethodConfig::from_parts(&m.method_kind, &object(&m.method, "method")?)?)
}

fn input<'a>(inputs: &'a [StageInput], kind: StageKind, of: &str) -> Result<&'a Path, ProtocolError> {
    inputs
        .iter()
        .find(|i| i.kind == kind)
        .map(|i| i.dir.as_path())
        .ok_or_else(|| ProtocolError::MissingInput(format!("{of} needs a {kind:?} input")))
}

fn write(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), ProtocolError> {
    std::fs::write(path, bytes).map_err(|e| ProtocolError::io(path, e))
}

fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), ProtocolError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| ProtocolError::Params(e.to_string()))?;
    write(path, text)
}

/// Writes observation-sized images as one f32 tensor `images` [n, height, width, channels]
/// in safetensors (GMM centroids, top-|TD| samples).
fn write_images(path: &Path, shape: ObsShape, images: &[Vec<f32>]) -> Result<(), ProtocolError> {
    let bytes: Vec<u8> = images.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
    let view = TensorView::new(Dtype::F32, vec![images.len(), shape.height, shape.width, shape.channels], &bytes)
        .map_err(|e| ProtocolError::Params(format!("{}: {e}", path.display())))?;
    let data = safetensors::serialize([("images", view)], None)
        .map_err(|e| ProtocolError::Params(format!("{}: {e}", path.display())))?;
    write(path, data)
}

/// Reads images written by a stage (`centroids.safetensors`, `top_td.safetensors`): their
/// shape and the images, each HWC in [0, 1].
pub fn read_images(path: &Path) -> Result<(ObsShape, Vec<Vec<f32>>), ProtocolError> {
    let bad = |m: String| ProtocolError::Params(format!("{}: {m}", path.display()));
    let bytes = std::fs::read(path).map_err(|e| ProtocolError::io(path, e))?;
    let st = safetensors::SafeTensors::deserialize(&bytes).map_err(|e| bad(e.to_string()))?;
    let t = st.tensor("images").map_err(|e| bad(e.to_string()))?;
    let &[n, height, width, channels] = t.shape() else {
        return Err(bad(format!("`images` has shape {:?}, expected [n, h, w, c]", t.shape())));
    };
    if t.dtype() != Dtype::F32 {
        return Err(bad(format!("`images` is {:?}, expected F32", t.dtype())));
    }
    let values: Vec<f32> = t.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    let len = height * width * channels;
    let images = if len == 0 { vec![Vec::new(); n] } else { values.chunks(len).map(<[f32]>::to_vec).collect() };
    Ok((ObsShape { height, width, channels }, images))
}

fn save_agent(agent: &dyn Agent, shape: ObsShape, out_dir: &Path, with_top_td: bool) -> Result<(), ProtocolError> {
    let dir = out_dir.join("agent");
    std::fs::create_dir_all(&dir).map_err(|e| ProtocolError::io(&dir, e))?;
    agent.save(&dir)?;
    if let Some(c) = agent.centroids() {
        write_images(&out_dir.join("centroids.safetensors"), shape, &c)?;
    }
    if with_top_td && let Some(t) = agent.top_td_observations().filter(|t| !t.is_empty()) {
        write_images(&out_dir.join("top_td.safetensors"), shape, &t)?;
    }
    Ok(())
}

fn babble(p: &BabbleParams, out_dir: &Path, rng: &mut StageRng) -> Result<(), ProtocolError> {
    let cfg = bench_of(&p.place)?;
    let mut env = env_of(&cfg);
    env.set_task(0)?;
    let log = run::babble(env.as_mut(), p.steps, rng)?;
    log.save(&out_dir.join("transitions.safetensors.zst"), StoreNames::BABBLE)?;
    Ok(())
}

fn init(p: &InitParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), ProtocolError> {
    let cfg = bench_of(&p.place)?;
    let env = env_of(&cfg);
    let method = method_config(&p.method)?;
    let mut agent = learn::make_agent(&method, env.obs_shape().len(), env.n_actions(), rng)?;
    if method.babble_steps().is_some() {
        let path = input(inputs, StageKind::Babble, "init")?.join("transitions.safetensors.zst");
        agent.babble(&Store::load(&path, StoreNames::BABBLE)?, rng)?;
    }
    save_agent(agent.as_ref(), env.obs_shape(), out_dir, false)
}

fn train(p: &TrainParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), ProtocolError> {
    let cfg = bench_of(&p.place)?;
    let mut env = env_of(&cfg);
    if p.task == 0 || p.task > env.n_tasks() {
        return Err(ProtocolError::Params(format!("train: task {} outside 1..={}", p.task, env.n_tasks())));
    }
    let method = method_config(&p.method)?;
    let parent = inputs
        .iter()
        .find(|i| matches!(i.kind, StageKind::Init | StageKind::Train))
        .ok_or_else(|| ProtocolError::MissingInput("train needs its parent agent (init or train)".into()))?;
    let mut agent = method.resume(&parent.dir.join("agent"))?;
    let log = run::train_task(env.as_mut(), agent.as_mut(), &method, p.task - 1, p.task_steps, rng)?;
    logs::write_train_log(&out_dir.join("train_log.parquet"), p.task, &log.steps)?;
    logs::write_episodes(&out_dir.join("episodes.parquet"), p.task, &log.episodes)?;
    let summary = TrainSummary {
        task: p.task,
        steps: p.task_steps,
        episodes: log.episodes.len(),
        mean_return: mean_return(&log.episodes),
        memory_bytes: agent.memory_bytes(),
    };
    write_json(&out_dir.join("summary.json"), &summary)?;
    save_agent(agent.as_ref(), env.obs_shape(), out_dir, true)
}

fn eval(p: &EvalParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), ProtocolError> {
    let cfg = bench_of(&p.place)?;
    let mut env = env_of(&cfg);
    if p.task == 0 || p.task > env.n_tasks() {
        return Err(ProtocolError::Params(format!("eval: task {} outside 1..={}", p.task, env.n_tasks())));
    }
    let mut agent = learn::load_agent(&input(inputs, StageKind::Train, "eval")?.join("agent"))?;
    let max_steps = cfg.id().eval_max_steps();
    let episodes = run::evaluate(env.as_mut(), agent.as_mut(), p.task - 1, p.episodes, max_steps, rng)?;
    logs::write_episodes(&out_dir.join("episodes.parquet"), p.task, &episodes)?;
    let summary = EvalSummary { task: p.task, mean_return: mean_return(&episodes).unwrap_or(f64::NAN), episodes };
    write_json(&out_dir.join("returns.json"), &summary)
}

impl StageRunner for PaperStages {
    fn resolve_method(&self, kind: &str, params: &ParamMap) -> Result<ParamMap, StageError> {
        Ok(from_json(MethodConfig::from_parts(kind, &to_json(params))?.to_params()))
    }

    fn resolve_benchmark(&self, name: &str, params: &ParamMap) -> Result<ParamMap, StageError> {
        let id: BenchmarkId = name.parse()?;
        let cfg = BenchConfig::from_params(id, &to_json(params))?;
        match serde_json::to_value(&*cfg)? {
            Value::Object(m) => Ok(from_json(m)),
            _ => Err("benchmark config did not serialize to a mapping".into()),
        }
    }

    fn n_tasks(&self, name: &str, bench: &ParamMap) -> Result<usize, StageError> {
        let id: BenchmarkId = name.parse()?;
        // `bench` is resolved (`resolve_benchmark`): every parameter, checked already.
        let cfg: BenchConfig = serde_json::from_value(Value::Object(to_json(bench)))?;
        Ok(cfg.n_tasks(id))
    }

    fn babble_steps(&self, method_kind: &str, method_params: &ParamMap) -> Option<usize> {
        MethodConfig::from_parts(method_kind, &to_json(method_params)).ok()?.babble_steps()
    }

    fn components(&self, kind: StageKind, benchmark: &str, method_kind: Option<&str>) -> Result<Vec<&'static Component>, StageError> {
        let bench: BenchmarkId = benchmark.parse()?;
        let mut parts = vec![&crate::fingerprint::RNG, &crate::sim::COMPONENT, &crate::bench::COMPONENT, bench.component(), &COMPONENT];
        if kind != StageKind::Babble {
            let method: MethodKind = method_kind.ok_or("a stage of a method's chain without its method kind")?.parse()?;
            parts.extend([&crate::compute::COMPONENT, &learn::COMPONENT, method.component()]);
        }
        Ok(parts)
    }

    fn babble(&self, p: &BabbleParams, _inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError> {
        Ok(babble(p, out_dir, rng)?)
    }

    fn init(&self, p: &InitParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError> {
        Ok(init(p, inputs, out_dir, rng)?)
    }

    fn train(&self, p: &TrainParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError> {
        Ok(train(p, inputs, out_dir, rng)?)
    }

    fn eval(&self, p: &EvalParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError> {
        Ok(eval(p, inputs, out_dir, rng)?)
    }
}

/// The code of the computing stages: the stage functions, the episode loops, the
/// transition and log files, and the crates that shape those files' bytes. `mod.rs`, `runner.rs` and
/// `stage.rs` (the seam) key nothing; `measures.rs` keys only reports ([`MEASURES`]).
pub const COMPONENT: Component = Component {
    name: "protocol",
    sources: &["src/protocol/run.rs", "src/protocol/paper_stages.rs", "src/protocol/logs.rs"],
    crates: &["polars", "zstd", "zstd-sys", "safetensors", "serde_json"],
};

/// The paper's measures P[m][n], P and F: only reports use them, so editing them re-renders
/// reports and re-runs no training.
pub const MEASURES: Component = Component { name: "protocol/measures", sources: &["src/protocol/measures.rs"], crates: &[] };
