//! The submission ledger: `CACHE/slurm/<pipeline>/jobs.jsonl`, one line per submitted
//! array, saying which stage keys its tasks compute and where their logs go. Slurm knows job
//! ids and states; the ledger maps them back to stages, so `arlpipe status` and a second
//! `arlpipe run` (after `--detach` or a crash) know what is already queued with one queue
//! query, without asking Slurm about each job.

use crate::pipeline::key::StageKey;
use std::io::Write;
use std::path::{Path, PathBuf};

/// One submitted array job.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ArrayRecord {
    /// Slurm's job id of the array.
    pub job_id: String,
    /// The array's name within its submission (`w2-train`).
    pub tag: String,
    /// Stage kind of every task.
    pub kind: String,
    /// Stage key (hex) of task i at position i.
    pub keys: Vec<String>,
    /// Run id of task i (for messages).
    pub run_ids: Vec<String>,
    /// Attempt of each task (1 = first submission).
    pub attempts: Vec<u32>,
    /// Log file pattern; `%a` stands for the task index.
    pub log: String,
    /// Array job ids this one waits for (`afterok`).
    pub after: Vec<String>,
    /// When it was submitted, ms since the Unix epoch.
    pub submitted_unix_ms: u64,
}

impl ArrayRecord {
    /// The log file of task `task`.
    pub fn log_of(&self, task: u32) -> PathBuf {
        PathBuf::from(self.log.replace("%a", &task.to_string()))
    }
    /// The task index computing `key`, if this array has it.
    pub fn task_of(&self, key: &StageKey) -> Option<u32> {
        let hex = key.hex();
        self.keys.iter().position(|k| *k == hex).map(|p| p as u32)
    }
}

/// The ledger file of one pipeline.
#[derive(Debug, Clone)]
pub struct Ledger {
    path: PathBuf,
}

impl Ledger {
    /// The ledger in `dir` (`CACHE/slurm/<pipeline>`).
    pub fn new(dir: &Path) -> Ledger {
        Ledger { path: dir.join("jobs.jsonl") }
    }

    /// Every array ever submitted for the pipeline, oldest first. Unreadable lines (a
    /// process killed mid-write) are skipped: losing one record only means a stage may be
    /// submitted again, which its lease makes harmless.
    pub fn read(&self) -> Vec<ArrayRecord> {
        let Ok(text) = std::fs::read_to_string(&self.path) else { return Vec::new() };
        text.lines().filter_map(|l| serde_json::from_str(l).ok()).collect()
    }

    /// Appends one record (a single `write` of one line, so concurrent appenders do not
    /// interleave within a line).
    pub fn append(&self, record: &ArrayRecord) -> std::io::Result<()> {
        if let Some(parent) = self.path.parent() {
            std::fs::create_dir_all(parent)?;
        }
        let mut line = serde_json::to_vec(record).map_err(std::io::Error::other)?;
        line.push(b'\n');
        let mut f = std::fs::OpenOptions::new().create(true).append(true).open(&self.path)?;
        f.write_all(&line)?;
        f.sync_data()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_round_trip_and_name_their_tasks_logs() {
        let dir = tempfile::tempdir().unwrap();
        let ledger = Ledger::new(dir.path());
        assert!(ledger.read().is_empty());
        let key = StageKey([7; 32]);
        let rec = ArrayRecord {
            job_id: "42".into(),
            tag: "w0-babble".into(),
            kind: "babble".into(),
            keys: vec![StageKey([1; 32]).hex(), key.hex()],
            run_ids: vec!["a".into(), "b".into()],
            attempts: vec![1, 2],
            log: "/c/logs/w0-babble_%a.log".into(),
            after: vec![],
            submitted_unix_ms: 5,
        };
        ledger.append(&rec).unwrap();
        ledger.append(&ArrayRecord { job_id: "43".into(), ..rec.clone() }).unwrap();
        let back = ledger.read();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0], rec);
        assert_eq!(back[1].task_of(&key), Some(1));
        assert_eq!(back[1].log_of(1), PathBuf::from("/c/logs/w0-babble_1.log"));
    }
}
