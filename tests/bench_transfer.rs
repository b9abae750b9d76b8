//! The benchmarks' tasks interfere: a policy trained on one task does not solve another
//! zero-shot (the failure of this project's first LF, where one colour-blind line detector
//! solved all four tasks). Per benchmark, one DDQN+ER-5000 is trained on task 1 alone
//! (T = 5000, the paper's task length) and evaluated on task 2 (`eval_tasks: all`).
//!
//! "Solved" is measured against the scripted controller of `tests/bench_policies.rs`: the
//! trained task must reach at least half the scripted return (so the probe has learnt
//! something to transfer), and task 2 must stay below 80 % of its scripted return.
//! `pipelines/transfer-probe.yaml` runs the same probe on all four tasks and after task 2.
//!
//! RP is measured and printed but not asserted: its tasks share what a pursuit needs. With
//! the authors' runner albedos (red (1, .1, .1), green (.1, 1, .1), blue (.1, .1, 1),
//! yellow (1, 1, .1)) every runner but the blue sphere is still darker than the lit floor
//! (0.26) and the sky (0.7) in the blue channel, and whether the policy trained on the red
//! cube catches the green capsule zero-shot depends on the random stream: 42.15 of the
//! scripted 48.89 when a train stage's stream held the run's number of tasks (`tasks: 1`),
//! 0.90 since it holds the benchmark's (issue 25; measured 2026-12-17: task 1 44.02 of
//! 43.08, the blue sphere 32.94, the yellow cylinder 44.84). PO and LF on the same run: PO
//! task 1 11.69 of 11.99, task 2 10.07 of 21.19 (48 %); LF task 1 24.40 of 24.65, task 2
//! 8.04 of 24.65. Before the authors' colours RP also depended on the seed (34 of the
//! scripted 36 with `tasks: 1`, 6 with `tasks: 2`). That is a finding about the benchmark,
//! not something to tune away.

mod common;

use arlpipe::bench::{make_env, rollout, BenchConfig, BenchmarkId, ScriptedPolicy};
use arlpipe::rng::rng_from_seed;
use common::*;

const PROBE: &str = "\
name: probe
benchmarks: [po, lf, rp]
seeds: [1]
defaults: {tasks: 1, task_steps: 5000, eval_episodes: 25, eval_tasks: all}
methods:
  ddqn-er:
    kind: ddqn
    params: {replay: er, M: 5000}
reports: []
";

fn scripted_return(id: BenchmarkId, task: usize) -> f32 {
    let mut env = make_env(id, &BenchConfig::default()).unwrap();
    env.set_task(task).unwrap();
    let mut rng = rng_from_seed(5);
    let n = 20;
    let total: f32 = (0..n)
        .map(|_| rollout(env.as_mut(), &mut ScriptedPolicy::new(id), &mut rng, id.eval_max_steps(), |_, _, _| {}).unwrap().total())
        .sum();
    total / n as f32
}

#[test]
fn a_policy_trained_on_task_1_does_not_solve_task_2_zero_shot() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "probe.yaml", PROBE);
    let cache = dir.path().join("cache");
    let out = arlpipe(&cache, &["run", &file, "-j", "2"], &[]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let mut returns = std::collections::BTreeMap::new();
    for (key, _) in published(&cache) {
        let dir = cache.join("objects").join(&key[..2]).join(&key);
        let manifest: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
        let run_id = manifest["run_id"].as_str().unwrap().split('@').next().unwrap().to_string();
        if let Ok(bytes) = std::fs::read(dir.join("returns.json")) {
            let r: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
            returns.insert(run_id, r["mean_return"].as_f64().unwrap() as f32);
        }
    }
    for id in [BenchmarkId::Po, BenchmarkId::Lf, BenchmarkId::Rp] {
        let p = |m: usize| returns[&format!("{id}/seed1/ddqn-er/train1/eval{m}")];
        let (own, other) = (p(1), p(2));
        let (s1, s2) = (scripted_return(id, 0), scripted_return(id, 1));
        println!(
            "{id}: task 1 {own:.2} (scripted {s1:.2}), task 2 zero-shot {other:.2} (scripted {s2:.2}), tasks 3, 4 zero-shot {:.2}, {:.2}",
            p(3),
            p(4)
        );
        if id == BenchmarkId::Rp {
            continue;
        }
        assert!(own >= 0.5 * s1, "{id}: the probe did not learn task 1: {own} against the scripted {s1}");
        assert!(other < 0.8 * s2, "{id}: a policy trained on task 1 solves task 2 zero-shot: {other} against the scripted {s2}");
    }
}
