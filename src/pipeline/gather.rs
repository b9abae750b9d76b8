//! Gathers what a pipeline's cached stages wrote into the plain data model reports are
//! rendered from (`crate::report::ReportInput`), so `report` never reads the cache itself.
//!
//! Only published stages are read; a stage that is not cached yet leaves its cell missing,
//! which the report marks as missing (never as zero). File names are the protocol's (see
//! `protocol::paper_stages`): `returns.json` of eval stages, `episodes.parquet`, `summary.json`,
//! `centroids.safetensors` and `top_td.safetensors` of init and train stages.

use super::graph::{Chain, Graph};
use super::store::{Presence, Store};
use super::PipelineError;
use crate::protocol::{EvalSummary, TrainSummary, read_images};
use crate::report::{DeclaredSeries, EvalRecord, ImageGrid, ReportInput, TaskCost, TrainEpisode};
use std::path::Path;

fn gather_err(path: &Path, cause: impl std::fmt::Display) -> PipelineError {
    PipelineError::Output { path: path.to_path_buf(), cause: cause.to_string() }
}

/// The JSON file at `path`, read into `T`; a missing or unreadable file is an error naming it.
fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, PipelineError> {
    let bytes = std::fs::read(path).map_err(|err| gather_err(path, err))?;
    serde_json::from_slice(&bytes).map_err(|err| gather_err(path, err))
}

/// The published output directory of stage `i`, if it is cached.
fn cached_dir(graph: &Graph, store: &Store, i: usize) -> Option<std::path::PathBuf> {
    let key = &graph.stages[i].key;
    (store.presence(key) == Presence::Present).then(|| store.object_dir(key))
}

fn images(chain: &Chain, path: &Path, label: String) -> Result<Option<ImageGrid>, PipelineError> {
    if !path.is_file() {
        return Ok(None);
    }
    let (shape, images) = read_images(path).map_err(|e| gather_err(path, e))?;
    Ok(Some(ImageGrid {
        benchmark: chain.benchmark.clone(),
        method: chain.method.clone(),
        params: chain.grid.clone(),
        seed: chain.seed,
        label,
        height: shape.height,
        width: shape.width,
        channels: shape.channels,
        images,
    }))
}

/// Reads `episodes.parquet` of a train stage (see `protocol::logs`).
fn train_episodes(chain: &Chain, task: usize, offset: u64, path: &Path, out: &mut Vec<TrainEpisode>) -> Result<(), PipelineError> {
    let episodes = crate::protocol::logs::read_episodes(path).map_err(|e| match e {
        crate::protocol::ProtocolError::Log { detail, .. } => gather_err(path, detail),
        other => gather_err(path, other),
    })?;
    for e in episodes {
        out.push(TrainEpisode {
            benchmark: chain.benchmark.clone(),
            method: chain.method.clone(),
            params: chain.grid.clone(),
            seed: chain.seed,
            task,
            end_step: offset + e.end_step as u64 + 1,
            episode_return: e.episode_return,
        });
    }
    Ok(())
}

/// Everything the cached stages of `graph` hold for its reports.
pub fn gather(graph: &Graph, store: &Store, pipeline_text: String, fingerprints: Vec<(String, String)>) -> Result<ReportInput, PipelineError> {
    let mut seeds: Vec<u64> = graph.chains.iter().map(|c| c.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let mut input = ReportInput { pipeline_name: graph.name.clone(), pipeline_text, fingerprints, seeds, ..Default::default() };
    for chain in &graph.chains {
        let d = DeclaredSeries { benchmark: chain.benchmark.clone(), method: chain.method.clone(), params: chain.grid.clone(), tasks: chain.trains.len() };
        if !input.declared.contains(&d) {
            input.declared.push(d);
        }
        if let Ok(id) = chain.benchmark.parse::<crate::bench::BenchmarkId>() {
            // the names follow the chain's benchmark parameters (PO's heavy tasks)
            let cfg: crate::bench::BenchConfig =
                graph.stages[chain.init].record.params.get("bench").and_then(|v| serde_json::from_value(v.clone()).ok()).unwrap_or_default();
            input.task_names.entry(chain.benchmark.clone()).or_insert_with(|| (0..cfg.n_tasks(id)).map(|t| id.task_name(t, &cfg)).collect());
        }
    }
    let mut yardsticks: std::collections::BTreeMap<String, Option<super::calibrate::Yardstick>> = Default::default();
    for s in &graph.stages {
        if let Ok(Some(m)) = store.manifest(&s.key) {
            // the report's date: when its newest stage finished (never the time of rendering,
            // so the same cache renders the same bytes)
            let finished = m.timing.started_unix_ms + (m.timing.seconds.max(0.0) * 1000.0).round() as u64;
            input.computed_until_unix_ms = input.computed_until_unix_ms.max(Some(finished));
            if !input.stage_versions.contains(&m.version) {
                input.stage_versions.push(m.version.clone());
            }
            let yardstick = yardsticks.entry(m.host.clone()).or_insert_with(|| super::calibrate::load(store.root(), &m.host)).as_ref();
            input.stage_costs.push(crate::report::StageCost {
                kind: s.kind.name().to_string(),
                benchmark: s.record.params.get("benchmark").and_then(|v| v.as_str()).unwrap_or("?").to_string(),
                method_kind: s.method_kind.clone().unwrap_or_else(|| "-".into()),
                wall_seconds: m.timing.seconds,
                cpu_seconds: m.timing.cpu_seconds,
                flops: m.timing.flops,
                yardstick_gflops: yardstick.map(|y| y.gflops),
                bytes: m.timing.bytes,
                memory_seconds: m.timing.memory_bytes().and_then(|b| yardstick?.memory_seconds(&b)),
            });
        }
    }
    input.stage_versions.sort();
    for s in &graph.scores {
        let Some(dir) = cached_dir(graph, store, s.stage) else { continue };
        let path = dir.join("returns.json");
        let summary: EvalSummary = read_json(&path)?;
        input.reference_scores.push(crate::report::ReferenceScore {
            benchmark: s.benchmark.clone(),
            seed: s.seed,
            task: s.task,
            policy: s.policy.name().to_string(),
            mean_return: summary.mean_return,
        });
    }
    for chain in &graph.chains {
        for &(n, m, e) in &chain.evals {
            let Some(dir) = cached_dir(graph, store, e) else { continue };
            let path = dir.join("returns.json");
            if !path.is_file() {
                continue; // a runner without returns (the toy benchmark)
            }
            let summary: EvalSummary = read_json(&path)?;
            input.evals.push(EvalRecord {
                benchmark: chain.benchmark.clone(),
                method: chain.method.clone(),
                params: chain.grid.clone(),
                seed: chain.seed,
                trained_task: n,
                eval_task: m,
                mean_return: summary.mean_return,
                episodes: summary.episodes.len(),
                run_id: graph.stages[e].run_id.clone(),
                reference: false,
            });
        }
        for &(m, r) in &chain.references {
            let Some(dir) = cached_dir(graph, store, r) else { continue };
            let path = dir.join("returns.json");
            let summary: EvalSummary = read_json(&path)?;
            input.evals.push(EvalRecord {
                benchmark: chain.benchmark.clone(),
                method: chain.method.clone(),
                params: chain.grid.clone(),
                seed: chain.seed,
                trained_task: m,
                eval_task: m,
                mean_return: summary.mean_return,
                episodes: summary.episodes.len(),
                run_id: graph.stages[r].run_id.clone(),
                reference: true,
            });
            // its evaluations during training, where it has them (FT)
            let path = dir.join("curve.json");
            if path.is_file() {
                curve_points(chain, m, 0, true, &path, &mut input.curve_points)?;
            }
        }
        if let Some(dir) = cached_dir(graph, store, chain.init) {
            input.centroids.extend(images(chain, &dir.join("centroids.safetensors"), "after babbling".into())?);
        }
        let mut offset = 0u64;
        for (t, &i) in chain.trains.iter().enumerate() {
            let task = t + 1;
            let task_steps = graph.stages[i].record.params.get("task_steps").and_then(|v| v.as_u64()).unwrap_or(0);
            if let Some(dir) = cached_dir(graph, store, i) {
                let episodes = dir.join("episodes.parquet");
                if episodes.is_file() {
                    train_episodes(chain, task, offset, &episodes, &mut input.train_episodes)?;
                }
                input.centroids.extend(images(chain, &dir.join("centroids.safetensors"), format!("after task {task}"))?);
                input.top_td.extend(images(chain, &dir.join("top_td.safetensors"), format!("first wake phase of task {task}"))?);
                let summary = dir.join("summary.json");
                if let (true, Ok(Some(m))) = (summary.is_file(), store.manifest(&graph.stages[i].key)) {
                    let s: TrainSummary = read_json(&summary)?;
                    input.task_costs.push(TaskCost {
                        benchmark: chain.benchmark.clone(),
                        method: chain.method.clone(),
                        params: chain.grid.clone(),
                        seed: chain.seed,
                        task,
                        wall_seconds: m.timing.seconds,
                        cpu_seconds: m.timing.cpu_seconds,
                        memory_bytes: s.memory_bytes as u64,
                    });
                }
            }
            if let Some(&(_, c)) = chain.curves.iter().find(|(n, _)| *n == task)
                && let Some(dir) = cached_dir(graph, store, c)
            {
                curve_points(chain, task, offset, false, &dir.join("curve.json"), &mut input.curve_points)?;
            }
            offset += task_steps;
        }
    }
    Ok(input)
}

/// The evaluations during the training of task `trained` that `path` (a `curve.json`) holds,
/// as report records: steps counted from `offset` (where the task starts in the sequence; 0
/// for a reference run, which trains its task alone).
fn curve_points(chain: &Chain, trained: usize, offset: u64, reference: bool, path: &Path, out: &mut Vec<crate::report::CurveRecord>) -> Result<(), PipelineError> {
    let curve: crate::protocol::CurvePoints = read_json(path)?;
    for p in curve.points {
        out.push(crate::report::CurveRecord {
            benchmark: chain.benchmark.clone(),
            method: chain.method.clone(),
            params: chain.grid.clone(),
            seed: chain.seed,
            trained,
            step: offset + p.step as u64,
            task: p.task,
            mean_return: p.mean_return,
            in_task: p.step as u64,
            reference,
        });
    }
    Ok(())
}
