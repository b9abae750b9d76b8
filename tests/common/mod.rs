//! Helpers of the pipeline tests: run the `arlpipe` binary on a temp cache with toy pipelines.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// What one `arlpipe` invocation returned.
pub struct Out {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

/// A command for the binary with a clean environment for the variables arlpipe reads.
pub fn command(cache: &Path, args: &[&str], envs: &[(&str, &str)]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_arlpipe"));
    c.arg("--cache").arg(cache).args(args);
    for v in ["ARLPIPE_TOY_LOG", "ARLPIPE_FINGERPRINT_OVERRIDE", "ARLPIPE_TEST_DISK_FULL", "ARLPIPE_CACHE", "ARLPIPE_TOY_PERTURB"] {
        c.env_remove(v);
    }
    for (k, v) in envs {
        c.env(k, v);
    }
    c.stdin(Stdio::null());
    // In the test's own folder, so verbs that look at `./pipelines` (gc) see the test's
    // files, not the project's.
    if let Some(dir) = cache.parent().filter(|d| d.is_dir()) {
        c.current_dir(dir);
    }
    c
}

/// Runs the binary and collects its output.
pub fn arlpipe(cache: &Path, args: &[&str], envs: &[(&str, &str)]) -> Out {
    let o = command(cache, args, envs).output().expect("spawn arlpipe");
    Out {
        code: o.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

/// A toy pipeline: seeds 1 and 2, `sum` with an lr grid of [0.1, `lr2`], `max`, 3 tasks.
/// Stages: 2 babble + 3 grid points × 2 seeds × (1 init + 3 train + 6 eval) = 62.
pub fn toy_yaml(lr2: &str, work_ms: u64) -> String {
    format!(
        "name: toy-test\n\
         benchmarks: [toy]\n\
         seeds: [1, 2]\n\
         defaults: {{tasks: 3, task_steps: 50, eval_episodes: 4}}\n\
         bench: {{toy: {{work_ms: {work_ms}}}}}\n\
         methods:\n  \
           sum:\n    kind: toy_sum\n    params: {{babble_steps: 20}}\n    grid: {{lr: [0.1, {lr2}]}}\n  \
           max:\n    kind: toy_max\n\
         reports:\n  - {{kind: pnm_table, group_by: [benchmark, lr]}}\n"
    )
}

/// Number of compute stages of [`toy_yaml`].
pub const TOY_STAGES: usize = 62;

/// Writes `text` to `dir/name` and returns the path as a string.
pub fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

/// Lines of the toy execution log (`<kind> <key>`), empty if it does not exist.
pub fn log_lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path).map(|s| s.lines().map(String::from).collect()).unwrap_or_default()
}

/// The plan as JSON rows.
pub fn plan_json(cache: &Path, file: &str, envs: &[(&str, &str)]) -> Vec<serde_json::Value> {
    let o = arlpipe(cache, &["plan", file, "--json"], envs);
    assert_eq!(o.code, 0, "plan failed: {}", o.stderr);
    serde_json::from_str(&o.stdout).unwrap()
}

/// Every published manifest under `cache/objects`, as (key, outputs JSON), sorted by key.
pub fn published(cache: &Path) -> Vec<(String, serde_json::Value)> {
    let mut out = Vec::new();
    let objects = cache.join("objects");
    for p in std::fs::read_dir(&objects).into_iter().flatten().flatten() {
        for e in std::fs::read_dir(p.path()).into_iter().flatten().flatten() {
            let m: serde_json::Value =
                serde_json::from_slice(&std::fs::read(e.path().join("manifest.json")).expect("manifest")).unwrap();
            out.push((m["key"].as_str().unwrap().to_string(), m["outputs"].clone()));
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

/// Entries left in `cache/tmp` (a clean cache has none).
pub fn temp_entries(cache: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(cache.join("tmp")).into_iter().flatten().flatten().map(|e| e.path()).collect()
}

/// run id (without the hash) → bytes of every output file of that stage.
pub fn outputs(cache: &Path) -> std::collections::BTreeMap<String, Vec<(String, Vec<u8>)>> {
    let mut out = std::collections::BTreeMap::new();
    for (key, _) in published(cache) {
        let dir = cache.join("objects").join(&key[..2]).join(&key);
        let manifest: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
        let run_id = arlpipe::pipeline::plain_run_id(manifest["run_id"].as_str().unwrap());
        let mut files = Vec::new();
        let mut stack = vec![dir.clone()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else if p.file_name().unwrap() != "manifest.json" {
                    files.push((p.strip_prefix(&dir).unwrap().display().to_string(), std::fs::read(&p).unwrap()));
                }
            }
        }
        files.sort();
        out.insert(run_id, files);
    }
    out
}
