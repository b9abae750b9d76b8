//! Every task is solvable and not trivial: over 20 episodes, the scripted controller earns
//! near the best reachable return and at least 3× the random policy's.
//!
//! "Near the best reachable" is checked as: (a) the task's best terminal outcome in at least
//! 90 % of the episodes capped at the evaluation step limit (LF: the line is never lost; PO
//! light cube: it is pushed; PO heavy cube: it is never touched and the robot ends within 2
//! forward steps of it; RP: the runner is caught) and (b) a mean shaping reward (r of the
//! steps that are neither terminal nor stop actions, at most 1 each) of at least 0.8, or on
//! PO and RP the A that a bearing held within half a turn step gives,
//! 1 − tan(turn/2) / tan(aperture/2), if that is lower (it is not at the default 3.82° turn:
//! 0.93; without the turn-rate limit a turn of 34° gave 0.34). A return can be negative, so
//! "3× the random policy's" is checked as `scripted ≥ 3 · |random|` with `scripted > 0`.
//!
//! LF checks (b) and the 3× over episodes of 300 steps (the paper's training episodes run
//! 25000): within the 30 steps of an evaluation episode, at 2 cm and at most 3.82° a step,
//! a random walk seldom loses a 0.2 m line it starts on (measured: 8-12 of 20 episodes keep
//! it, returning 7.4-11.7), while any policy earns at most 30 and the scripted one, which
//! must first cross from the line's centre to its left edge (0.1 m, heading ±25° off at
//! spawn), 20.8-24.7; no policy can earn 3× random there. Over 300 steps random loses the
//! line in every episode and the scripted controller never does.

use arlpipe::bench::{make_env, rollout, BenchConfig, BenchmarkId, Env, Episode, Policy, RandomPolicy, ScriptedPolicy};
use arlpipe::rng::rng_from_seed;

const EPISODES: usize = 20;

struct Outcome {
    mean_return: f32,
    best_share: f32,
    shaping: f32,
}

fn evaluate(env: &mut dyn Env, policy: &mut dyn Policy, id: BenchmarkId, task: usize, seed: u64, max_steps: usize) -> Outcome {
    let mut rng = rng_from_seed(seed);
    let (mut total, mut best, mut shaping, mut n_shaping) = (0.0, 0, 0.0, 0);
    for _ in 0..EPISODES {
        let ep: Episode = rollout(env, policy, &mut rng, max_steps, |_, _, _| {}).unwrap();
        total += ep.total();
        let last = *ep.rewards.last().unwrap();
        let n = ep.rewards.len();
        for (a, r) in ep.actions[..n - 1].iter().zip(&ep.rewards[..n - 1]) {
            if *a != 0 || id == BenchmarkId::Lf {
                shaping += r;
                n_shaping += 1;
            }
        }
        let scene = env.scene().unwrap();
        let ok = match (id, task) {
            (BenchmarkId::Lf, _) => n == max_steps && last >= 0.0,
            (BenchmarkId::Po, t) if BenchConfig::default().is_heavy(t) => {
                let c = &scene.objects[0];
                let gap = (c.pose.x - scene.robot.x).hypot(c.pose.y - scene.robot.y) - scene.robot_radius - c.shape.footprint_radius();
                n == id.eval_max_steps() && last > -5.0 && gap <= 2.0 * scene.forward_step
            }
            _ => last > 5.0,
        };
        best += ok as usize;
    }
    Outcome { mean_return: total / EPISODES as f32, best_share: best as f32 / EPISODES as f32, shaping: shaping / n_shaping.max(1) as f32 }
}

/// LF's episode length for (b) and the 3× (see the module doc).
const LF_LONG: usize = 300;

fn scripted_solves_every_task(id: BenchmarkId) {
    let mut env = make_env(id, &BenchConfig::default()).unwrap();
    let cfg = BenchConfig::default().resolved(id);
    let min_shaping = match id {
        BenchmarkId::Lf => 0.8,
        _ => {
            let half_turn = 0.5 * env.scene().unwrap().turn_step;
            (1.0 - half_turn.tan() / (0.5 * cfg.fov_deg.unwrap().to_radians()).tan()).min(0.8)
        }
    };
    let cap = id.eval_max_steps();
    for task in 0..env.n_tasks() {
        env.set_task(task).unwrap();
        let name = format!("{id}{}", task + 1);
        let seeds = (100 + task as u64, 200 + task as u64);
        let s = evaluate(env.as_mut(), &mut ScriptedPolicy::new(id), id, task, seeds.0, cap);
        let mut random = RandomPolicy::new(env.n_actions());
        let r = evaluate(env.as_mut(), &mut random, id, task, seeds.1, cap);
        println!(
            "{name} ({cap} steps): scripted {:.2} (best outcome {:.0} %, shaping {:.2}), random {:.2} (best outcome {:.0} %)",
            s.mean_return,
            100.0 * s.best_share,
            s.shaping,
            r.mean_return,
            100.0 * r.best_share
        );
        assert!(s.best_share >= 0.9, "{name}: best outcome in {:.0} % of episodes", 100.0 * s.best_share);
        let (s, r) = if id == BenchmarkId::Lf {
            let s = evaluate(env.as_mut(), &mut ScriptedPolicy::new(id), id, task, seeds.0, LF_LONG);
            let r = evaluate(env.as_mut(), &mut random, id, task, seeds.1, LF_LONG);
            println!(
                "{name} ({LF_LONG} steps): scripted {:.2} (line kept {:.0} %, shaping {:.2}), random {:.2} (line kept {:.0} %)",
                s.mean_return,
                100.0 * s.best_share,
                s.shaping,
                r.mean_return,
                100.0 * r.best_share
            );
            assert!(s.best_share >= 0.9, "{name}: the line kept over {LF_LONG} steps in {:.0} % of episodes", 100.0 * s.best_share);
            (s, r)
        } else {
            (s, r)
        };
        assert!(s.shaping >= min_shaping, "{name}: mean shaping reward {:.2} < {min_shaping:.2}", s.shaping);
        assert!(s.mean_return > 0.0 && s.mean_return >= 3.0 * r.mean_return.abs(), "{name}: scripted {} vs random {}", s.mean_return, r.mean_return);
    }
}

#[test]
fn lf_scripted_controller_solves_every_task_and_beats_random_3x() {
    scripted_solves_every_task(BenchmarkId::Lf);
}

#[test]
fn po_scripted_controller_solves_every_task_and_beats_random_3x() {
    scripted_solves_every_task(BenchmarkId::Po);
}

#[test]
fn rp_scripted_controller_solves_every_task_and_beats_random_3x() {
    scripted_solves_every_task(BenchmarkId::Rp);
}
