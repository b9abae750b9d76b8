//! The Slurm commands arlpipe calls (`sbatch`, `squeue`/`sacct`, `scancel`, `scontrol`,
//! `sinfo`) and the parsing of what they print. Every call is one process; the executor
//! makes one queue query per poll round for all jobs of a pipeline, never one per job.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

/// What can go wrong talking to Slurm.
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    /// A Slurm command is not installed.
    #[error("`{command}` is not on PATH: the Slurm executor needs Slurm's client commands (run on a login node of the cluster, or install slurm-client)")]
    NotInstalled {
        /// The command.
        command: String,
    },
    /// A Slurm command ran but failed.
    #[error("`{command}` failed: {stderr}")]
    Failed {
        /// The command line.
        command: String,
        /// What it printed on stderr.
        stderr: String,
    },
    /// The pipeline asks for a partition the cluster does not have.
    #[error("slurm partition `{name}` does not exist on this cluster (it has: {existing}); fix `slurm.partition` in the pipeline")]
    NoSuchPartition {
        /// The partition asked for.
        name: String,
        /// The cluster's partitions.
        existing: String,
    },
    /// A command printed something this parser does not understand.
    #[error("cannot read the output of `{command}`: {detail}")]
    Unparsable {
        /// The command.
        command: String,
        /// What was wrong.
        detail: String,
    },
}

/// Runs `program args…` and returns its stdout.
fn run(program: &str, args: &[String]) -> Result<String, SlurmError> {
    let line = || std::iter::once(program.to_string()).chain(args.iter().cloned()).collect::<Vec<_>>().join(" ");
    let out = Command::new(program).args(args).output().map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => SlurmError::NotInstalled { command: program.to_string() },
        _ => SlurmError::Failed { command: line(), stderr: e.to_string() },
    })?;
    if !out.status.success() {
        let stderr = String::from_utf8_lossy(&out.stderr).trim().to_string();
        return Err(SlurmError::Failed { command: line(), stderr: if stderr.is_empty() { format!("exit status {}", out.status) } else { stderr } });
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Where a task of an array job stands.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TaskState {
    /// Waiting for resources or dependencies.
    Pending,
    /// Started and not finished.
    Running,
    /// Finished with exit status 0.
    Completed,
    /// Finished otherwise: Slurm's state (`FAILED`, `TIMEOUT`, `CANCELLED`, `OUT_OF_MEMORY`,
    /// `NODE_FAIL`, …) and its reason, as Slurm printed them.
    Ended {
        /// Slurm's state name.
        state: String,
        /// Slurm's reason field (may be empty).
        reason: String,
    },
}

impl TaskState {
    /// Reads a state as squeue's `%T` or sacct's `State` prints it.
    pub fn parse(state: &str, reason: &str) -> TaskState {
        // sacct prints "CANCELLED by 0".
        let name = state.split_whitespace().next().unwrap_or("").trim_end_matches('+');
        match name {
            "PENDING" | "REQUEUED" | "REQUEUE_HOLD" | "REQUEUE_FED" | "RESV_DEL_HOLD" | "SUSPENDED" | "STOPPED" => TaskState::Pending,
            "RUNNING" | "CONFIGURING" | "COMPLETING" | "RESIZING" | "SIGNALING" | "STAGE_OUT" => TaskState::Running,
            "COMPLETED" => TaskState::Completed,
            _ => TaskState::Ended { state: name.to_string(), reason: reason.trim().to_string() },
        }
    }

    /// Still queued or running.
    pub fn is_active(&self) -> bool {
        matches!(self, TaskState::Pending | TaskState::Running)
    }
}

/// One array task: the array's job id and the task index.
pub type TaskId = (String, u32);

/// Expands a job id as squeue/sacct print it: `123_4` → one task; `123_[0-3,7%2]` → tasks
/// 0,1,2,3,7 (the throttle after `%` is dropped); a plain `123` (not an array) → none.
pub fn expand_job_id(id: &str) -> Vec<TaskId> {
    let Some((job, tasks)) = id.split_once('_') else { return Vec::new() };
    let tasks = tasks.trim_start_matches('[').trim_end_matches(']');
    let tasks = tasks.split('%').next().unwrap_or("");
    let mut out = Vec::new();
    for part in tasks.split(',') {
        match part.split_once('-') {
            Some((a, b)) => {
                if let (Ok(a), Ok(b)) = (a.parse::<u32>(), b.parse::<u32>()) {
                    out.extend((a..=b).map(|t| (job.to_string(), t)));
                }
            }
            None => {
                if let Ok(t) = part.parse::<u32>() {
                    out.push((job.to_string(), t));
                }
            }
        }
    }
    out
}

/// Parses `id|state|reason` lines (squeue `-o %i|%T|%r`, sacct `-P -o JobID,State,Reason`).
/// sacct lists a task twice when it was requeued; the last line wins.
pub fn parse_states(text: &str) -> BTreeMap<TaskId, TaskState> {
    let mut out = BTreeMap::new();
    for line in text.lines() {
        let mut cols = line.split('|');
        let (Some(id), Some(state)) = (cols.next(), cols.next()) else { continue };
        let reason = cols.next().unwrap_or("");
        let state = TaskState::parse(state.trim(), reason);
        for task in expand_job_id(id.trim()) {
            out.insert(task, state.clone());
        }
    }
    out
}

/// Reads `MaxArraySize` from `scontrol show config` (Slurm's default is 1001).
pub fn parse_max_array_size(config: &str) -> Option<u32> {
    config_value(config, "MaxArraySize")?.parse().ok()
}

fn config_value<'a>(config: &'a str, name: &str) -> Option<&'a str> {
    config.lines().find_map(|l| {
        let (k, v) = l.split_once('=')?;
        (k.trim() == name).then(|| v.trim())
    })
}

/// The `--array` argument for `n` tasks, throttled to `throttle` at once.
pub fn array_arg(n: usize, throttle: Option<u32>) -> String {
    let mut s = format!("0-{}", n.saturating_sub(1));
    if let Some(t) = throttle {
        s.push_str(&format!("%{t}"));
    }
    s
}

/// The cluster as arlpipe sees it: its limits, read once per run.
#[derive(Debug, Clone)]
pub struct Cluster {
    /// Largest array size (`MaxArraySize`); arrays hold at most `max_array_size - 1` tasks.
    pub max_array_size: u32,
    /// Whether `sacct` has a job database to ask; otherwise squeue is the queue query.
    pub accounting: bool,
    /// Partitions (`sinfo`), the default one marked by Slurm with `*` removed.
    pub partitions: Vec<String>,
}

impl Cluster {
    /// Asks `scontrol` and `sinfo` about the cluster (fails clearly without `sbatch`).
    pub fn discover() -> Result<Cluster, SlurmError> {
        // Checked first so a machine without Slurm gets the message about sbatch.
        which("sbatch")?;
        let config = run("scontrol", &["show".into(), "config".into()])?;
        let max_array_size = parse_max_array_size(&config).unwrap_or(1001);
        let storage = config_value(&config, "AccountingStorageType").unwrap_or("accounting_storage/none");
        let accounting = !storage.ends_with("/none") && which("sacct").is_ok();
        let parts = run("sinfo", &["-h".into(), "-o".into(), "%P".into()])?;
        let partitions = parts.lines().map(|p| p.trim().trim_end_matches('*').to_string()).filter(|p| !p.is_empty()).collect();
        Ok(Cluster { max_array_size, accounting, partitions })
    }

    /// Checks that `partition` exists.
    pub fn check_partition(&self, partition: &str) -> Result<(), SlurmError> {
        if self.partitions.iter().any(|p| p == partition) {
            return Ok(());
        }
        Err(SlurmError::NoSuchPartition { name: partition.to_string(), existing: self.partitions.join(", ") })
    }

    /// The states of every task of every job named `job_name`: one squeue (or sacct) call.
    pub fn states(&self, job_name: &str) -> Result<BTreeMap<TaskId, TaskState>, SlurmError> {
        let text = if self.accounting {
            run("sacct", &["-n".into(), "-X".into(), "-P".into(), format!("--name={job_name}"), "-o".into(), "JobID,State,Reason".into(), "-S".into(), "now-30days".into()])?
        } else {
            run("squeue", &["-h".into(), "-r".into(), "--states=all".into(), format!("--name={job_name}"), "-o".into(), "%i|%T|%r".into()])?
        };
        Ok(parse_states(&text))
    }
}

fn which(program: &str) -> Result<(), SlurmError> {
    let found = std::env::var_os("PATH")
        .map(|paths| std::env::split_paths(&paths).any(|d| d.join(program).is_file()))
        .unwrap_or(false);
    if found { Ok(()) } else { Err(SlurmError::NotInstalled { command: program.to_string() }) }
}

/// Submits a batch script and returns the job id (`sbatch --parsable`).
pub fn sbatch(options: &[String], script: &Path) -> Result<String, SlurmError> {
    let mut args = vec!["--parsable".to_string()];
    args.extend(options.iter().cloned());
    args.push(script.display().to_string());
    let out = run("sbatch", &args)?;
    // `--parsable` prints "jobid" or "jobid;cluster".
    let id = out.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(SlurmError::Unparsable { command: "sbatch --parsable".into(), detail: format!("expected a job id, got `{}`", out.trim()) });
    }
    Ok(id)
}

/// Cancels jobs (whole arrays or single tasks such as `123_4`).
pub fn scancel(ids: &[String]) -> Result<(), SlurmError> {
    if ids.is_empty() {
        return Ok(());
    }
    run("scancel", ids).map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn job_ids_of_pending_and_running_array_tasks_expand_to_tasks() {
        assert_eq!(expand_job_id("17_3"), vec![("17".to_string(), 3)]);
        let t: Vec<u32> = expand_job_id("17_[0-2,5%2]").into_iter().map(|t| t.1).collect();
        assert_eq!(t, vec![0, 1, 2, 5]);
        assert!(expand_job_id("17").is_empty());
    }

    #[test]
    fn states_from_squeue_and_sacct_lines() {
        let text = "12_0|COMPLETED|None\n12_1|FAILED|NonZeroExitCode\n12_[2-3]|PENDING|Dependency\n13_0|CANCELLED by 0|None\n13_1|OUT_OF_MEMORY|OutOfMemory\n";
        let s = parse_states(text);
        assert_eq!(s[&("12".into(), 0)], TaskState::Completed);
        assert_eq!(s[&("12".into(), 1)], TaskState::Ended { state: "FAILED".into(), reason: "NonZeroExitCode".into() });
        assert_eq!(s[&("12".into(), 3)], TaskState::Pending);
        assert_eq!(s[&("13".into(), 0)], TaskState::Ended { state: "CANCELLED".into(), reason: "None".into() });
        assert!(matches!(&s[&("13".into(), 1)], TaskState::Ended { state, .. } if state == "OUT_OF_MEMORY"));
        assert_eq!(s.len(), 6);
    }

    #[test]
    fn max_array_size_is_read_from_scontrol() {
        let cfg = "JobCompType             = jobcomp/filetxt\nMaxArraySize            = 1001\nMaxJobCount = 10000\n";
        assert_eq!(parse_max_array_size(cfg), Some(1001));
        assert_eq!(parse_max_array_size("Nothing = here"), None);
        assert_eq!(array_arg(5, Some(2)), "0-4%2");
        assert_eq!(array_arg(1, None), "0-0");
    }

    #[test]
    fn a_missing_partition_names_the_existing_ones() {
        let c = Cluster { max_array_size: 1001, accounting: false, partitions: vec!["debug".into(), "gpu".into()] };
        assert!(c.check_partition("gpu").is_ok());
        let e = c.check_partition("cpu").unwrap_err().to_string();
        assert!(e.contains("`cpu` does not exist") && e.contains("debug, gpu"), "{e}");
    }
}
