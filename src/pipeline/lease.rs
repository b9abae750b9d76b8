//! Per-key leases: the promise "I am computing this key", so two `arlpipe run`s (or cluster
//! jobs) on one cache never compute a stage twice.
//!
//! A lease is the file `leases/<key>.lease`, created exclusively (`O_EXCL`), holding the
//! holder's host, pid, Slurm job id, start time and heartbeat. The heartbeat is written into
//! the file (replaced by a rename), not taken from its mtime: on a shared file system mtimes
//! come from the server's clock and attribute caches, so they say little about the holder.
//! A lease is stale, and may be taken over, when its holder is a process of this host that no
//! longer runs, or its last heartbeat is older than the time-to-live (hosts of one cluster
//! must keep their clocks within a fraction of it, which NTP does).
//! Taking over renames the stale file away first, so of two processes that both saw it stale
//! exactly one wins; a winner that finds it renamed a fresh lease puts it back.

use super::key::StageKey;
use super::ending::unless_ending;
use crate::host::{host_name, now_ms, pid_alive};
use std::fs::OpenOptions;
use std::io::Write;
use std::sync::atomic::{AtomicU64, Ordering};

static NONCE: AtomicU64 = AtomicU64::new(0);
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Who holds a lease.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct LeaseInfo {
    /// Host name of the holder.
    pub host: String,
    /// Process id of the holder.
    pub pid: u32,
    /// Slurm job id of the holder, if any.
    pub job_id: Option<String>,
    /// When it was taken, ms since the Unix epoch.
    pub started_unix_ms: u64,
    /// The holder's last heartbeat, ms since the Unix epoch (its own clock).
    #[serde(default)]
    pub beat_unix_ms: u64,
}

/// What trying to take a lease found.
#[derive(Debug)]
pub enum Acquire {
    /// The lease is ours until dropped.
    Got(Lease),
    /// Another live holder has it.
    Held(Option<LeaseInfo>),
}

/// A held lease; dropping it releases it.
#[derive(Debug)]
pub struct Lease {
    path: PathBuf,
}

impl Lease {
    /// Writes a heartbeat into the lease file.
    pub fn heartbeat(&self) {
        touch(&self.path);
    }
    /// The lease file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for Lease {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Writes a heartbeat into the lease at `path`, if this process holds it: the lease is
/// rewritten beside and renamed over, so readers see the old or the new content, never half.
/// A lease taken over by another process (this one was presumed dead) is left alone.
pub fn touch(path: &Path) {
    let Some(mut info) = read_info(path) else { return };
    if info.host != host_name() || info.pid != std::process::id() {
        return;
    }
    info.beat_unix_ms = now_ms();
    let tmp = path.with_extension(format!("beat.{}.{}.tmp", std::process::id(), NONCE.fetch_add(1, Ordering::Relaxed)));
    // Under the ending gate: a heartbeat renamed over a lease the release just removed would
    // bring it back.
    let _ = unless_ending(|| {
        let written = serde_json::to_vec(&info).ok().is_some_and(|bytes| std::fs::write(&tmp, bytes).is_ok());
        if !written || std::fs::rename(&tmp, path).is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        Ok(())
    });
}

/// The lease file of `key` in `dir`.
pub fn lease_path(dir: &Path, key: &StageKey) -> PathBuf {
    dir.join(format!("{}.lease", key.hex()))
}

fn read_info(path: &Path) -> Option<LeaseInfo> {
    serde_json::from_slice(&std::fs::read(path).ok()?).ok()
}

/// Whether the lease at `path` is stale under `ttl` (its holder is gone or silent).
/// A lease that vanished counts as stale (free); one that cannot be read (being replaced
/// right now) does not.
pub fn is_stale(path: &Path, ttl: Duration) -> bool {
    if !path.exists() {
        return true;
    }
    let Some(info) = read_info(path) else { return false };
    if info.host == host_name() && !pid_alive(info.pid) {
        return true;
    }
    let last = info.beat_unix_ms.max(info.started_unix_ms);
    now_ms().saturating_sub(last) > ttl.as_millis() as u64
}

/// Who holds the lease of `key`, if it is held and not stale.
pub fn holder(dir: &Path, key: &StageKey, ttl: Duration) -> Option<LeaseInfo> {
    let path = lease_path(dir, key);
    if !path.exists() || is_stale(&path, ttl) {
        return None;
    }
    Some(read_info(&path).unwrap_or(LeaseInfo { host: "?".into(), pid: 0, job_id: None, started_unix_ms: 0, beat_unix_ms: 0 }))
}

/// Tries to take the lease of `key`, taking over a stale one. Refused (`Interrupted`) once
/// this process is releasing what it holds before it exits (`Store::release_own`).
pub fn acquire(dir: &Path, key: &StageKey, ttl: Duration) -> std::io::Result<Acquire> {
    unless_ending(|| acquire_now(dir, key, ttl))
}

fn acquire_now(dir: &Path, key: &StageKey, ttl: Duration) -> std::io::Result<Acquire> {
    let path = lease_path(dir, key);
    let info = LeaseInfo {
        host: host_name(),
        pid: std::process::id(),
        job_id: std::env::var("SLURM_JOB_ID").ok(),
        started_unix_ms: now_ms(),
        beat_unix_ms: now_ms(),
    };
    // The lease appears with its content in one step (a hard link of a finished file), so
    // no reader, and no process killed half-way, ever sees an empty lease.
    let tmp = dir.join(format!(".{}.{}.{}.tmp", key.hex(), std::process::id(), NONCE.fetch_add(1, Ordering::Relaxed)));
    {
        let mut f = OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        f.write_all(&serde_json::to_vec(&info).unwrap_or_default())?;
    }
    let result = (|| {
        for _ in 0..3 {
            match std::fs::hard_link(&tmp, &path) {
                Ok(()) => return Ok(Acquire::Got(Lease { path: path.clone() })),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    if !is_stale(&path, ttl) {
                        return Ok(Acquire::Held(read_info(&path)));
                    }
                    let aside = dir.join(format!(".{}.stale.{}.tmp", key.hex(), std::process::id()));
                    if std::fs::rename(&path, &aside).is_ok() {
                        if is_stale(&aside, ttl) {
                            let _ = std::fs::remove_file(&aside);
                        } else {
                            // We moved a lease someone took in the meantime: put it back.
                            let _ = std::fs::hard_link(&aside, &path);
                            let _ = std::fs::remove_file(&aside);
                            return Ok(Acquire::Held(read_info(&path)));
                        }
                    }
                }
                Err(e) => return Err(e),
            }
        }
        Ok(Acquire::Held(read_info(&path)))
    })();
    let _ = std::fs::remove_file(&tmp);
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_acquire_is_refused_until_the_first_is_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let key = StageKey([3; 32]);
        let ttl = Duration::from_secs(30);
        let first = acquire(dir.path(), &key, ttl).unwrap();
        assert!(matches!(first, Acquire::Got(_)));
        assert!(matches!(acquire(dir.path(), &key, ttl).unwrap(), Acquire::Held(Some(_))));
        assert!(holder(dir.path(), &key, ttl).is_some());
        drop(first);
        assert!(holder(dir.path(), &key, ttl).is_none());
        assert!(matches!(acquire(dir.path(), &key, ttl).unwrap(), Acquire::Got(_)));
    }

    #[test]
    fn lease_of_a_dead_process_or_silent_holder_is_taken_over() {
        let dir = tempfile::tempdir().unwrap();
        let key = StageKey([4; 32]);
        let path = lease_path(dir.path(), &key);
        // A pid that cannot be running (beyond pid_max).
        let dead = LeaseInfo { host: host_name(), pid: 4_194_305, job_id: None, started_unix_ms: now_ms(), beat_unix_ms: now_ms() };
        std::fs::write(&path, serde_json::to_vec(&dead).unwrap()).unwrap();
        assert!(matches!(acquire(dir.path(), &key, Duration::from_secs(3600)).unwrap(), Acquire::Got(_)));
        // A live holder on another host, silent for longer than the ttl.
        let key2 = StageKey([5; 32]);
        let path2 = lease_path(dir.path(), &key2);
        // Its heartbeat is what counts, not the file's mtime (which is fresh here).
        let beat = now_ms() - 120_000;
        let other = LeaseInfo { host: "elsewhere".into(), pid: 1, job_id: None, started_unix_ms: beat, beat_unix_ms: beat };
        std::fs::write(&path2, serde_json::to_vec(&other).unwrap()).unwrap();
        assert!(matches!(acquire(dir.path(), &key2, Duration::from_secs(3600)).unwrap(), Acquire::Held(_)));
        assert!(matches!(acquire(dir.path(), &key2, Duration::from_secs(60)).unwrap(), Acquire::Got(_)));
    }

    #[test]
    fn heartbeat_is_written_into_the_lease_by_its_holder_only() {
        let dir = tempfile::tempdir().unwrap();
        let key = StageKey([6; 32]);
        let Acquire::Got(lease) = acquire(dir.path(), &key, Duration::from_secs(30)).unwrap() else { panic!("not taken") };
        let before = read_info(lease.path()).unwrap().beat_unix_ms;
        std::thread::sleep(Duration::from_millis(5));
        lease.heartbeat();
        assert!(read_info(lease.path()).unwrap().beat_unix_ms > before);
        // Someone else's lease is not touched.
        let path = lease_path(dir.path(), &StageKey([8; 32]));
        let other = LeaseInfo { host: "elsewhere".into(), pid: 1, job_id: None, started_unix_ms: 1, beat_unix_ms: 1 };
        std::fs::write(&path, serde_json::to_vec(&other).unwrap()).unwrap();
        touch(&path);
        assert_eq!(read_info(&path).unwrap(), other);
    }
}
