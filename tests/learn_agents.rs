//! The learners on small problems made here: the GMM recovers the means of a separated
//! mixture, DQN/DDQN learn a chain MDP and ARL a contextual bandit to near-optimal greedy
//! return, and bad parameters and diverged training are errors.

use arlpipe::learn::{
    Agent, Annealer, ArlAgent, ArlConfig, DqnAgent, DqnConfig, DqnVariant, Gmm, GmmScratch, LearnError, MethodConfig, Transition, load_agent, make_agent,
};
use arlpipe::rng::{StageRng, rng_from_seed};
use rand::Rng;
use serde_json::{Map, Value, json};

fn params(v: Value) -> Map<String, Value> {
    v.as_object().cloned().unwrap_or_default()
}

fn one_hot(i: usize, n: usize) -> Vec<f32> {
    (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect()
}

#[test]
fn gmm_recovers_the_means_of_a_separated_mixture() {
    let mut rng = rng_from_seed(21);
    let centres = [[0.2f32, 0.2], [0.2, 0.8], [0.8, 0.2], [0.8, 0.8]];
    let mut g = Gmm::new(9, 2, 0.01, 20f32.sqrt(), &mut rng);
    let mut ann = Annealer {
        sigma: 1.5,
        lr: 0.05,
        sigma_floor: 0.01,
        lr_floor: 0.01,
        factor: 0.9,
        window: 20,
        delta: 0.3,
        carry_loop: false,
        keep_state: false,
        loop_sum: 0.0,
        loop_n: 0,
        level: vec![],
    };
    ann.start(1.5, 0.05);
    let (b, mut s) = (32, GmmScratch::default());
    let w = vec![1.0 / b as f32; b];
    let mut x = vec![0.0f32; b * 2];
    for _ in 0..20000 {
        for r in 0..b {
            let c = centres[rng.random_range(0..4)];
            x[2 * r] = c[0] + rng.random_range(-0.05..0.05);
            x[2 * r + 1] = c[1] + rng.random_range(-0.05..0.05);
        }
        let loss = g.sgd_step(&x, b, &w, ann.sigma, ann.lr, [0.0, 1.0, 0.1], &mut s);
        ann.record(loss);
        if ann.done() {
            break;
        }
    }
    assert!(ann.done(), "σ annealed to its floor");
    for c in centres {
        let best = g
            .centroids()
            .iter()
            .map(|m| ((m[0] - c[0]).powi(2) + (m[1] - c[1]).powi(2)).sqrt())
            .fold(f32::MAX, f32::min);
        assert!(best < 0.05, "no centroid within 0.05 of {c:?} (nearest {best}); centroids {:?}", g.centroids());
    }
}

/// Chain of 5 states (one-hot), actions left/right, +1 and terminal on reaching state 4,
/// episodes capped at 12 steps. Optimal greedy return: 1.
fn chain_step(s: usize, a: usize) -> (usize, f32, bool) {
    let n = if a == 1 { (s + 1).min(4) } else { s.saturating_sub(1) };
    (n, if n == 4 { 1.0 } else { 0.0 }, n == 4)
}

fn greedy_chain_return(agent: &mut dyn Agent) -> f32 {
    let mut s = 0;
    for _ in 0..12 {
        let (n, r, done) = chain_step(s, agent.greedy(&one_hot(s, 5)).unwrap());
        if done {
            return r;
        }
        s = n;
    }
    0.0
}

fn train_chain(agent: &mut dyn Agent, steps: usize, rng: &mut StageRng) -> Result<(), LearnError> {
    agent.set_task_length(steps);
    let (mut s, mut t) = (0, 0);
    for i in 0..steps {
        let eps = 1.0 - 0.8 * i as f32 / steps as f32;
        let obs = one_hot(s, 5);
        let a = agent.act(&obs, eps, rng).unwrap();
        let (n, r, done) = chain_step(s, a);
        let next = one_hot(n, 5);
        agent.observe(&Transition { obs: &obs, action: a, reward: r, next_obs: &next, terminal: done }, rng)?;
        t += 1;
        (s, t) = if done || t >= 12 { (0, 0) } else { (n, t) };
    }
    Ok(())
}

#[test]
fn dqn_and_ddqn_learn_a_chain_to_the_optimal_greedy_return() {
    for (kind, replay) in [("dqn", "er"), ("ddqn", "per"), ("ddqn", "er")] {
        let p = params(json!({"hidden": [32], "M": 500, "replay": replay}));
        let cfg = MethodConfig::from_parts(kind, &p).unwrap();
        let mut rng = rng_from_seed(22);
        let mut agent = make_agent(&cfg, 5, 2, &mut rng).unwrap();
        assert_eq!(greedy_chain_return(agent.as_mut()), 0.0, "{kind}+{replay}: the untrained agent fails");
        train_chain(agent.as_mut(), 1500, &mut rng).unwrap();
        assert_eq!(greedy_chain_return(agent.as_mut()), 1.0, "{kind}+{replay}");
    }
}

/// The online weights after training `kind` with `extra` parameters on the chain.
fn chain_weights(kind: &str, extra: Value) -> Vec<f32> {
    let mut p = params(json!({"hidden": [16], "M": 300, "target_sync": 7}));
    p.extend(params(extra));
    let cfg = MethodConfig::from_parts(kind, &p).unwrap();
    let mut rng = rng_from_seed(31);
    let mut agent = make_agent(&cfg, 5, 2, &mut rng).unwrap();
    train_chain(agent.as_mut(), 400, &mut rng).unwrap();
    let dir = tempfile::tempdir().unwrap();
    agent.save(dir.path()).unwrap();
    DqnAgent::load(dir.path()).unwrap().online().params.clone()
}

#[test]
fn the_bootstrap_rule_is_a_parameter_and_each_rule_computes_its_own_target() {
    let (double, target, online) = (
        chain_weights("ddqn", json!({})),
        chain_weights("ddqn", json!({"bootstrap": "target"})),
        chain_weights("ddqn", json!({"bootstrap": "online"})),
    );
    // `double` is DDQN's own rule, and `online` on a DDQN is exactly kind `dqn`
    assert_eq!(double, chain_weights("ddqn", json!({"bootstrap": "double"})));
    assert_eq!(online, chain_weights("dqn", json!({})));
    assert_ne!(double, target, "max of the target network differs from double DQN's target");
    assert_ne!(double, online);
    assert_ne!(target, online);
    // absent, it stays out of the parameters (stages from before it keep their keys)
    let p = MethodConfig::from_parts("ddqn", &Map::new()).unwrap().to_params();
    assert!(!p.contains_key("bootstrap"), "{p:?}");
    let bad = format!("{}", MethodConfig::from_parts("ddqn", &params(json!({"bootstrap": "triple"}))).unwrap_err());
    assert!(bad.contains("triple") && bad.contains("double"), "{bad}");
    // each rule learns the chain
    for rule in ["target", "online"] {
        let cfg = MethodConfig::from_parts("ddqn", &params(json!({"hidden": [32], "M": 500, "bootstrap": rule}))).unwrap();
        let mut rng = rng_from_seed(22);
        let mut agent = make_agent(&cfg, 5, 2, &mut rng).unwrap();
        train_chain(agent.as_mut(), 1500, &mut rng).unwrap();
        assert_eq!(greedy_chain_return(agent.as_mut()), 1.0, "bootstrap {rule}");
    }
}

/// Contextual bandit: 4 one-hot contexts, 3 actions, reward 1 when action = context mod 3,
/// every step terminal. Optimal greedy return: 1.
#[test]
fn arl_learns_a_contextual_bandit_to_near_optimal_greedy_return() {
    let p = params(json!({
        "K": 9, "C": 200, "batch": 16, "babble_steps": 300, "babble_max_steps": 1500, "sleep_max_steps": 300,
        "anneal_window": 20, "sigma_babble": 2.0
    }));
    let cfg = MethodConfig::from_parts("arl", &p).unwrap();
    assert_eq!(cfg.babble_steps(), Some(300));
    let mut rng = rng_from_seed(23);
    let mut agent = make_agent(&cfg, 4, 3, &mut rng).unwrap();
    let reward = |c: usize, a: usize| if a == c % 3 { 1.0 } else { 0.0 };
    let ctx: Vec<Vec<f32>> = (0..4).map(|c| one_hot(c, 4)).collect();
    let data: Vec<(usize, usize)> = (0..300).map(|_| (rng.random_range(0..4), rng.random_range(0..3))).collect();
    let babble: Vec<Transition<'_>> = data
        .iter()
        .map(|&(c, a)| Transition { obs: &ctx[c], action: a, reward: reward(c, a), next_obs: &ctx[c], terminal: true })
        .collect();
    let greedy_return = |agent: &mut Box<dyn Agent>| (0..4).map(|c| reward(c, agent.greedy(&ctx[c]).unwrap())).sum::<f32>() / 4.0;
    assert!(greedy_return(&mut agent) < 1.0, "the untrained agent is not already optimal");
    agent.babble(&arlpipe::learn::replay::Store::from_transitions(&babble), &mut rng).unwrap();
    agent.set_task_length(1000);
    for step in 0..1000 {
        let c = rng.random_range(0..4);
        let a = agent.act(&ctx[c], cfg.epsilon(0, step, 1000), &mut rng).unwrap();
        let t = Transition { obs: &ctx[c], action: a, reward: reward(c, a), next_obs: &ctx[c], terminal: true };
        agent.observe(&t, &mut rng).unwrap();
    }
    assert_eq!(greedy_return(&mut agent), 1.0, "greedy return over the 4 contexts");
    assert_eq!(agent.centroids().map(|c| c.len()), Some(9));
    let top = agent.top_td_observations().unwrap();
    assert!(!top.is_empty() && top.len() <= 64 && top[0].len() == 4);
}

/// Fig. 7 shows the highest-|TD| samples of the first wake phase of each task: an agent keeps
/// those of its first sleep since it was made, loaded or saved (a train stage loads, trains one
/// task and saves).
#[test]
fn arl_keeps_the_top_td_samples_of_its_first_sleep_since_made_loaded_or_saved() {
    let p = params(json!({
        "K": 9, "C": 100, "batch": 16, "babble_steps": 0, "sleep_max_steps": 200, "anneal_window": 20
    }));
    let cfg = MethodConfig::from_parts("arl", &p).unwrap();
    let mut rng = rng_from_seed(29);
    let mut agent = make_agent(&cfg, 4, 3, &mut rng).unwrap();
    // Every observation distinct, so two sleeps' top samples cannot coincide.
    let run = |agent: &mut Box<dyn Agent>, steps: usize, rng: &mut StageRng| {
        agent.set_task_length(100);
        for _ in 0..steps {
            let c = rng.random_range(0..4);
            let mut obs = one_hot(c, 4);
            obs.iter_mut().for_each(|v| *v = (*v * 0.8 + rng.random_range(0.0..0.2f32)).clamp(0.0, 1.0));
            let a = agent.act(&obs, 0.5, rng).unwrap();
            let t = Transition { obs: &obs, action: a, reward: if a == c % 3 { 1.0 } else { 0.0 }, next_obs: &obs, terminal: true };
            agent.observe(&t, rng).unwrap();
        }
    };
    assert_eq!(agent.top_td_observations().unwrap().len(), 0, "nothing before the first sleep");
    run(&mut agent, 100, &mut rng);
    let first = agent.top_td_observations().unwrap();
    assert_eq!(first.len(), 64, "the first sleep (after C = 100 steps) records its 64 highest-|TD| rows");
    run(&mut agent, 300, &mut rng);
    assert_eq!(agent.top_td_observations().unwrap(), first, "three more sleeps keep the first one's samples");
    let dir = tempfile::tempdir().unwrap();
    agent.save(dir.path()).unwrap();
    let mut loaded = load_agent(dir.path()).unwrap();
    assert_eq!(loaded.top_td_observations().unwrap(), first, "a checkpoint keeps them");
    let mut rng2 = rng.clone();
    run(&mut loaded, 100, &mut rng);
    let next = loaded.top_td_observations().unwrap();
    assert_eq!(next.len(), 64);
    assert_ne!(next, first, "the loaded agent's first sleep records its own");
    run(&mut agent, 100, &mut rng2);
    assert_eq!(agent.top_td_observations().unwrap(), next, "so does the saved one that went on: a reload changes nothing");
}

fn err_name(e: LearnError) -> String {
    match e {
        LearnError::InvalidParam { name, .. } => name.to_string(),
        other => format!("{other}"),
    }
}

#[test]
fn bad_parameters_are_errors_naming_the_parameter() {
    let bad = |kind: &str, v: Value| err_name(MethodConfig::from_parts(kind, &params(v)).unwrap_err());
    assert_eq!(bad("arl", json!({"K": 10})), "K");
    assert_eq!(bad("arl", json!({"chi": 0.0})), "chi");
    assert_eq!(bad("arl", json!({"chi": 1.5})), "chi");
    assert_eq!(bad("arl", json!({"batch": 0})), "batch");
    assert_eq!(bad("ddqn", json!({"batch": 0})), "batch");
    assert_eq!(bad("ddqn", json!({"gamma": 1.5})), "gamma");
    assert_eq!(bad("sft", json!({"replay": "er"})), "replay");
    let unknown = bad("ddqn", json!({"Mm": 5}));
    assert!(unknown.contains("unknown field `Mm`") && unknown.contains("`M`"), "{unknown}");
    let typed = bad("arl", json!({"C": "many"}));
    assert!(typed.contains("invalid type"), "{typed}");
    let kind = format!("{}", MethodConfig::from_parts("ppo", &Map::new()).unwrap_err());
    assert!(kind.contains("ppo") && kind.contains("ddqn"), "{kind}");
}

#[test]
fn to_params_fills_every_default_and_rebuilds_the_same_config() {
    for kind in ["dqn", "ddqn", "sft", "arl"] {
        let cfg = MethodConfig::from_parts(kind, &Map::new()).unwrap();
        assert_eq!(cfg.kind(), kind);
        let p = cfg.to_params();
        assert!(p.contains_key(if kind == "arl" { "K" } else { "M" }));
        assert_eq!(MethodConfig::from_parts(kind, &p).unwrap(), cfg);
        assert_eq!(cfg.informed_of_task_onsets(), kind != "arl");
        let code = kind.parse::<arlpipe::learn::MethodKind>().unwrap().component().sources;
        // Editing one learner re-runs only its own stages.
        assert_eq!(code.contains(&"src/learn/arl/mod.rs"), kind == "arl", "{kind}: {code:?}");
        assert_eq!(code.contains(&"src/learn/dqn.rs"), kind != "arl", "{kind}: {code:?}");
    }
    let sft = MethodConfig::from_parts("sft", &Map::new()).unwrap().to_params();
    assert_eq!(sft["lr"].as_f64().map(|v| v as f32), Some(1e-4), "SFT: lr / 10");
}

#[test]
fn arl_epsilon_depends_only_on_the_global_step_and_baselines_reset_per_task() {
    let arl = MethodConfig::from_parts("arl", &Map::new()).unwrap();
    assert_eq!(arl.epsilon(1, 0, 5000), arl.epsilon(0, 5000, 10000));
    assert_eq!(arl.epsilon(0, 0, 5000), 1.0);
    let ddqn = MethodConfig::from_parts("ddqn", &Map::new()).unwrap();
    assert_eq!(ddqn.epsilon(0, 0, 5000), 1.0);
    assert_eq!(ddqn.epsilon(1, 0, 5000), 0.5);
    assert!((ddqn.epsilon(1, 4999, 5000) - 0.2).abs() < 1e-6);
}

#[test]
fn nan_or_infinite_loss_is_a_diverged_error_naming_the_step() {
    let obs = [0.5f32; 3];
    let cases = [("ddqn", json!({"batch": 2, "warmup": 2, "hidden": [4]})), ("arl", json!({"batch": 2, "K": 4, "C": 10}))];
    for (kind, p) in cases {
        let cfg = MethodConfig::from_parts(kind, &params(p)).unwrap();
        let mut rng = rng_from_seed(24);
        let mut agent = make_agent(&cfg, 3, 2, &mut rng).unwrap();
        let mut result = Ok(Default::default());
        for _ in 0..4 {
            let t = Transition { obs: &obs, action: 0, reward: f32::NAN, next_obs: &obs, terminal: false };
            result = agent.observe(&t, &mut rng);
            if result.is_err() {
                break;
            }
        }
        match result {
            Err(LearnError::Diverged { step, value, .. }) => assert!(!value.is_finite() && step <= 4, "{kind}"),
            other => panic!("{kind}: expected Diverged, got {other:?}"),
        }
    }
    // An exploding learning rate: the loss overflows and training stops with an error.
    let p = params(json!({"lr": 1e30, "batch": 2, "warmup": 2, "hidden": [4], "loss": "mse"}));
    let cfg = MethodConfig::from_parts("dqn", &p).unwrap();
    let mut rng = rng_from_seed(25);
    let mut agent = make_agent(&cfg, 3, 2, &mut rng).unwrap();
    let diverged = (0..50).any(|i| {
        let r = if i % 2 == 0 { 1e3 } else { -1e3 };
        let t = Transition { obs: &obs, action: i % 2, reward: r, next_obs: &obs, terminal: false };
        matches!(agent.observe(&t, &mut rng), Err(LearnError::Diverged { .. }))
    });
    assert!(diverged);
}

/// The steps (1-based) after which `cfg`'s agent had slept, over `steps` observations with
/// tasks of `task_steps` (never told where one starts).
fn sleep_steps(cfg: ArlConfig, task_steps: usize, steps: usize) -> Vec<usize> {
    let mut rng = rng_from_seed(26);
    let mut agent = ArlAgent::new(&cfg, 3, 2, &mut rng).unwrap();
    agent.set_task_length(task_steps);
    let obs = [0.2f32, 0.4, 0.6];
    let mut at = Vec::new();
    for i in 0..steps {
        let t = Transition { obs: &obs, action: i % 2, reward: 0.5, next_obs: &obs, terminal: false };
        let before = agent.sleeps();
        agent.observe(&t, &mut rng).unwrap();
        if agent.sleeps() > before {
            at.push(i + 1);
        }
    }
    at
}

#[test]
fn arl_sleeps_once_per_task_after_c_steps_and_the_old_schedule_every_c() {
    let cfg = ArlConfig { k: 4, c: 20, batch: 4, sleep_max_steps: 5, ..Default::default() };
    // The paper's default block and the authors' cycles: wake C, sleep, wake to the task's end.
    assert_eq!(sleep_steps(cfg.clone(), 40, 120), vec![20, 60, 100]);
    assert_eq!(sleep_steps(ArlConfig { sleeps_per_task: Some(2), ..cfg.clone() }, 80, 160), vec![20, 60, 100, 140]);
    // A cycle shorter than C sleeps at its end.
    assert_eq!(sleep_steps(ArlConfig { sleeps_per_task: Some(4), ..cfg.clone() }, 40, 40), vec![10, 20, 30, 40]);
    // null: a sleep whenever the buffer holds C.
    assert_eq!(sleep_steps(ArlConfig { sleeps_per_task: None, ..cfg.clone() }, 40, 60), vec![20, 40, 60]);
    // Without the task length the clock cannot run: an error naming the parameter.
    let mut agent = ArlAgent::new(&cfg, 3, 2, &mut rng_from_seed(1)).unwrap();
    let obs = [0.2f32, 0.4, 0.6];
    let t = Transition { obs: &obs, action: 0, reward: 0.5, next_obs: &obs, terminal: false };
    let e = agent.observe(&t, &mut rng_from_seed(1)).unwrap_err().to_string();
    assert!(e.contains("sleeps_per_task"), "{e}");
}

/// Two tasks with disjoint contexts (one-hot over 8): babbling and task 1 see contexts 0-3,
/// task 2 switches to contexts 4-7 without telling ARL. Its wake/sleep cycles must give the
/// new inputs components of their own and learn their rewards.
#[test]
fn arl_learns_new_contexts_after_an_unannounced_task_switch() {
    let p = params(json!({
        "K": 16, "C": 200, "chi": 0.5, "batch": 16, "babble_steps": 300, "babble_max_steps": 1500,
        "sleep_max_steps": 600, "anneal_window": 20, "sigma_babble": 2.0
    }));
    let cfg = MethodConfig::from_parts("arl", &p).unwrap();
    let MethodConfig::Arl(arl_cfg) = &cfg else { unreachable!() };
    let mut rng = rng_from_seed(24);
    let mut agent = ArlAgent::new(arl_cfg, 8, 3, &mut rng).unwrap();
    let ctx: Vec<Vec<f32>> = (0..8).map(|c| one_hot(c, 8)).collect();
    let reward = |c: usize, a: usize| if a == c % 3 { 1.0 } else { 0.0 };
    let greedy_return = |agent: &mut ArlAgent, first: usize| {
        (first..first + 4).map(|c| reward(c, agent.greedy(&ctx[c]).unwrap())).sum::<f32>() / 4.0
    };
    let data: Vec<(usize, usize)> = (0..300).map(|_| (rng.random_range(0..4), rng.random_range(0..3))).collect();
    let babble: Vec<Transition<'_>> = data
        .iter()
        .map(|&(c, a)| Transition { obs: &ctx[c], action: a, reward: reward(c, a), next_obs: &ctx[c], terminal: true })
        .collect();
    agent.babble(&arlpipe::learn::replay::Store::from_transitions(&babble), &mut rng).unwrap();
    agent.set_task_length(1000);
    let (mut after, mut gated) = ([0.0; 2], [0u64; 2]);
    for (task, slot) in after.iter_mut().enumerate() {
        for step in 0..1000 {
            let c = 4 * task + rng.random_range(0..4);
            let a = agent.act(&ctx[c], cfg.epsilon(task, step, 1000), &mut rng).unwrap();
            let t = Transition { obs: &ctx[c], action: a, reward: reward(c, a), next_obs: &ctx[c], terminal: true };
            agent.observe(&t, &mut rng).unwrap();
            if task == 1 && step == 0 {
                assert!(greedy_return(&mut agent, 4) <= 0.5, "the new contexts are not solved before training on them");
            }
        }
        *slot = greedy_return(&mut agent, 4 * task);
        gated[task] = agent.replay_counts().gated;
    }
    // The novelty gate: the babbled contexts always have a component that explains them;
    // the new ones, before the sleep that learns them, none, so their replay is non-selective.
    assert_eq!(gated[0], 0, "task 1's queries all selective");
    assert!(gated[1] > 0, "task 2's unfamiliar queries gated: {:?}", agent.replay_counts());
    assert_eq!(after[0], 1.0, "task 1 learned");
    assert!(after[1] >= 0.75, "task 2 learned after the switch: {}", after[1]);
}

/// Number of env steps of `steps` after which the agent made a gradient step.
fn updates_of(kind: &str, p: Value, steps: usize) -> usize {
    let cfg = MethodConfig::from_parts(kind, &params(p)).unwrap();
    let mut rng = rng_from_seed(3);
    let mut agent = make_agent(&cfg, 4, 2, &mut rng).unwrap();
    (0..steps)
        .filter(|&i| {
            let (o, o2) = (one_hot(i % 4, 4), one_hot((i + 1) % 4, 4));
            let t = Transition { obs: &o, action: i % 2, reward: 1.0, next_obs: &o2, terminal: false };
            agent.observe(&t, &mut rng).unwrap().loss.is_some()
        })
        .count()
}

#[test]
fn sft_trains_on_each_transition_once_and_the_old_window_on_each_batch_times() {
    // default: one online update per env step on that step's transition
    assert_eq!(updates_of("sft", json!({}), 100), 100);
    // `batch: 4`: one update every 4 steps on those 4 transitions
    assert_eq!(updates_of("sft", json!({"batch": 4, "warmup": 4}), 100), 25);
    // `replay: window`: every step once the window is full, so each transition 4 times
    assert_eq!(updates_of("sft", json!({"replay": "window", "batch": 4, "warmup": 4}), 100), 97);
    let sft = MethodConfig::from_parts("sft", &Map::new()).unwrap().to_params();
    assert_eq!((sft["batch"].as_u64(), sft["loss"].as_str()), (Some(1), Some("mse")));
}

/// Runs `steps` observations of random transitions on `agent` and returns the FLOPs its
/// products did (`compute::flops_done` on this thread).
fn flops_of_observing(agent: &mut dyn Agent, obs_len: usize, n_actions: usize, steps: usize, rng: &mut StageRng) -> u64 {
    let pool: Vec<Vec<f32>> = (0..8).map(|_| (0..obs_len).map(|_| rng.random_range(0.0..1.0)).collect()).collect();
    let before = arlpipe::compute::flops_done();
    for i in 0..steps {
        let t = Transition { obs: &pool[i % 8], action: i % n_actions, reward: 0.1, next_obs: &pool[(i + 3) % 8], terminal: false };
        agent.observe(&t, rng).unwrap();
    }
    arlpipe::compute::flops_done() - before
}

/// The stage's work figure is the learners' own count of their products: a DDQN step is
/// the online forward pass of 2B rows, the target's of B, and the backward pass (each
/// layer's weight gradient, and the delta of every layer but the first).
#[test]
fn the_flop_counter_counts_every_product_of_a_ddqn_step() {
    let mut rng = rng_from_seed(31);
    let (obs_len, n_actions, b) = (12, 3, 4);
    let mut agent = make_agent(&MethodConfig::from_parts("ddqn", &params(json!({"hidden": [8, 6], "batch": b, "warmup": 1, "M": 100}))).unwrap(), obs_len, n_actions, &mut rng).unwrap();
    let sizes = [obs_len, 8, 6, n_actions];
    let fwd = |rows: usize| sizes.windows(2).map(|w| 2 * rows * w[0] * w[1]).sum::<usize>();
    let backward = fwd(b) + sizes.windows(2).skip(1).map(|w| 2 * b * w[0] * w[1]).sum::<usize>();
    let per_step = (fwd(2 * b) + fwd(b) + backward) as u64;
    assert_eq!(flops_of_observing(agent.as_mut(), obs_len, n_actions, 50, &mut rng), 50 * per_step);
    // the learn bench's figure is the same count
    let cfg = DqnConfig { hidden: vec![8, 6], batch: b, warmup: 1, m: 100, ..DqnConfig::default() };
    assert_eq!(DqnAgent::new(DqnVariant::Ddqn, &cfg, obs_len, n_actions, &mut rng).unwrap().step_flops(), per_step);
}

/// An ARL wake step: per observation S's one-row scores of o_t and o_{t+1} (TD error) and L's
/// of o_t (its selective-replay component); per update L's scores and Q of the G generated
/// rows, S's scores of the G generated rows and of the buffered rows drawn for the first time
/// in the phase, its Q of the 2B + G rows, and the solver's loss and gradient on B + G.
#[test]
fn the_flop_counter_counts_every_product_of_an_arl_wake_step() {
    let mut rng = rng_from_seed(32);
    let (d, na, k, b, g) = (12, 3, 9, 4, 8);
    let cfg = json!({"K": k, "batch": b, "gen_ratio": 2.0, "C": 100000, "babble_steps": 0, "sleeps_per_task": null});
    let mut agent = make_agent(&MethodConfig::from_parts("arl", &params(cfg)).unwrap(), d, na, &mut rng).unwrap();
    // the first B − 1 observations only fill the buffer
    flops_of_observing(agent.as_mut(), d, na, b - 1, &mut rng);
    let scores = |rows: usize| 2 * rows * 2 * d * k;
    let readout = |rows: usize| 2 * rows * k * na;
    // the pool's o_t and o_{t+1} are never one of the two observations S scored last, so
    // each step scores both, and L its o_t, one row at a time
    let per_observation = 3 * 4 * d * k + 2 * readout(1);
    // S scores the generated rows, and a buffered row's o_t and o_{t+1} at its first draw
    let per_update = scores(g) + readout(g) + scores(g) + readout(2 * b + g) + readout(b + g) + 2 * k * (b + g) * na;
    let done = flops_of_observing(agent.as_mut(), d, na, 20, &mut rng) as usize;
    let first_draws = done - 20 * (per_observation + per_update);
    assert_eq!(first_draws % scores(2), 0, "beyond the steady state, only whole first draws: {first_draws}");
    let (buffered, drawn) = (b - 1 + 20, first_draws / scores(2));
    assert!((b..=buffered).contains(&drawn), "{drawn} rows drawn for the first time, of {buffered} buffered");
    // the learn bench's figure is the same count
    let cfg = ArlConfig { k, batch: b, gen_ratio: 2.0, c: 100000, babble_steps: 0, sleeps_per_task: None, ..ArlConfig::default() };
    assert_eq!(ArlAgent::new(&cfg, d, na, &mut rng).unwrap().wake_step_flops(), (per_observation + per_update) as u64);
}
