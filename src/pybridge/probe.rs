//! Plan-time checks of what a pipeline runs in Python, and the record of it: for a Python
//! method's entry ([`probe`]) and for a Gymnasium task sequence ([`probe_env`]), the
//! interpreter's version, the digests of the user's own source files and of the worker, and
//! the versions of the distributions they import. The record is part of the method's (or the
//! benchmark's) resolved parameters (`python:`), so the stage key holds it and `why` names
//! the field that changed (`python.sources.agents/linear_q.py`).

use super::runtime::{HOW_TO_POINT, InterpreterSource, PythonRuntime};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

/// What a Python method's stages run, as the key holds it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PythonRecord {
    /// The worker protocol's version (python/arlpipe/worker.py `PROTOCOL`).
    pub protocol: u32,
    /// Implementation and version (`cpython 3.11.7`).
    pub interpreter: String,
    /// The agent's own source files (the modules its import loaded from the entry's folder,
    /// or its package), relative to the pipeline's folder or the package's parent → blake3.
    pub sources: BTreeMap<String, String>,
    /// The blake3 of the installed `arlpipe/worker.py` (the frames and calls that run).
    pub worker: String,
    /// Distribution → version, for every distribution the agent's modules import, and
    /// `arlpipe`.
    pub distributions: BTreeMap<String, String>,
    /// Whether the agent claims that the same seed gives the same bytes (`deterministic`).
    pub deterministic: bool,
}

/// Why a Python method cannot be planned.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ProbeError {
    /// No interpreter, or one without the arlpipe package.
    Interpreter(String),
    /// The entry is wrong: a missing file or module, a missing or uncallable name, a class
    /// without the protocol's methods, an import that raised.
    Entry(String),
}

impl std::fmt::Display for ProbeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ProbeError::Interpreter(m) | ProbeError::Entry(m) => f.write_str(m),
        }
    }
}

#[derive(Deserialize)]
struct Report {
    protocol: u32,
    python: String,
    implementation: String,
    worker: String,
    sources: Vec<String>,
    base: String,
    distributions: BTreeMap<String, String>,
    deterministic: bool,
    /// A task sequence's shared observation size, actions and each task's episode cap.
    #[serde(default)]
    obs_size: usize,
    #[serde(default)]
    n_actions: usize,
    #[serde(default)]
    caps: Vec<usize>,
}

/// A Gymnasium task sequence as the probe found it: what keys its stages, and its shape.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EnvProbe {
    /// The record the key holds (`deterministic` is the seeded envs' claim: true).
    pub record: PythonRecord,
    /// The installed worker's path (for [`PythonRuntime::worker`]).
    pub worker: std::path::PathBuf,
    /// Values of a flattened observation, shared by every task.
    pub obs_size: usize,
    /// Discrete actions, shared by every task.
    pub n_actions: usize,
    /// Each task's own episode cap (its spec's `max_episode_steps`, else the env's
    /// `max_steps`; 0: none known).
    pub caps: Vec<usize>,
}

#[derive(Deserialize)]
struct Failure {
    message: String,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum Answer {
    Failed { error: Failure },
    Probed(Box<Report>),
}

fn digest(path: &Path) -> Result<String, ProbeError> {
    let bytes = std::fs::read(path).map_err(|e| ProbeError::Entry(format!("cannot read {}: {e}", path.display())))?;
    Ok(blake3::hash(&bytes).to_hex().to_string())
}

/// Checks `entry` with `rt`'s interpreter (`python -m arlpipe.worker --probe`) and records
/// what its stages run; `source` says where the interpreter came from, for the message when
/// it is missing or lacks the arlpipe package.
/// Also returns the worker's path (for [`PythonRuntime::worker`]).
pub fn probe(rt: &PythonRuntime, source: &InterpreterSource, entry: &str) -> Result<(PythonRecord, std::path::PathBuf), ProbeError> {
    let (record, report) = record_of(run_probe(rt, source, "--probe", entry)?)?;
    Ok((record, report.worker.into()))
}

/// Makes every task of a Gymnasium sequence (`tasks`: a JSON list of {id, kwargs, wrappers})
/// with `rt`'s interpreter (`python -m arlpipe.worker --probe-env`): checks the spaces
/// (discrete actions, observations that bytes hold exactly, the same for every task) and
/// records what its stages run.
pub fn probe_env(rt: &PythonRuntime, source: &InterpreterSource, tasks: &serde_json::Value) -> Result<EnvProbe, ProbeError> {
    let (record, report) = record_of(run_probe(rt, source, "--probe-env", &tasks.to_string())?)?;
    Ok(EnvProbe { record, worker: report.worker.clone().into(), obs_size: report.obs_size, n_actions: report.n_actions, caps: report.caps })
}

fn run_probe(rt: &PythonRuntime, source: &InterpreterSource, flag: &str, what: &str) -> Result<Box<Report>, ProbeError> {
    let missing = |why: String| {
        ProbeError::Interpreter(format!("no Python interpreter with the arlpipe package: {} from {source} {why}; {HOW_TO_POINT}", rt.interpreter.display()))
    };
    let out = Command::new(&rt.interpreter)
        .args(["-m", "arlpipe.worker", flag])
        .arg(&rt.root)
        .arg(what)
        .current_dir(&rt.root)
        .output()
        .map_err(|e| missing(format!("cannot be started ({e})")))?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        if stderr.contains("No module named 'arlpipe'") || stderr.contains("No module named arlpipe") {
            return Err(missing("has no module `arlpipe`".into()));
        }
        return Err(missing(format!("failed ({}):\n{}", out.status, stderr.trim_end())));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let answer: Answer = serde_json::from_str(text.lines().last().unwrap_or(""))
        .map_err(|e| missing(format!("answered the probe with something else ({e}): {}", text.trim_end())))?;
    let report = match answer {
        Answer::Failed { error } => return Err(ProbeError::Entry(error.message)),
        Answer::Probed(r) => r,
    };
    if report.protocol != super::process::PROTOCOL {
        return Err(missing(format!(
            "has an arlpipe package whose worker speaks protocol {}, this binary {}: install the package of this arlpipe (`pip install ./python`)",
            report.protocol,
            super::process::PROTOCOL
        )));
    }
    Ok(report)
}

/// The record of a probe's report (its sources digested here), and the report.
fn record_of(report: Box<Report>) -> Result<(PythonRecord, Box<Report>), ProbeError> {
    let base = Path::new(&report.base);
    let mut sources = BTreeMap::new();
    for s in &report.sources {
        sources.insert(s.clone(), digest(&base.join(s))?);
    }
    let record = PythonRecord {
        protocol: report.protocol,
        interpreter: format!("{} {}", report.implementation, report.python),
        sources,
        worker: digest(Path::new(&report.worker))?,
        distributions: report.distributions.clone(),
        deterministic: report.deterministic,
    };
    Ok((record, report))
}
