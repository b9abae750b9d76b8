//! save → load → continue gives the same bytes as an uninterrupted run, for every agent kind
//! (weights, optimiser state, buffers, PER priorities, the ARL annealer and wake buffer).

use arlpipe::learn::{Agent, MethodConfig, Transition, load_agent, make_agent};
use arlpipe::rng::{StageRng, rng_from_seed};
use rand::Rng;
use serde_json::{Value, json};
use std::path::Path;

const OBS: usize = 6;

/// A toy environment: observations are random multiples of 1/255, rewards depend on the
/// action and the first value.
fn run(agent: &mut dyn Agent, steps: usize, env: &mut StageRng, rng: &mut StageRng, trace: &mut Vec<u32>) {
    // As a train stage does: ARL's sleep clock cuts tasks of 60 steps into its cycles.
    agent.set_task_length(60);
    let mut obs: Vec<f32> = (0..OBS).map(|_| env.random_range(0..=255u8) as f32 / 255.0).collect();
    for i in 0..steps {
        let a = agent.act(&obs, 0.3, rng).unwrap();
        let next: Vec<f32> = (0..OBS).map(|_| env.random_range(0..=255u8) as f32 / 255.0).collect();
        let r = if a == 0 { obs[0] } else { 0.5 - obs[0] };
        let t = Transition { obs: &obs, action: a, reward: r, next_obs: &next, terminal: i % 7 == 6 };
        let stats = agent.observe(&t, rng).unwrap();
        trace.push(a as u32);
        trace.push(stats.loss.map_or(0, f32::to_bits));
        trace.push(stats.td_abs.map_or(0, f32::to_bits));
        obs = next;
    }
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            (p.file_name().unwrap().to_string_lossy().to_string(), std::fs::read(&p).unwrap())
        })
        .collect();
    v.sort();
    v
}

fn check_kind(kind: &str, p: Value, before: usize, after: usize) {
    let cfg = MethodConfig::from_parts(kind, p.as_object().unwrap()).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let (mid, end_a, end_b) = (tmp.path().join("mid"), tmp.path().join("a"), tmp.path().join("b"));
    let (mut env, mut rng) = (rng_from_seed(31), rng_from_seed(32));
    let mut agent = make_agent(&cfg, OBS, 3, &mut rng).unwrap();
    if let Some(n) = cfg.babble_steps() {
        let data: Vec<(Vec<f32>, usize)> = (0..n)
            .map(|_| ((0..OBS).map(|_| env.random_range(0..=255u8) as f32 / 255.0).collect(), env.random_range(0..3)))
            .collect();
        let ts: Vec<Transition<'_>> =
            data.iter().map(|(o, a)| Transition { obs: o, action: *a, reward: o[0], next_obs: o, terminal: false }).collect();
        agent.babble(&arlpipe::learn::replay::Store::from_transitions(&ts), &mut rng).unwrap();
    }
    let mut trace = Vec::new();
    run(agent.as_mut(), before, &mut env, &mut rng, &mut trace);
    agent.save(&mid).unwrap();
    let (mut env2, mut rng2) = (env.clone(), rng.clone());
    let mut tail_a = Vec::new();
    run(agent.as_mut(), after, &mut env, &mut rng, &mut tail_a);
    agent.save(&end_a).unwrap();

    let mut loaded = load_agent(&mid).unwrap();
    assert_eq!(loaded.memory_bytes(), agent.memory_bytes(), "{kind}");
    let mut tail_b = Vec::new();
    run(loaded.as_mut(), after, &mut env2, &mut rng2, &mut tail_b);
    loaded.save(&end_b).unwrap();
    assert_eq!(tail_a, tail_b, "{kind}: actions, losses and TD errors after the reload");
    assert!(tail_a.chunks(3).any(|c| c[1] != 0), "{kind}: the continuation trained");
    assert_eq!(files(&end_a), files(&end_b), "{kind}: checkpoint bytes after continuing");
}

#[test]
fn dqn_with_per_continues_bit_exactly_after_reload() {
    check_kind("dqn", json!({"hidden": [8, 8], "replay": "per", "M": 30, "batch": 4, "warmup": 4}), 40, 40);
}

#[test]
fn ddqn_with_reservoir_er_continues_bit_exactly_after_reload() {
    let p = json!({"hidden": [8], "replay": "er", "insertion": "reservoir", "M": 25, "batch": 4, "warmup": 4, "target_sync": 7});
    check_kind("ddqn", p, 40, 40);
}

#[test]
fn sft_continues_bit_exactly_after_reload() {
    check_kind("sft", json!({"hidden": [8], "batch": 4, "warmup": 4}), 20, 20);
}

#[test]
fn arl_continues_bit_exactly_after_reload_mid_wake_and_across_a_sleep() {
    let p = json!({"K": 4, "C": 30, "batch": 4, "babble_steps": 40, "babble_max_steps": 60, "sleep_max_steps": 50,
                   "anneal_window": 5, "sigma_babble": 1.5});
    // One sleep per task of 60 (after 30 steps): saved at step 70, when the ring of 30 has
    // wrapped (40 rows written since the first sleep); the continuation crosses the second
    // sleep (step 90).
    check_kind("arl", p.clone(), 70, 40);
    // The earlier schedule (a sleep whenever C are buffered): saved 15 steps into the second
    // wake phase; the continuation crosses the second sleep.
    let mut legacy = p;
    legacy["sleeps_per_task"] = Value::Null;
    check_kind("arl", legacy, 45, 40);
}

#[test]
fn missing_or_corrupt_checkpoints_are_errors_naming_the_file() {
    use arlpipe::learn::LearnError;
    let tmp = tempfile::tempdir().unwrap();
    let msg = |dir: &Path| match load_agent(dir) {
        Err(e @ LearnError::Checkpoint { .. }) => e.to_string(),
        Err(other) => panic!("expected a checkpoint error, got {other}"),
        Ok(_) => panic!("a broken checkpoint loaded"),
    };
    assert!(msg(tmp.path()).contains("agent.json"));
    let cfg = MethodConfig::from_parts("ddqn", json!({"hidden": [4], "M": 10}).as_object().unwrap()).unwrap();
    let agent = make_agent(&cfg, OBS, 2, &mut rng_from_seed(1)).unwrap();
    agent.save(tmp.path()).unwrap();
    std::fs::write(tmp.path().join("weights.safetensors"), b"not a safetensors file").unwrap();
    assert!(msg(tmp.path()).contains("weights.safetensors"));
    agent.save(tmp.path()).unwrap();
    std::fs::write(tmp.path().join("buffer.safetensors.zst"), b"\x28\xb5\x2f\xfdgarbage").unwrap();
    assert!(msg(tmp.path()).contains("buffer.safetensors.zst"));
    std::fs::write(tmp.path().join("agent.json"), br#"{"kind": "ppo"}"#).unwrap();
    assert!(msg(tmp.path()).contains("ppo"));
}

/// Every weights file says how its tensors are laid out (safetensors metadata
/// `arlpipe.layout`): a DDQN's flat vectors as layers whose W and b tile the vector exactly,
/// ARL's K, D and actions matching its tensors' shapes.
#[test]
fn weights_files_carry_their_layer_shapes_as_metadata() {
    use arlpipe::learn::checkpoint::Loaded;
    let tmp = tempfile::tempdir().unwrap();
    let mut rng = rng_from_seed(5);

    let cfg = MethodConfig::from_parts("ddqn", json!({"hidden": [8, 5], "M": 20, "batch": 4, "warmup": 4}).as_object().unwrap()).unwrap();
    let agent = make_agent(&cfg, OBS, 3, &mut rng).unwrap();
    let dir = tmp.path().join("ddqn");
    agent.save(&dir).unwrap();
    let w = Loaded::read(&dir.join("weights.safetensors"), false).unwrap();
    let layout = w.layout().unwrap().expect("a DDQN weights file without its layout");
    assert_eq!(layout["sizes"], json!([OBS, 8, 5, 3]));
    let mut next = 0;
    for layer in layout["layers"].as_array().unwrap() {
        for part in ["W", "b"] {
            assert_eq!(layer[part]["offset"].as_u64().unwrap() as usize, next, "{part} starts where the previous part ended");
            next += layer[part]["shape"].as_array().unwrap().iter().map(|d| d.as_u64().unwrap() as usize).product::<usize>();
        }
    }
    for name in ["online", "target", "adam_m", "adam_v"] {
        assert_eq!(w.f32(name).unwrap().len(), next, "{name}: the layers tile the flat vector");
        assert!(layout["tensors"][name].is_string(), "{name} is described");
    }

    let cfg = MethodConfig::from_parts("arl", json!({"K": 4, "C": 30, "batch": 4}).as_object().unwrap()).unwrap();
    let agent = make_agent(&cfg, OBS, 3, &mut rng).unwrap();
    let dir = tmp.path().join("arl");
    agent.save(&dir).unwrap();
    let w = Loaded::read(&dir.join("weights.safetensors"), false).unwrap();
    let layout = w.layout().unwrap().expect("an ARL weights file without its layout");
    assert_eq!((layout["K"].as_u64(), layout["D"].as_u64(), layout["actions"].as_u64()), (Some(4), Some(OBS as u64), Some(3)));
    assert_eq!(w.f32("S.mu").unwrap().len(), 4 * OBS);
    assert_eq!(w.f32("L.W").unwrap().len(), 4 * 3);
}
