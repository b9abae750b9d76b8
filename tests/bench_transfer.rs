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
//! RP is not asserted: its tasks share what a pursuit needs (every runner is darker than the
//! gray ground in the blue channel but the blue sphere), and whether a policy trained on
//! the red cube catches the green capsule depends on the seed (measured: 34 of the scripted
//! 36 with `tasks: 1`, 6 with `tasks: 2`; README, "Fidelity"). That is a finding about the
//! benchmark, not something to tune away.
//!
//! PO is not asserted either, since issue 25 (a train stage's random stream no longer
//! depends on the run's number of tasks, so this probe now trains task 1 on the stream of
//! a 4-task run): its task-1 policy (red · heavy) reaches 16.38 of the scripted 16.12 on
//! task 2 (blue · light) on seed 1, 15.18 and 14.66 on seeds 2 and 3; the stream of the old
//! `tasks: 1` key stayed below 80 %, that of `tasks: 2` gave 10.08 (README). Whether PO's
//! task 1 transfers to task 2 zero-shot depends on the stream, as RP's does. PO's task 1
//! must still be learnt.

mod common;

use arlpipe::bench::{make_env, rollout, BenchConfig, BenchmarkId, ScriptedPolicy};
use arlpipe::rng::rng_from_seed;
use common::*;

const PROBE: &str = "\
name: probe
benchmarks: [po, lf]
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
    for id in [BenchmarkId::Po, BenchmarkId::Lf] {
        let p = |m: usize| returns[&format!("{id}/seed1/ddqn-er/train1/eval{m}")];
        let (own, other) = (p(1), p(2));
        let (s1, s2) = (scripted_return(id, 0), scripted_return(id, 1));
        println!("{id}: task 1 {own:.2} (scripted {s1:.2}), task 2 zero-shot {other:.2} (scripted {s2:.2})");
        assert!(own >= 0.5 * s1, "{id}: the probe did not learn task 1: {own} against the scripted {s1}");
        if id == BenchmarkId::Lf {
            assert!(other < 0.8 * s2, "{id}: a policy trained on task 1 solves task 2 zero-shot: {other} against the scripted {s2}");
        }
    }
}
