//! One training step of the learners, single thread: a double-DQN step (batch 32, 3×256) on
//! the LF (12×100×3) and PO/RP (20×20×3) observation sizes, an ARL wake step (K = 324,
//! batch 64, 128 generated samples from L) and an ARL sleep generator step on 192 rows.
//! Throughput is reported in FLOP (criterion's "elements"), so `Gelem/s` reads GFLOP/s.

use arlpipe::learn::{Agent, ArlAgent, ArlConfig, DqnAgent, DqnConfig, DqnVariant, Gmm, GmmScratch, Transition};
use arlpipe::rng::{StageRng, rng_from_seed};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::Rng;
use std::hint::black_box;

/// Nanoseconds this thread has spent on a CPU (Linux `schedstat`), or None elsewhere. Under
/// load (other processes sharing the cores) wall time overstates a step's cost; on-CPU time
/// does not count the time the thread waited for a core.
fn thread_cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat").ok()?.split_whitespace().next()?.parse().ok()
}

/// Runs `step` `n` times and prints its on-CPU time per call and the GFLOP/s that gives.
fn report_cpu_time(name: &str, flops: u64, n: u32, mut step: impl FnMut()) {
    let Some(t0) = thread_cpu_ns() else { return };
    for _ in 0..n {
        step();
    }
    let Some(t1) = thread_cpu_ns() else { return };
    let per = (t1 - t0) as f64 / n as f64;
    eprintln!("{name}: {:.3} ms on-CPU per step, {:.1} GFLOP/s ({:.1} MFLOP per step)", per / 1e6, flops as f64 / per, flops as f64 / 1e6);
}

fn random_obs(n: usize, rng: &mut StageRng) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(0..=255u8) as f32 / 255.0).collect()
}

fn bench_dqn(c: &mut Criterion) {
    let mut group = c.benchmark_group("ddqn_step");
    group.sample_size(20).measurement_time(std::time::Duration::from_secs(4));
    for (name, obs_len, n_actions) in [("po_20x20x3", 1200, 4), ("lf_12x100x3", 3600, 5)] {
        let mut rng = rng_from_seed(1);
        let cfg = DqnConfig { m: 1000, ..DqnConfig::default() };
        let mut agent = DqnAgent::new(DqnVariant::Ddqn, &cfg, obs_len, n_actions, &mut rng).unwrap();
        let pool: Vec<Vec<f32>> = (0..64).map(|_| random_obs(obs_len, &mut rng)).collect();
        for i in 0..1000 {
            let t = Transition { obs: &pool[i % 64], action: i % n_actions, reward: 0.1, next_obs: &pool[(i + 1) % 64], terminal: false };
            agent.observe(&t, &mut rng).unwrap();
        }
        group.throughput(Throughput::Elements(agent.step_flops()));
        let mut i = 0;
        report_cpu_time(&format!("ddqn_step/{name}"), agent.step_flops(), 100, || {
            i += 1;
            let t = Transition { obs: &pool[i % 64], action: i % n_actions, reward: 0.1, next_obs: &pool[(i + 3) % 64], terminal: false };
            black_box(agent.observe(&t, &mut rng).unwrap());
        });
        group.bench_function(name, |b| {
            b.iter(|| {
                i += 1;
                let t = Transition { obs: &pool[i % 64], action: i % n_actions, reward: 0.1, next_obs: &pool[(i + 3) % 64], terminal: false };
                black_box(agent.observe(&t, &mut rng).unwrap())
            })
        });
    }
    group.finish();
}

fn bench_arl(c: &mut Criterion) {
    let mut group = c.benchmark_group("arl");
    group.sample_size(20).measurement_time(std::time::Duration::from_secs(4));
    let (obs_len, n_actions) = (1200, 4);
    let mut rng = rng_from_seed(2);
    // C large so the benchmark stays in one wake phase.
    let cfg = ArlConfig { c: 1_000_000, ..ArlConfig::default() };
    let mut agent = ArlAgent::new(&cfg, obs_len, n_actions, &mut rng).unwrap();
    let pool: Vec<Vec<f32>> = (0..64).map(|_| random_obs(obs_len, &mut rng)).collect();
    for i in 0..200 {
        let t = Transition { obs: &pool[i % 64], action: i % n_actions, reward: 0.1, next_obs: &pool[(i + 1) % 64], terminal: false };
        agent.observe(&t, &mut rng).unwrap();
    }
    group.throughput(Throughput::Elements(agent.wake_step_flops()));
    let mut i = 0;
    report_cpu_time("arl/wake_step_po_k324_b64_gen128", agent.wake_step_flops(), 50, || {
        i += 1;
        let t = Transition { obs: &pool[i % 64], action: i % n_actions, reward: 0.1, next_obs: &pool[(i + 5) % 64], terminal: false };
        black_box(agent.observe(&t, &mut rng).unwrap());
    });
    group.bench_function("wake_step_po_k324_b64_gen128", |b| {
        b.iter(|| {
            i += 1;
            let t = Transition { obs: &pool[i % 64], action: i % n_actions, reward: 0.1, next_obs: &pool[(i + 5) % 64], terminal: false };
            black_box(agent.observe(&t, &mut rng).unwrap())
        })
    });
    let mut g = Gmm::new(324, obs_len, 0.01, 20f32.sqrt(), &mut rng);
    let rows = 192;
    let x: Vec<f32> = (0..rows).flat_map(|r| pool[r % 64].clone()).collect();
    let w = vec![1.0 / rows as f32; rows];
    let mut s = GmmScratch::default();
    group.throughput(Throughput::Elements(g.step_flops(rows)));
    report_cpu_time("arl/sleep_generator_step_po_k324_rows192", g.step_flops(rows), 50, || {
        black_box(g.sgd_step(&x, rows, &w, 1.0, 0.011, [0.0, 1.0, 0.1], &mut s));
    });
    group.bench_function("sleep_generator_step_po_k324_rows192", |b| {
        b.iter(|| black_box(g.sgd_step(&x, rows, &w, 1.0, 0.011, [0.0, 1.0, 0.1], &mut s)))
    });
    group.finish();
}

/// The yardstick of the bar: a plain f32 product of the first layer's forward shape
/// (64 rows × 1200 inputs × 256 units) through the same `nn::gemm`, single thread. The
/// machine's speed drifts by 2× between hours here, so a step's time means most next to
/// this product's GFLOP/s measured in the same run: the bar is the step at ≥ 60 % of it.
fn bench_reference(c: &mut Criterion) {
    let mut group = c.benchmark_group("reference");
    group.sample_size(20).measurement_time(std::time::Duration::from_secs(4));
    let (m, k, n) = (64, 1200, 256);
    let mut rng = rng_from_seed(3);
    let a = random_obs(m * k, &mut rng);
    let b = random_obs(k * n, &mut rng);
    let mut out = vec![0.0f32; m * n];
    let flops = 2 * (m * k * n) as u64;
    group.throughput(Throughput::Elements(flops));
    report_cpu_time("reference/sgemm_64x1200x256", flops, 500, || {
        arlpipe::learn::nn::gemm(m, k, n, 1.0, &a, false, &b, false, 0.0, &mut out);
        black_box(&out);
    });
    group.bench_function("sgemm_64x1200x256", |bch| {
        bch.iter(|| {
            arlpipe::learn::nn::gemm(m, k, n, 1.0, &a, false, &b, false, 0.0, &mut out);
            black_box(&out);
        })
    });
    group.finish();
}

criterion_group!(benches, bench_reference, bench_dqn, bench_arl);
criterion_main!(benches);
