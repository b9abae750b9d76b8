//! One learner step on one thread against the same step with a second core lent
//! (`compute`): where the split passes' speed-up goes, without a simulator or an
//! executor around them. Wall time per step, best of 5 rounds of about 0.5 s each, for a
//! double-DQN step (batch 32, 3×256, PO and LF observation sizes), an ARL wake step and an
//! ARL sleep generator step (K = 324). `cargo bench --bench step_threads` on an otherwise
//! idle machine with at least 2 cores.

mod common;

use arlpipe::compute::{Cores, StageThreads};
use arlpipe::learn::{Agent, ArlAgent, ArlConfig, DqnAgent, DqnConfig, DqnVariant, Gmm, GmmScratch};
use arlpipe::rng::rng_from_seed;
use common::{observations, transition, warm_up};
use std::hint::black_box;
use std::time::Instant;


/// Best wall seconds per call of `step` over 5 rounds of at least 0.5 s.
fn best_wall(mut step: impl FnMut()) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let (clock, mut done) = (Instant::now(), 0u32);
        while done < 5 || clock.elapsed().as_secs_f64() < 0.5 {
            step();
            done += 1;
        }
        best = best.min(clock.elapsed().as_secs_f64() / done as f64);
    }
    best
}

/// `step` alone, then inside a stage that holds 2 cores (its share 2); skipped unless its
/// name contains the command line's filter (`cargo bench --bench step_threads -- ddqn`).
fn compare(name: &str, mut step: impl FnMut()) {
    let filter = std::env::args().skip(1).find(|a| !a.starts_with('-')).unwrap_or_default();
    if !name.contains(&filter) {
        return;
    }
    let one = best_wall(&mut step);
    let cores = Cores::new(2);
    let stage = StageThreads::start(&cores, 2);
    let two = stage.run(|| best_wall(&mut step));
    eprintln!("{name}: {:.3} ms on one thread, {:.3} ms with a core lent: {:.2}×", one * 1e3, two * 1e3, one / two);
}

fn main() {
    for (name, obs_len, n_actions) in [("po", 1200, 4), ("lf", 3600, 5)] {
        let mut rng = rng_from_seed(1);
        let cfg = DqnConfig { m: 1000, ..DqnConfig::default() };
        let mut agent = DqnAgent::new(DqnVariant::Ddqn, &cfg, obs_len, n_actions, &mut rng).unwrap();
        let pool = observations(obs_len, &mut rng);
        warm_up(&mut agent, &pool, n_actions, 1000, &mut rng);
        let mut i = 0;
        compare(&format!("ddqn_step/{name}"), || {
            i += 1;
            let t = transition(&pool, i, 3, n_actions);
            black_box(agent.observe(&t, &mut rng).unwrap());
        });
        let cfg = ArlConfig { c: 1_000_000, sleeps_per_task: None, ..ArlConfig::default() };
        let mut arl = ArlAgent::new(&cfg, obs_len, n_actions, &mut rng).unwrap();
        warm_up(&mut arl, &pool, n_actions, 200, &mut rng);
        compare(&format!("arl_wake_step/{name}"), || {
            i += 1;
            let t = transition(&pool, i, 5, n_actions);
            black_box(arl.observe(&t, &mut rng).unwrap());
        });
        let mut g = Gmm::new(324, obs_len, 0.01, 20f32.sqrt(), &mut rng);
        let rows = 192;
        let x: Vec<f32> = (0..rows).flat_map(|r| pool[r % 64].clone()).collect();
        let w = vec![1.0 / rows as f32; rows];
        let mut s = GmmScratch::default();
        compare(&format!("arl_sleep_step/{name}"), || {
            black_box(g.sgd_step(&x, rows, &w, 1.0, 0.011, [0.0, 1.0, 0.1], &mut s));
        });
    }
}
