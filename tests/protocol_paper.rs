//! The paper's stage runner end to end through the binary: a tiny pushing-objects pipeline
//! with a DDQN+ER baseline and a small ARL, run twice on separate caches.

mod common;

use common::*;

const TINY: &str = "\
name: tiny
benchmarks: [po]
seeds: [3]
defaults: {tasks: 2, task_steps: 120, eval_episodes: 3}
methods:
  ddqn-er:
    kind: ddqn
    params: {replay: er, M: 200}
  arl:
    kind: arl
    params: {K: 16, C: 60, babble_steps: 100, babble_max_steps: 200, sleep_max_steps: 40}
reports:
  - {kind: pnm_table, group_by: [benchmark, method]}
  - {kind: summary_table, metrics: [P, F]}
  - {kind: centroids}
  - {kind: task_costs}
";

#[test]
fn tiny_paper_pipeline_evaluates_every_cell_and_is_byte_identical_across_caches() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "tiny.yaml", TINY);
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let reports = dir.path().join("reports");
    for cache in [&a, &b] {
        let run = arlpipe(cache, &["run", &file, "--reports", reports.to_str().unwrap()], &[]);
        assert_eq!(run.code, 0, "stdout: {}\nstderr: {}", run.stdout, run.stderr);
        assert!(run.stdout.contains("report.pdf"), "{}", run.stdout);
    }
    // A second run finds every stage cached and valid: the manifests (with the benchmark's
    // float parameters) read back and re-hash to their keys.
    let rerun = arlpipe(&a, &["run", &file, "--reports", reports.to_str().unwrap()], &[]);
    assert_eq!(rerun.code, 0, "{}", rerun.stderr);
    assert!(rerun.stdout.contains(" cached, 0 to run"), "{}", rerun.stdout);
    assert!(!rerun.stderr.contains("corrupt"), "{}", rerun.stderr);
    let (oa, ob) = (outputs(&a), outputs(&b));
    assert_eq!(oa.keys().collect::<Vec<_>>(), ob.keys().collect::<Vec<_>>());
    for (id, files) in &oa {
        assert_eq!(files, &ob[id], "stage {id} differs between two caches");
    }
    // Every cell P[m][n], m ≤ n ≤ 2, of both methods has a returns.json with a finite mean.
    for method in ["ddqn-er", "arl"] {
        for n in 1..=2 {
            for m in 1..=n {
                let id = format!("po/seed3/{method}/train{n}/eval{m}");
                let files = oa.get(&id).unwrap_or_else(|| panic!("no stage {id}; have {:?}", oa.keys()));
                let (_, bytes) = files.iter().find(|(f, _)| f == "returns.json").expect("returns.json");
                let r: serde_json::Value = serde_json::from_slice(bytes).unwrap();
                assert_eq!(r["task"], m);
                assert_eq!(r["episodes"].as_array().unwrap().len(), 3);
                assert!(r["mean_return"].as_f64().unwrap().is_finite());
            }
        }
        let train = &oa[&format!("po/seed3/{method}/train2")];
        for f in ["train_log.parquet", "episodes.parquet", "summary.json", "agent/agent.json"] {
            assert!(train.iter().any(|(p, _)| p == f), "{method} train2 lacks {f}");
        }
    }
    // The report of a small real run has every cell and its figures.
    let table = std::fs::read_to_string(reports.join("tiny/pnm-method.md")).unwrap();
    assert!(!table.contains("missing"), "{table}");
    assert!(table.contains("| - |"), "cells with m > n print `-`: {table}");
    for f in ["report.pdf", "summary.md", "pnm-method.tex", "centroids-po-arl-seed3.png"] {
        assert!(reports.join("tiny").join(f).is_file(), "no {f}");
    }
    // `arlpipe report` renders from the cache alone, running nothing; a cache that lacks
    // every stage says so and leaves the last report as it was.
    let again = dir.path().join("again");
    let r = arlpipe(&a, &["report", &file, "--reports", again.to_str().unwrap()], &[]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(std::fs::read_to_string(again.join("tiny/pnm-method.md")).unwrap(), table);
    let empty = dir.path().join("empty-cache");
    let r = arlpipe(&empty, &["report", &file, "--reports", again.to_str().unwrap()], &[]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("is computed yet") && r.stderr.contains("run it first"), "{}", r.stderr);
    assert!(!empty.exists(), "report created a cache");
    assert_eq!(std::fs::read_to_string(again.join("tiny/pnm-method.md")).unwrap(), table, "the last report was overwritten");
    // Each train stage's time and memory, one CSV row per stage.
    let costs = std::fs::read_to_string(reports.join("tiny/task-costs.csv")).unwrap();
    assert_eq!(costs.lines().count(), 1 + 2 * 2, "{costs}");
    assert!(reports.join("tiny/task-costs-po.png").is_file());
    // A computed stage records the learners' FLOPs; `show` prints its rate and, the run
    // having measured this host's yardstick, the share of it.
    assert!(a.join("calibration").read_dir().unwrap().count() == 1, "the run measured the yardstick once");
    let show = arlpipe(&a, &["show", "po/seed3/arl/train2"], &[]);
    assert_eq!(show.code, 0, "{}", show.stderr);
    assert!(show.stdout.contains("GFLOP of products") && show.stdout.contains("yardstick"), "{}", show.stdout);
    // ARL's figures' data: centroids after babbling and after each task, top-|TD| samples.
    assert!(oa["po/seed3/arl/init"].iter().any(|(p, _)| p == "centroids.safetensors"));
    assert!(oa["po/seed3/arl/train2"].iter().any(|(p, _)| p == "top_td.safetensors"));
}

/// `eval_every` adds a curve stage per train stage that replays the training with the train
/// stage's random stream: the replayed agent is the train stage's to the byte (for DDQN and
/// for ARL), its evaluations come every K steps and at the task's end, the last point on the
/// task just trained is an evaluation of exactly that agent, and no other stage is re-keyed.
#[test]
fn curve_stages_replay_their_train_stage_byte_for_byte_and_re_key_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let curved = TINY.replace("eval_episodes: 3}", "eval_episodes: 3, eval_every: 50}").replace("  - {kind: centroids}\n", "  - {kind: task_curves}\n");
    let (plain_file, curved_file) = (write(dir.path(), "tiny.yaml", TINY), write(dir.path(), "curved.yaml", &curved));
    let cache = dir.path().join("cache");
    let reports = dir.path().join("reports");
    let plain_plan = plan_json(&cache, &plain_file, &[]);
    let run = arlpipe(&cache, &["run", &curved_file, "--reports", reports.to_str().unwrap()], &[]);
    assert_eq!(run.code, 0, "stdout: {}\nstderr: {}", run.stdout, run.stderr);
    assert!(reports.join("tiny").join("task-curves-po.png").is_file(), "the task curves are drawn");
    assert!(reports.join("tiny").join("task-curves.csv").is_file());
    // the plain pipeline's stages are all cached by the curved one's run: nothing re-keyed
    let rerun = arlpipe(&cache, &["run", &plain_file, "--reports", reports.to_str().unwrap()], &[]);
    assert!(rerun.stdout.contains(&format!("{} cached, 0 to run", plain_plan.len())), "{}", rerun.stdout);
    let out = outputs(&cache);
    for method in ["ddqn-er", "arl"] {
        for n in 1..=2 {
            let curve = &out[&format!("po/seed3/{method}/train{n}/curve50")];
            let train = &out[&format!("po/seed3/{method}/train{n}")];
            let mut agent: Vec<(String, Vec<u8>)> =
                train.iter().filter(|(f, _)| f.starts_with("agent/")).map(|(f, b)| (f.trim_start_matches("agent/").to_string(), b.clone())).collect();
            agent.sort();
            let scratch = dir.path().join(format!("agent-{method}-{n}"));
            std::fs::create_dir_all(&scratch).unwrap();
            for (f, b) in &agent {
                std::fs::write(scratch.join(f), b).unwrap();
            }
            let digest = arlpipe::protocol::agent_digest(&scratch).unwrap();
            let (_, replayed) = curve.iter().find(|(f, _)| f == "agent.blake3").expect("agent.blake3");
            assert_eq!(String::from_utf8_lossy(replayed).trim(), digest, "{method} task {n}: the replay computed the train stage's agent");
            let (_, json) = curve.iter().find(|(f, _)| f == "curve.json").unwrap();
            let points: arlpipe::protocol::CurvePoints = serde_json::from_slice(json).unwrap();
            let steps: Vec<usize> = points.points.iter().filter(|p| p.task == n).map(|p| p.step).collect();
            assert_eq!(steps, vec![50, 100, 120], "{method} task {n}: every 50 steps and at the task's end");
            assert!(points.points.iter().all(|p| p.task <= n && p.mean_return.is_finite() && p.episodes == 3));
        }
    }
}

/// A report asking for INT adds a reference stage per chain and task 2..=N (the task trained
/// alone from the chain's init, then evaluated), re-keys nothing, and gives a finite INT.
#[test]
fn int_adds_reference_runs_of_each_later_task_and_re_keys_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let with_int = TINY.replace("metrics: [P, F]}", "metrics: [P, F, INT]}");
    let (plain_file, int_file) = (write(dir.path(), "tiny.yaml", TINY), write(dir.path(), "int.yaml", &with_int));
    let cache = dir.path().join("cache");
    let reports = dir.path().join("reports");
    let plain_plan = plan_json(&cache, &plain_file, &[]);
    let int_plan = plan_json(&cache, &int_file, &[]);
    // one reference per chain (two methods) for task 2 of 2
    assert_eq!(int_plan.len(), plain_plan.len() + 2);
    let run = arlpipe(&cache, &["run", &int_file, "--reports", reports.to_str().unwrap()], &[]);
    assert_eq!(run.code, 0, "stdout: {}\nstderr: {}", run.stdout, run.stderr);
    let rerun = arlpipe(&cache, &["plan", &plain_file], &[]);
    assert!(rerun.stdout.contains(&format!("{} cached", plain_plan.len())), "{}", rerun.stdout);
    let out = outputs(&cache);
    for method in ["ddqn-er", "arl"] {
        let r = &out[&format!("po/seed3/{method}/reference2")];
        let (_, json) = r.iter().find(|(f, _)| f == "returns.json").expect("returns.json");
        let v: serde_json::Value = serde_json::from_slice(json).unwrap();
        assert_eq!((v["task"].as_u64(), v["episodes"].as_array().map(Vec::len)), (Some(2), Some(3)));
    }
    let csv = std::fs::read_to_string(reports.join("tiny").join("summary.csv")).unwrap();
    let int_rows: Vec<&str> = csv.lines().filter(|l| l.contains(",INT,")).collect();
    assert_eq!(int_rows.len(), 2, "{csv}");
    assert!(int_rows.iter().all(|l| l.split(',').nth(3).is_some_and(|v| v.parse::<f64>().is_ok_and(f64::is_finite))), "{csv}");
}

/// A report asking for FT and AUC adds reference runs that evaluate during their training,
/// score stages and curve stages, re-keys no stage of the plain pipeline, trains and ends
/// each reference exactly as INT's reference (its episodes and final returns to the byte:
/// the evaluations draw nothing from the training), and gives finite FT and AUC.
#[test]
fn ft_and_auc_add_reference_curves_that_train_as_int_references_do_and_re_key_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let base = TINY.replace("seeds: [3]", "seeds: [3, 4]").replace("  - {kind: centroids}\n", "");
    let ft = base.replace("eval_episodes: 3}", "eval_episodes: 3, eval_every: 50}").replace("metrics: [P, F]}", "metrics: [P, F, FT, AUC]}");
    let int = base.replace("metrics: [P, F]}", "metrics: [P, F, INT]}");
    let (plain_file, ft_file, int_file) =
        (write(dir.path(), "tiny.yaml", &base), write(dir.path(), "ft.yaml", &ft), write(dir.path(), "int.yaml", &int));
    let cache = dir.path().join("cache");
    let reports = dir.path().join("reports");
    let keys = |file: &str| -> std::collections::BTreeMap<String, String> {
        plan_json(&cache, file, &[]).iter().map(|s| (s["run_id"].as_str().unwrap().to_string(), s["key"].as_str().unwrap().to_string())).collect()
    };
    let (plain_plan, ft_plan) = (keys(&plain_file), keys(&ft_file));
    // per seed and chain: a reference of task 2 and two curves; per seed: 2 tasks × 2 policies of scores
    assert_eq!(ft_plan.len(), plain_plan.len() + 2 * 2 * 3 + 2 * 4, "{:?}", ft_plan.keys());
    for (id, key) in &plain_plan {
        assert_eq!(ft_plan.get(id), Some(key), "{id} re-keyed");
    }
    for file in [&int_file, &ft_file] {
        let run = arlpipe(&cache, &["run", file, "--reports", reports.to_str().unwrap()], &[]);
        assert_eq!(run.code, 0, "stdout: {}\nstderr: {}", run.stdout, run.stderr);
    }
    let out = outputs(&cache);
    for seed in [3, 4] {
        for method in ["ddqn-er", "arl"] {
            let refs: Vec<&String> = out.keys().filter(|id| id.starts_with(&format!("po/seed{seed}/{method}/reference2"))).collect();
            assert_eq!(refs.len(), 2, "an FT reference and an INT one: {refs:?}");
            let with_curve: Vec<&&String> = refs.iter().filter(|id| out[**id].iter().any(|(f, _)| f == "curve.json")).collect();
            assert_eq!(with_curve.len(), 1, "{refs:?}");
            let file = |id: &str, name: &str| out[id].iter().find(|(f, _)| f == name).map(|(_, b)| b.clone()).expect(name);
            for name in ["episodes.parquet", "returns.json"] {
                assert!(file(refs[0], name) == file(refs[1], name), "{method} seed {seed}: evaluating during the reference's training changed its {name}");
            }
            let (_, json) = out[*with_curve[0]].iter().find(|(f, _)| f == "curve.json").unwrap();
            let points: arlpipe::protocol::CurvePoints = serde_json::from_slice(json).unwrap();
            assert_eq!(points.points.iter().map(|p| (p.step, p.task)).collect::<Vec<_>>(), vec![(50, 2), (100, 2), (120, 2)]);
        }
    }
    let csv = std::fs::read_to_string(reports.join("tiny").join("summary.csv")).unwrap();
    for metric in ["FT", "AUC"] {
        let rows: Vec<&str> = csv.lines().filter(|l| l.contains(&format!(",{metric},"))).collect();
        assert_eq!(rows.len(), 2, "{metric}: one row per method: {csv}");
        assert!(rows.iter().all(|l| l.split(',').nth(3).is_some_and(|v| v.parse::<f64>().is_ok_and(f64::is_finite))), "{csv}");
    }
    let auc: Vec<f64> = csv.lines().filter(|l| l.contains(",AUC,")).map(|l| l.split(',').nth(3).unwrap().parse().unwrap()).collect();
    assert!(auc.iter().all(|a| (0.0..=1.0).contains(a)), "an area of clipped scores lies in [0, 1]: {auc:?}");
}
