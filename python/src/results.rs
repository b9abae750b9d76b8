//! `arlpipe.load` and `arlpipe.run`: a pipeline's stages and results as plain rows (JSON, which
//! `python/arlpipe/results.py` turns into data frames), and a run by the library's
//! [`Session::run_file`], the function `arlpipe run` calls.

use super::value_error;
use arlpipe::pipeline::{Presence, RunOptions, Session, gather};
use arlpipe::protocol::to_json;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use serde_json::{Value, json};
use std::path::Path;

/// Everything `arlpipe.load` shows of pipeline `file` against cache `cache`, as JSON:
/// `stages` (one row per stage: run id, kind, key, parameters, inputs, cached, output
/// directory), `cells` (every cached P[m][n] cell, as the reports gather them) and `chains`
/// (benchmark, method, grid values and seed of each protocol run, with its train stages).
#[pyfunction]
fn load_json(py: Python<'_>, cache: &str, file: &str) -> PyResult<String> {
    let (cache, file) = (cache.to_string(), file.to_string());
    py.detach(move || {
        let session = Session::new(&cache, Path::new(&cache).join("reports"));
        let loaded = session.load(Path::new(&file)).map_err(|e| value_error(e))?;
        let store = session.open_read();
        let graph = &loaded.graph;
        let stages: Vec<Value> = graph
            .stages
            .iter()
            .map(|s| {
                let cached = store.presence(&s.key) == Presence::Present;
                json!({
                    "run_id": s.run_id,
                    "kind": s.record.kind,
                    "key": s.key.hex(),
                    "params": Value::Object(to_json(&s.record.params)),
                    "inputs": s.inputs.iter().map(|&i| graph.stages[i].run_id.clone()).collect::<Vec<_>>(),
                    "cached": cached,
                    "dir": cached.then(|| store.object_dir(&s.key).display().to_string()),
                })
            })
            .collect();
        let chains: Vec<Value> = graph
            .chains
            .iter()
            .map(|c| {
                json!({
                    "benchmark": c.benchmark,
                    "method": c.method,
                    "grid": Value::Object(to_json(&c.grid)),
                    "seed": c.seed,
                    "trains": c.trains.iter().map(|&i| graph.stages[i].run_id.clone()).collect::<Vec<_>>(),
                })
            })
            .collect();
        let input = gather(graph, &store, String::new(), Vec::new()).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let out = json!({ "name": graph.name, "stages": stages, "chains": chains, "cells": input.evals });
        Ok(out.to_string())
    })
}

/// Runs pipeline `file` into `cache` (reports under `reports`) on `jobs` local cores, as
/// `arlpipe run` does, with its command-line `overrides` (`path.to.key=value`); returns
/// (stages computed, stages already cached, seconds).
#[pyfunction]
#[pyo3(signature = (file, overrides, cache, reports, jobs, force, only, keep_going))]
#[allow(clippy::too_many_arguments)]
fn run(
    py: Python<'_>,
    file: &str,
    overrides: Vec<String>,
    cache: &str,
    reports: &str,
    jobs: usize,
    force: Vec<String>,
    only: Vec<String>,
    keep_going: bool,
) -> PyResult<(usize, usize, f64)> {
    let (file, cache, reports) = (file.to_string(), cache.to_string(), reports.to_string());
    py.detach(move || {
        let session = Session::new(&cache, &reports);
        let opts = RunOptions { force, only, keep_going, ..RunOptions::local(jobs) };
        let summary = session.run_file(Path::new(&file), &overrides, &opts, &arlpipe::pipeline::Quiet).map_err(|e| value_error(e))?;
        summary.check().map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok((summary.computed, summary.planned.cached, summary.seconds))
    })
}

/// A zstd-compressed file's bytes (checkpoints' `*.safetensors.zst`, replay buffers).
#[pyfunction]
fn read_zst<'py>(py: Python<'py>, path: &str) -> PyResult<Bound<'py, PyBytes>> {
    let bytes = py.detach(|| {
        let file = std::fs::File::open(path).map_err(|e| value_error(format!("cannot open {path}: {e}")))?;
        zstd::decode_all(file).map_err(|e| value_error(format!("{path}: not zstd data: {e}")))
    })?;
    Ok(PyBytes::new(py, &bytes))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(load_json, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(read_zst, m)?)?;
    Ok(())
}
