//! The pipelines a cache has run, for `arlpipe status` without a file. Manifests name
//! stages, not pipelines (one stage belongs to every pipeline that reaches it), so each
//! `arlpipe run` records its pipeline before its stages start, in
//! `CACHE/pipelines/<name>.<hash>.json` (`hash`: of the file's absolute path, so two files
//! that share a `name:` keep a record each). Caches from before this index list nothing
//! until their pipelines run again.

use super::PipelineError;
use super::store::Store;
use crate::host::{host_name, now_ms};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One pipeline file that ran on a cache.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PipelineRecord {
    /// Its `name:`.
    pub name: String,
    /// The pipeline file, absolute.
    pub file: String,
    /// Its stages when it last ran.
    pub stages: usize,
    /// When it last started a run (Unix ms).
    pub last_run_unix_ms: u64,
    /// Where that run was started.
    pub host: String,
}

/// The folder of the records.
fn dir(store: &Store) -> std::path::PathBuf {
    store.root().join("pipelines")
}

/// Records that pipeline `name` of `file` with `stages` stages starts a run on `store`
/// (written beside and renamed into place, so a reader never sees half a record).
pub fn record_run(store: &Store, name: &str, file: &Path, stages: usize) -> Result<(), PipelineError> {
    let file = std::path::absolute(file).unwrap_or_else(|_| file.to_path_buf());
    let file = file.canonicalize().unwrap_or(file).display().to_string();
    let record = PipelineRecord { name: name.to_string(), file, stages, last_run_unix_ms: now_ms(), host: host_name() };
    let dir = dir(store);
    std::fs::create_dir_all(&dir).map_err(|e| PipelineError::io("create", &dir, e))?;
    let hash = blake3::hash(record.file.as_bytes()).to_hex();
    let safe: String = name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    let path = dir.join(format!("{safe}.{}.json", &hash[..12]));
    let tmp = dir.join(format!(".{safe}.{}.{}.tmp", &hash[..12], std::process::id()));
    let text = serde_json::to_vec_pretty(&record).map_err(|e| PipelineError::io("encode", &path, e.into()))?;
    std::fs::write(&tmp, text).map_err(|e| PipelineError::io("write", &tmp, e))?;
    std::fs::rename(&tmp, &path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        PipelineError::io("rename into", &path, e)
    })
}

/// Every recorded pipeline of `store`, the most recently run first.
pub fn recorded_pipelines(store: &Store) -> Vec<PipelineRecord> {
    let mut out: Vec<PipelineRecord> = std::fs::read_dir(dir(store))
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".json"))
        .filter_map(|e| serde_json::from_slice(&std::fs::read(e.path()).ok()?).ok())
        .collect();
    out.sort_by(|a, b| b.last_run_unix_ms.cmp(&a.last_run_unix_ms).then(a.file.cmp(&b.file)));
    out
}
