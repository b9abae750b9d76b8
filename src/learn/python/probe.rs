//! Plan-time check of a Python method's entry, and the record of what its stages run: the
//! interpreter's version, the digests of the agent's own source files and of the worker, and
//! the versions of the distributions the agent's modules import. The record is part of the
//! method's resolved parameters (`python:`), so the stage key holds it and `why` names the
//! field that changed (`python.sources.agents/linear_q.py`).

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
pub fn probe(rt: &PythonRuntime, source: &InterpreterSource, entry: &str) -> Result<PythonRecord, ProbeError> {
    let missing = |why: String| {
        ProbeError::Interpreter(format!("no Python interpreter with the arlpipe package: {} from {source} {why}; {HOW_TO_POINT}", rt.interpreter.display()))
    };
    let out = Command::new(&rt.interpreter)
        .args(["-m", "arlpipe.worker", "--probe"])
        .arg(&rt.root)
        .arg(entry)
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
    if report.protocol != super::bridge::PROTOCOL {
        return Err(missing(format!(
            "has an arlpipe package whose worker speaks protocol {}, this binary {}: install the package of this arlpipe (`pip install ./python`)",
            report.protocol,
            super::bridge::PROTOCOL
        )));
    }
    let base = Path::new(&report.base);
    let mut sources = BTreeMap::new();
    for s in &report.sources {
        sources.insert(s.clone(), digest(&base.join(s))?);
    }
    Ok(PythonRecord {
        protocol: report.protocol,
        interpreter: format!("{} {}", report.implementation, report.python),
        sources,
        worker: digest(Path::new(&report.worker))?,
        distributions: report.distributions,
        deterministic: report.deterministic,
    })
}
