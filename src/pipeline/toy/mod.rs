//! `toy`: a cheap, deterministic benchmark with two toy learners, so the engine can be run
//! and tested end to end without the simulator (every stage takes microseconds).
//!
//! - `babble` writes `babble.json`: `steps` uniform draws from the stage rng (and, with
//!   `pad_bytes`, a zero-filled `pad.bin` of that size).
//! - `init` writes `agent.json`: `toy_sum` starts from the mean of its babbling draws times
//!   `lr`; `toy_max` from 0.
//! - `train` reads its parent's `agent.json`, draws `task_steps` numbers, updates the value
//!   (`sum.rs`, `max.rs`) and writes `agent.json` and `log.json`.
//! - `eval` writes `returns.json` in the paper runner's format (`protocol::EvalSummary`):
//!   `episodes` returns `value · task + noise`.
//!
//! Benchmark parameters: `work_ms` (sleep in every stage, for kill and concurrency tests),
//! `fail_task` (the train stage of this task fails; 0 = none), `panic_task` (… panics),
//! `pad_bytes`.
//! When the environment variable [`TOY_LOG_ENV`] names a file, every computed stage appends
//! one line `<kind> <key>` to it, so tests can count executions across processes.

mod max;
mod sum;

use crate::protocol::run::EpisodeRecord;
use crate::protocol::{
    BabbleParams, EvalParams, EvalSummary, InitParams, ParamMap, StageError, StageInput, StageKind, StageParams, StageRunner,
    TrainParams,
};
use crate::fingerprint::Component;
use crate::rng::StageRng;
use rand::Rng;
use serde_json::{Value, json};
use std::io::Write;
use std::path::Path;

/// The toy benchmark's code (this file: stage dispatch and the toy world).
pub const COMPONENT: Component = Component { name: "toy", sources: &[file!()], crates: &[] };

/// The toy learners' code, one component each.
pub const METHOD_COMPONENTS: &[&Component] = &[&sum::COMPONENT, &max::COMPONENT];

/// Environment variable that changes a toy learner's behaviour without changing its code
/// (its value names the method kind, e.g. `toy_max`: its train stages add 1e-9), so tests of
/// `arlpipe accept` can fake an edit that is not pure.
pub const TOY_PERTURB_ENV: &str = "ARLPIPE_TOY_PERTURB";

/// Environment variable naming the file toy stages append their executions to.
pub const TOY_LOG_ENV: &str = "ARLPIPE_TOY_LOG";

/// The toy stage runner (benchmark `toy`, methods `toy_sum` and `toy_max`).
#[derive(Debug, Clone, Copy, Default)]
pub struct ToyRunner;

const METHODS: &[&str] = &["toy_sum", "toy_max"];

fn bad(name: &str, value: &Value, expected: &str) -> StageError {
    format!("invalid parameter `{name}` = {}: {expected}", super::spec::show_value(value)).into()
}

/// Checks `params` against `(name, default, min, max, integer)` rows; returns them filled.
fn resolve(what: &str, params: &ParamMap, rows: &[(&str, f64, f64, f64, bool)]) -> Result<ParamMap, StageError> {
    for k in params.keys() {
        if !rows.iter().any(|r| r.0 == k) {
            let valid: Vec<&str> = rows.iter().map(|r| r.0).collect();
            return Err(format!("unknown parameter `{k}` of {what} (valid: {})", valid.join(", ")).into());
        }
    }
    let mut out = ParamMap::new();
    for &(name, default, min, max, integer) in rows {
        let v = params.get(name).cloned().unwrap_or_else(|| if integer { json!(default as u64) } else { json!(default) });
        let range = format!("expected {} in {min}..={max}", if integer { "an integer" } else { "a number" });
        let x = v.as_f64().ok_or_else(|| bad(name, &v, &range))?;
        if !(min..=max).contains(&x) || (integer && v.as_u64().is_none()) {
            return Err(bad(name, &v, &range));
        }
        out.insert(name.to_string(), if integer { json!(x as u64) } else { json!(x) });
    }
    Ok(out)
}

/// A number of a resolved parameter object (`bench` or `method`), which `resolve` filled.
fn bench_f64(params: &Value, name: &str) -> Result<f64, StageError> {
    params.get(name).and_then(Value::as_f64).ok_or_else(|| format!("toy: parameter `{name}` missing").into())
}

fn read_json(dir: &Path, file: &str) -> Result<Value, StageError> {
    let p = dir.join(file);
    let bytes = std::fs::read(&p).map_err(|e| format!("{}: {e}", p.display()))?;
    Ok(serde_json::from_slice(&bytes)?)
}

fn write_json(dir: &Path, file: &str, v: &Value) -> Result<(), StageError> {
    std::fs::write(dir.join(file), serde_json::to_vec(v)?)?;
    Ok(())
}

fn draws(rng: &mut StageRng, n: usize) -> Vec<f64> {
    (0..n).map(|_| rng.random::<f64>()).collect()
}

fn log_execution(kind: StageKind, out_dir: &Path) {
    let Ok(path) = std::env::var(TOY_LOG_ENV) else { return };
    let name = out_dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let key: String = name.chars().take(64).collect();
    if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(path) {
        let _ = f.write_all(format!("{kind:?} {key}\n").to_lowercase().as_bytes());
    }
}

impl StageRunner for ToyRunner {
    fn resolve_method(&self, kind: &str, params: &ParamMap) -> Result<ParamMap, StageError> {
        match kind {
            "toy_sum" => resolve("method toy_sum", params, &[("lr", 0.1, 0.0, 10.0, false), ("babble_steps", 16.0, 1.0, 1e7, true)]),
            "toy_max" => resolve("method toy_max", params, &[("lr", 0.5, 0.0, 10.0, false)]),
            _ => Err(format!("unknown method kind `{kind}` for benchmark toy (valid: {})", METHODS.join(", ")).into()),
        }
    }

    fn resolve_benchmark(&self, name: &str, params: &ParamMap) -> Result<ParamMap, StageError> {
        if name != "toy" {
            return Err(format!("unknown benchmark `{name}` (valid: toy)").into());
        }
        resolve(
            "benchmark toy",
            params,
            &[
                ("work_ms", 0.0, 0.0, 60_000.0, true),
                ("fail_task", 0.0, 0.0, 64.0, true),
                ("panic_task", 0.0, 0.0, 64.0, true),
                ("pad_bytes", 0.0, 0.0, 1e9, true),
            ],
        )
    }

    fn n_tasks(&self, _name: &str, _bench: &ParamMap) -> Result<usize, StageError> {
        Ok(64)
    }

    fn babble_steps(&self, method_kind: &str, method_params: &ParamMap) -> Option<usize> {
        match method_kind {
            "toy_sum" => method_params.get("babble_steps").and_then(Value::as_u64).map(|n| n as usize),
            _ => None,
        }
    }

    fn components(&self, kind: StageKind, benchmark: &str, method_kind: Option<&str>) -> Result<Vec<&'static Component>, StageError> {
        if benchmark != "toy" {
            return Err(format!("unknown benchmark `{benchmark}` (valid: toy)").into());
        }
        let mut parts = vec![&crate::fingerprint::RNG, &COMPONENT];
        match (kind, method_kind) {
            (StageKind::Babble, _) => {}
            (StageKind::Score, _) => return Err("the toy benchmark has no reference policies (random or scripted) to score".into()),
            (_, Some("toy_sum")) => parts.push(&sum::COMPONENT),
            (_, Some("toy_max")) => parts.push(&max::COMPONENT),
            (_, other) => return Err(format!("unknown toy method kind {other:?} (valid: {})", METHODS.join(", ")).into()),
        }
        Ok(parts)
    }

    /// Every toy stage first sleeps `work_ms` and afterwards logs its execution.
    fn run(&self, params: &StageParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError> {
        let work_ms = bench_f64(&params.place().bench, "work_ms")? as u64;
        if work_ms > 0 {
            std::thread::sleep(std::time::Duration::from_millis(work_ms));
        }
        self.dispatch(params, inputs, out_dir, rng)?;
        log_execution(params.kind(), out_dir);
        Ok(())
    }

    fn babble(&self, p: &BabbleParams, _inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError> {
        write_json(out_dir, "babble.json", &json!({ "x": draws(rng, p.steps) }))?;
        let pad = bench_f64(&p.place.bench, "pad_bytes")? as usize;
        if pad > 0 {
            std::fs::write(out_dir.join("pad.bin"), vec![0u8; pad])?;
        }
        Ok(())
    }

    fn init(&self, p: &InitParams, inputs: &[StageInput], out_dir: &Path, _rng: &mut StageRng) -> Result<(), StageError> {
        let lr = bench_f64(&p.method.method, "lr")?;
        let method_kind = p.method.method_kind.as_str();
        let value = match method_kind {
            "toy_sum" => {
                let data = read_json(&input(inputs, StageKind::Init, StageKind::Babble)?, "babble.json")?;
                let x: Vec<f64> = serde_json::from_value(data["x"].clone())?;
                sum::init(lr, &x)
            }
            _ => max::init(),
        };
        write_json(out_dir, "agent.json", &json!({ "method_kind": method_kind, "value": value, "trained": 0 }))
    }

    fn train(&self, p: &TrainParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError> {
        let task = p.task;
        if bench_f64(&p.place.bench, "fail_task")? as usize == task {
            return Err(format!("toy: training task {task} fails (bench param fail_task = {task})").into());
        }
        if bench_f64(&p.place.bench, "panic_task")? as usize == task {
            panic!("toy: training task {task} panics (bench param panic_task = {task})");
        }
        let lr = bench_f64(&p.method.method, "lr")?;
        let steps = p.task_steps;
        let parent_kind = if task == 1 { StageKind::Init } else { StageKind::Train };
        let parent = read_json(&input(inputs, StageKind::Train, parent_kind)?, "agent.json")?;
        let old = parent["value"].as_f64().ok_or("toy: parent agent has no value")?;
        let d = draws(rng, steps);
        let method_kind = p.method.method_kind.as_str();
        let mut value = match method_kind {
            "toy_sum" => sum::train(old, lr, task, &d),
            _ => max::train(old, lr, task, &d),
        };
        if std::env::var(TOY_PERTURB_ENV).is_ok_and(|k| k == method_kind) {
            value += 1e-9;
        }
        write_json(out_dir, "agent.json", &json!({ "method_kind": method_kind, "value": value, "trained": task }))?;
        write_json(out_dir, "log.json", &json!({ "task": task, "steps": steps, "value_before": old, "value": value }))
    }

    fn eval(&self, p: &EvalParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), StageError> {
        let task = p.task as f64;
        let episodes = p.episodes;
        let agent = read_json(&input(inputs, StageKind::Eval, StageKind::Train)?, "agent.json")?;
        let value = agent["value"].as_f64().ok_or("toy: agent has no value")?;
        // The paper runner's format, so toy pipelines render real reports.
        let records: Vec<EpisodeRecord> = (0..episodes)
            .map(|episode| EpisodeRecord {
                episode,
                episode_return: value * task + 0.01 * rng.random::<f64>(),
                length: 1,
                end_step: 1,
                terminal: true,
            })
            .collect();
        let mean_return = records.iter().map(|e| e.episode_return).sum::<f64>() / records.len().max(1) as f64;
        let summary = EvalSummary { task: task as usize, mean_return, episodes: records };
        write_json(out_dir, "returns.json", &serde_json::to_value(&summary)?)
    }
}

/// The directory of the input of kind `k` of a `stage` stage.
fn input(inputs: &[StageInput], stage: StageKind, k: StageKind) -> Result<std::path::PathBuf, StageError> {
    inputs.iter().find(|i| i.kind == k).map(|i| i.dir.clone()).ok_or_else(|| format!("toy {stage:?}: no {k:?} input").into())
}
