//! What the stage kinds share: the stage's typed configs from the engine's maps, its inputs,
//! and the files it writes (JSON summaries, image tensors, an agent's checkpoint). Keyed
//! with every stage of the paper's runner ([`COMPONENT`](crate::protocol::COMPONENT)).

use crate::bench::gymnasium::GymConfig;
use crate::bench::{BenchConfig, BenchSpec, BenchmarkId, ObsShape, ValidBench};
use crate::learn::{Agent, MethodConfig};
use crate::protocol::run::EpisodeRecord;
use crate::protocol::{Method, Place, ProtocolError, StageInput, StageKind};
use safetensors::{Dtype, tensor::TensorView};
use serde_json::Value;
use std::path::Path;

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

pub(crate) fn object(v: &Value, what: &str) -> Result<serde_json::Map<String, Value>, ProtocolError> {
    match v {
        Value::Object(m) => Ok(m.clone()),
        Value::Null => Ok(serde_json::Map::new()),
        other => Err(ProtocolError::Params(format!("`{what}` must be a mapping, got {other}"))),
    }
}

/// The benchmark's config, checked once for the stage (the engine resolved it already; it
/// is checked again because the stage may run from a record another build wrote).
/// The benchmark of a stage's place: a Gymnasium sequence where its parameters say `kind:
/// gymnasium`, else the paper's benchmark its name names.
pub(crate) fn bench_of(place: &Place) -> Result<BenchSpec, ProtocolError> {
    if place.bench.get("kind").and_then(Value::as_str) == Some("gymnasium") {
        let cfg: GymConfig = serde_json::from_value(place.bench.clone()).map_err(|e| ProtocolError::Params(format!("bench: {e}")))?;
        return Ok(BenchSpec::Gymnasium(cfg));
    }
    Ok(BenchSpec::Paper(Box::new(paper_bench_of(place)?)))
}

fn paper_bench_of(place: &Place) -> Result<ValidBench, ProtocolError> {
    let id: BenchmarkId = place.benchmark.parse()?;
    let cfg: BenchConfig = serde_json::from_value(Value::Object(object(&place.bench, "bench")?))
        .map_err(|e| ProtocolError::Params(format!("bench: {e}")))?;
    Ok(cfg.check_for(id)?)
}

pub(crate) fn method_config(m: &Method) -> Result<MethodConfig, ProtocolError> {
    Ok(MethodConfig::from_parts(&m.method_kind, &object(&m.method, "method")?)?)
}

/// The agent a stage starts from (its input of kind init or train), as a directory.
pub(crate) fn parent_agent<'a>(inputs: &'a [StageInput], of: &str) -> Result<&'a Path, ProtocolError> {
    inputs
        .iter()
        .find(|i| matches!(i.kind, StageKind::Init | StageKind::Train))
        .map(|i| i.dir.as_path())
        .ok_or_else(|| ProtocolError::MissingInput(format!("{of} needs its parent agent (init or train)")))
}

/// Fails where 1-based task `task` is not one of the env's `n_tasks`.
pub(crate) fn check_task(of: &str, task: usize, n_tasks: usize) -> Result<(), ProtocolError> {
    if task == 0 || task > n_tasks {
        return Err(ProtocolError::Params(format!("{of}: task {task} outside 1..={n_tasks}")));
    }
    Ok(())
}

pub(crate) fn input<'a>(inputs: &'a [StageInput], kind: StageKind, of: &str) -> Result<&'a Path, ProtocolError> {
    inputs
        .iter()
        .find(|i| i.kind == kind)
        .map(|i| i.dir.as_path())
        .ok_or_else(|| ProtocolError::MissingInput(format!("{of} needs a {kind:?} input")))
}

pub(crate) fn write(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), ProtocolError> {
    std::fs::write(path, bytes).map_err(|e| ProtocolError::io(path, e))
}

pub(crate) fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), ProtocolError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| ProtocolError::Params(e.to_string()))?;
    write(path, text)
}

/// Writes observation-sized images as one f32 tensor `images` [n, height, width, channels]
/// in safetensors (GMM centroids, top-|TD| samples).
pub(crate) fn write_images(path: &Path, shape: ObsShape, images: &[Vec<f32>]) -> Result<(), ProtocolError> {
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

pub(crate) fn save_agent(agent: &dyn Agent, shape: ObsShape, out_dir: &Path, with_top_td: bool) -> Result<(), ProtocolError> {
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
