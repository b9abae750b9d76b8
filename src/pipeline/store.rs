//! The content-addressed cache (design.md, "Keys and the cache").
//!
//! ```text
//! cache/
//!   objects/ab/abcdef…/     one published stage: its output files + manifest.json
//!   tmp/<key>.<host>.<pid>.<n>/   a stage being computed (same file system, renamed into place)
//!   leases/<key>.lease      who computes a key right now (see `lease.rs`)
//!   trash/                  corrupt entries moved aside before they are recomputed
//!   pins/*.txt              keys (one per line) `arlpipe gc` keeps besides the pipelines named
//!   failed/<key>.json       the last failure of a stage computed here and not published since
//! ```
//!
//! A stage writes into a fresh temp dir; the engine then hashes every output, writes
//! `manifest.json` last and renames the whole directory into `objects/` in one step, so a
//! crash at any moment leaves either no entry or a complete one. Reading an entry checks the
//! blake3 digest of every output against the manifest ([`Store::verify`]); a mismatch is
//! reported and the entry recomputed. Writes are not fsync'ed: the design protects against a
//! killed process, not against a power cut.
//!
//! On a shared file system (a Slurm cluster's NFS or Lustre) the same rules hold: a rename
//! within one directory tree is atomic on the server, and nothing trusts a timestamp: an
//! entry counts as present only when its manifest parses and every output's digest matches
//! what is read back, so an entry whose data another host has not yet flushed reads as
//! corrupt (and is recomputed), never as valid.

use super::key::{KeyRecord, StageKey};
use super::PipelineError;
use super::ending::unless_ending;
use crate::host::{host_name, now_ms, pid_alive};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Digest of one output file of a stage.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct OutputDigest {
    /// Path relative to the entry, `/`-separated.
    pub path: String,
    /// Size in bytes.
    pub bytes: u64,
    /// blake3 of the content, hex.
    pub blake3: String,
}

/// When and how long a stage ran.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Timing {
    /// Start, milliseconds since the Unix epoch.
    pub started_unix_ms: u64,
    /// Wall-clock seconds of the computation (without publishing).
    pub seconds: f64,
    /// Seconds on a CPU (the stage's thread), where recorded (entries computed before
    /// 2026-12-15 have none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu_seconds: Option<f64>,
    /// Floating-point operations of the learners' products in the stage (2 per
    /// multiply-add, `compute::flops_done`), where recorded (not before 2026-12-15's
    /// second session).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flops: Option<u64>,
    /// Bytes of the learners' memory-bound passes (`compute::bytes_done`), where recorded
    /// (not before threads came, 2027-01).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bytes: Option<u64>,
    /// The same bytes by the working set their passes ran in (`compute::WORKING_SETS`),
    /// where recorded (not before 2026-12-17's fourth session).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bytes_by_working_set: Option<[u64; 3]>,
    /// The stage's passes large enough to split over threads, where recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub split: Option<Split>,
}

/// The time a stage spent in passes that threads can split (`compute`): what `plan`
/// needs to predict the stage on more threads.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Split {
    /// Wall seconds in such passes, on however many threads they got.
    pub seconds: f64,
    /// The same, each pass's seconds times its threads (one thread's seconds where the
    /// helpers scale perfectly).
    pub thread_seconds: f64,
}

impl Timing {
    /// The memory-bound passes' bytes for the roofline, where recorded.
    pub fn memory_bytes(&self) -> Option<super::calibrate::Bytes> {
        Some(super::calibrate::Bytes { total: self.bytes?, by_working_set: self.bytes_by_working_set })
    }

    /// The stage's share of sequential time on one thread: what the threads could not split,
    /// over the stage's seconds on one thread (each split pass counted at its threads times
    /// its wall time, an upper bound of one thread's). None where not recorded.
    pub fn sequential_share(&self) -> Option<f64> {
        let split = self.split?;
        let sequential = (self.seconds - split.seconds).max(0.0);
        let one_thread = sequential + split.thread_seconds;
        (one_thread > 0.0).then(|| sequential / one_thread)
    }
}

/// The `manifest.json` of a cache entry: what was computed, from what, by whom.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The stage key (hex); equals `record.key()`.
    pub key: String,
    /// Human-readable run id when it was computed (not part of the key).
    pub run_id: String,
    /// Where the stage sits (kind, benchmark, seed, method, task), to find the closest
    /// cached stage when explaining a miss (not part of the key).
    pub slot: String,
    /// Everything the key was computed from.
    pub record: KeyRecord,
    /// The stage's stream key (hex): what it means, the seed of its random numbers (entries
    /// of key format 1 have none).
    #[serde(default)]
    pub stream: Option<String>,
    /// Set when the entry was not computed under this key but carried over by
    /// `arlpipe accept` from an entry of older code with identical outputs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accepted: Option<Accepted>,
    /// Every output file with its digest, in path order.
    pub outputs: Vec<OutputDigest>,
    /// Timing of the computation.
    pub timing: Timing,
    /// Host that computed it.
    pub host: String,
    /// Process id that computed it.
    pub pid: u32,
    /// arlpipe version that computed it.
    pub version: String,
    /// Set where its outputs may differ between two runs of its key: a Python agent that
    /// does not claim `deterministic` computed it or one of its inputs.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub nondeterministic: bool,
}

/// How an entry came to be under its key without being computed there (`arlpipe accept`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Accepted {
    /// The key of the entry whose outputs it holds (computed by older code).
    pub from: String,
    /// When it was accepted, milliseconds since the Unix epoch.
    pub at_unix_ms: u64,
    /// The run ids of the stages re-run to verify the change, every output identical.
    pub verified: Vec<String>,
}

/// A stage's last failure, as `failed/<key>.json` holds it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FailureRecord {
    /// The stage's run id.
    pub run_id: String,
    /// What went wrong.
    pub message: String,
    /// When, milliseconds since the Unix epoch.
    pub at_unix_ms: u64,
    /// Where.
    pub host: String,
}

/// The state of one key in the store, as a cheap look-up sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Presence {
    /// A published entry (not yet verified).
    Present,
    /// Nothing published.
    Missing,
}

/// The cache rooted at one directory.
#[derive(Debug, Clone)]
pub struct Store {
    root: PathBuf,
}

static NONCE: AtomicU64 = AtomicU64::new(0);

impl Store {
    /// Opens (creating if needed) the cache at `root` and checks that it is writable.
    pub fn open(root: &Path) -> Result<Store, PipelineError> {
        let unusable = |cause| PipelineError::CacheUnusable { path: root.to_path_buf(), cause };
        for sub in ["objects", "tmp", "leases", "trash"] {
            std::fs::create_dir_all(root.join(sub)).map_err(unusable)?;
        }
        let probe = root.join("tmp").join(format!(".probe.{}.{}", std::process::id(), NONCE.fetch_add(1, Ordering::Relaxed)));
        std::fs::write(&probe, b"ok").map_err(unusable)?;
        let _ = std::fs::remove_file(&probe);
        Ok(Store { root: root.to_path_buf() })
    }

    /// The cache at `root` for reading only: nothing is created, a missing cache reads as
    /// empty (`arlpipe plan`, `why`, `show`, `status`).
    pub fn read_only(root: &Path) -> Store {
        Store { root: root.to_path_buf() }
    }

    /// The cache root.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Where the entry of `key` is (or would be) published.
    pub fn object_dir(&self, key: &StageKey) -> PathBuf {
        let hex = key.hex();
        self.root.join("objects").join(&hex[..2]).join(hex)
    }

    /// The directory of lease files.
    pub fn lease_dir(&self) -> PathBuf {
        self.root.join("leases")
    }

    /// Whether an entry is published (its manifest exists); no digest check.
    pub fn presence(&self, key: &StageKey) -> Presence {
        if self.object_dir(key).join("manifest.json").is_file() { Presence::Present } else { Presence::Missing }
    }

    /// Reads the manifest of `key`, if published.
    pub fn manifest(&self, key: &StageKey) -> Result<Option<Manifest>, String> {
        read_manifest(&self.object_dir(key).join("manifest.json"))
    }

    /// Checks a published entry: the manifest parses, names this key, re-hashes to it, and
    /// every output file has its recorded size and digest. `Err` says what is wrong.
    pub fn verify(&self, key: &StageKey) -> Result<Manifest, String> {
        let dir = self.object_dir(key);
        let m = self.manifest(key)?.ok_or_else(|| "manifest.json missing".to_string())?;
        if m.key != key.hex() || m.record.key() != *key {
            return Err("manifest does not match its key".into());
        }
        for o in &m.outputs {
            let p = dir.join(&o.path);
            let bytes = std::fs::read(&p).map_err(|e| format!("{}: {e}", o.path))?;
            if bytes.len() as u64 != o.bytes {
                return Err(format!("{}: {} bytes, manifest says {}", o.path, bytes.len(), o.bytes));
            }
            if blake3::hash(&bytes).to_hex().as_str() != o.blake3 {
                return Err(format!("{}: digest mismatch", o.path));
            }
        }
        Ok(m)
    }

    /// A fresh, empty temp directory for computing `key`, on the cache's file system.
    pub fn staging(&self, key: &StageKey) -> Result<PathBuf, PipelineError> {
        let dir = self.root.join("tmp").join(format!(
            "{}.{}.{}.{}",
            key.hex(),
            host_name(),
            std::process::id(),
            NONCE.fetch_add(1, Ordering::Relaxed)
        ));
        unless_ending(|| std::fs::create_dir_all(&dir)).map_err(|e| PipelineError::io("create", &dir, e))?;
        Ok(dir)
    }

    /// Publishes `staging` as the entry of `key`: hashes its files, writes `manifest.json`
    /// last and renames the directory into place. An existing entry is replaced only when
    /// `replace` is set or it fails verification; otherwise the staging dir is dropped
    /// (another process published the same key first). On error nothing is left behind.
    pub fn publish(&self, key: &StageKey, staging: &Path, mut manifest: Manifest, replace: bool) -> Result<(), PipelineError> {
        let result = (|| {
            manifest.outputs = digest_dir(staging)?;
            manifest.key = key.hex();
            let text = serde_json::to_vec_pretty(&manifest).map_err(|e| PipelineError::io("encode", staging, e.into()))?;
            if std::env::var(DISK_FULL_ENV).is_ok_and(|f| f == "1") {
                return Err(PipelineError::io(
                    "write",
                    staging.join("manifest.json"),
                    std::io::Error::new(std::io::ErrorKind::StorageFull, "No space left on device (simulated)"),
                ));
            }
            let mpath = staging.join("manifest.json");
            std::fs::write(&mpath, text).map_err(|e| PipelineError::io("write", &mpath, e))?;
            let dest = self.object_dir(key);
            let parent = dest.parent().unwrap_or(&self.root);
            std::fs::create_dir_all(parent).map_err(|e| PipelineError::io("create", parent, e))?;
            if dest.exists() {
                if !replace && self.verify(key).is_ok() {
                    let _ = std::fs::remove_dir_all(staging);
                    return Ok(());
                }
                self.quarantine(key)?;
            }
            let _ = std::fs::remove_file(self.root.join("failed").join(format!("{}.json", key.hex())));
            match std::fs::rename(staging, &dest) {
                Ok(()) => Ok(()),
                // Someone published between our check and the rename: theirs is as good.
                Err(_) if self.verify(key).is_ok() => {
                    let _ = std::fs::remove_dir_all(staging);
                    Ok(())
                }
                Err(e) => Err(PipelineError::io("rename", staging, e)),
            }
        })();
        if result.is_err() {
            let _ = std::fs::remove_dir_all(staging);
        }
        result
    }

    /// Moves the entry of `key` out of `objects/` into `trash/` (a corrupt or replaced entry).
    pub fn quarantine(&self, key: &StageKey) -> Result<(), PipelineError> {
        let dir = self.object_dir(key);
        let to = self.root.join("trash").join(format!("{}.{}.{}", key.hex(), std::process::id(), NONCE.fetch_add(1, Ordering::Relaxed)));
        match std::fs::rename(&dir, &to) {
            Ok(()) => {
                let _ = std::fs::remove_dir_all(&to);
                Ok(())
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(PipelineError::io("move aside", &dir, e)),
        }
    }

    /// Removes temp dirs, trash and leases left by processes of this host that no longer run
    /// (a killed `arlpipe run`). Returns how many were removed.
    pub fn clean_stale_temps(&self) -> usize {
        self.remove_temps_of(|p| !pid_alive(p))
    }

    /// Removes this process's own temp dirs, trash and leases: what an interrupted run
    /// releases before it exits, so that nothing waits for the next run to clean up.
    /// From then on the process creates no temp dir and takes no lease ([`super::ending`]).
    pub fn release_own(&self) -> usize {
        let me = std::process::id();
        super::ending::begin();
        self.remove_temps_of(|p| p == me)
    }

    /// Removes the temp dirs, trash and leases of this host's processes whose pid `gone` holds.
    fn remove_temps_of(&self, gone: impl Fn(u32) -> bool) -> usize {
        let pid_alive = |p: u32| !gone(p);
        let host = host_name();
        let mut removed = 0;
        for sub in ["tmp", "trash", "leases"] {
            let Ok(entries) = std::fs::read_dir(self.root.join(sub)) else { continue };
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().to_string();
                let parts: Vec<&str> = name.split('.').collect();
                let dead = match sub {
                    // .probe.<pid>.<n>: the writability probe of `open`.
                    "tmp" if name.starts_with(".probe.") => parts[2].parse::<u32>().is_ok_and(|p| !pid_alive(p)),
                    // <key>.<host>.<pid>.<n>; host names may contain dots.
                    "tmp" if parts.len() >= 4 => {
                        let pid = parts[parts.len() - 2].parse::<u32>().ok();
                        let h = parts[1..parts.len() - 2].join(".");
                        h == host && pid.is_some_and(|p| !pid_alive(p))
                    }
                    "trash" if parts.len() == 3 => parts[1].parse::<u32>().is_ok_and(|p| !pid_alive(p)),
                    // .<key>.<pid>.<n>.tmp and .<key>.stale.<pid>.tmp: half-made leases.
                    "leases" if name.starts_with('.') && parts.len() == 5 => {
                        parts[2].parse::<u32>().or_else(|_| parts[3].parse::<u32>()).is_ok_and(|p| !pid_alive(p))
                    }
                    // <key>.beat.<pid>.<n>.tmp: a heartbeat being written (`lease::touch`).
                    "leases" if parts.len() == 5 && parts[1] == "beat" => parts[2].parse::<u32>().is_ok_and(|p| !pid_alive(p)),
                    // A lease whose holder on this host is gone.
                    "leases" if name.ends_with(".lease") => std::fs::read(e.path())
                        .ok()
                        .and_then(|b| serde_json::from_slice::<super::lease::LeaseInfo>(&b).ok())
                        .is_some_and(|i| i.host == host && !pid_alive(i.pid)),
                    _ => false,
                };
                if dead {
                    let _ = std::fs::remove_dir_all(e.path());
                    let _ = std::fs::remove_file(e.path());
                    removed += 1;
                }
            }
        }
        removed
    }

    /// Records that the stage `key` (`run_id`) failed with `message` (`arlpipe status` shows
    /// it until the stage is published). Best effort: a failure to record is ignored.
    /// Not recorded once this process is ending: what failed then is the refusal of [`super::ending`].
    pub fn record_failure(&self, key: &StageKey, run_id: &str, message: &str) {
        if unless_ending(|| Ok(())).is_err() {
            return;
        }
        let dir = self.root.join("failed");
        let record = FailureRecord { run_id: run_id.to_string(), message: message.to_string(), at_unix_ms: now_ms(), host: host_name() };
        if std::fs::create_dir_all(&dir).is_ok()
            && let Ok(text) = serde_json::to_vec_pretty(&record)
        {
            let tmp = dir.join(format!(".{}.{}.tmp", key.hex(), std::process::id()));
            if std::fs::write(&tmp, text).is_ok() {
                let _ = std::fs::rename(&tmp, dir.join(format!("{}.json", key.hex())));
            }
        }
    }

    /// The recorded failure of `key`, if any.
    pub fn failure(&self, key: &StageKey) -> Option<FailureRecord> {
        let bytes = std::fs::read(self.root.join("failed").join(format!("{}.json", key.hex()))).ok()?;
        serde_json::from_slice(&bytes).ok()
    }

    /// Every published entry's key (by directory name), in key order.
    pub fn keys(&self) -> Vec<StageKey> {
        let mut out = Vec::new();
        let Ok(prefixes) = std::fs::read_dir(self.root.join("objects")) else { return out };
        for p in prefixes.flatten() {
            let Ok(entries) = std::fs::read_dir(p.path()) else { continue };
            for e in entries.flatten() {
                if let Some(k) = StageKey::from_hex(&e.file_name().to_string_lossy()) {
                    out.push(k);
                }
            }
        }
        out.sort();
        out
    }

    /// Every readable manifest of the store (unreadable ones are skipped), in key order.
    pub fn manifests(&self) -> Vec<Manifest> {
        use rayon::prelude::*;
        let keys = self.keys();
        keys.par_iter().filter_map(|k| self.manifest(k).ok().flatten()).collect()
    }

    /// Keys listed in `pins/*.txt` (one hex key per line; `#` starts a comment).
    pub fn pinned(&self) -> Vec<StageKey> {
        let mut out = Vec::new();
        let Ok(entries) = std::fs::read_dir(self.root.join("pins")) else { return out };
        for e in entries.flatten() {
            if let Ok(text) = std::fs::read_to_string(e.path()) {
                out.extend(text.lines().filter_map(|l| StageKey::from_hex(l.split('#').next().unwrap_or("").trim())));
            }
        }
        out
    }
}

/// Environment variable that makes publishing fail as on a full disk (`1`), for tests of
/// the "nothing half-written" guarantee on machines where a small file system cannot be
/// mounted.
pub const DISK_FULL_ENV: &str = "ARLPIPE_TEST_DISK_FULL";

fn read_manifest(path: &Path) -> Result<Option<Manifest>, String> {
    match std::fs::read(path) {
        Ok(bytes) => serde_json::from_slice(&bytes).map(Some).map_err(|e| format!("manifest.json unreadable: {e}")),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(format!("manifest.json: {e}")),
    }
}

/// Digests of every file under `dir` (relative `/` paths, sorted).
pub fn digest_dir(dir: &Path) -> Result<Vec<OutputDigest>, PipelineError> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d).map_err(|e| PipelineError::io("list", &d, e))?;
        for e in entries {
            let e = e.map_err(|e| PipelineError::io("list", &d, e))?;
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                files.push(p);
            }
        }
    }
    let mut out = Vec::with_capacity(files.len());
    for p in files {
        let bytes = std::fs::read(&p).map_err(|e| PipelineError::io("read", &p, e))?;
        let rel = p.strip_prefix(dir).unwrap_or(&p).to_string_lossy().replace('\\', "/");
        out.push(OutputDigest { path: rel, bytes: bytes.len() as u64, blake3: blake3::hash(&bytes).to_hex().to_string() });
    }
    out.sort_by(|a, b| a.path.cmp(&b.path));
    Ok(out)
}
