//! One training step of the learners, single thread: a double-DQN step (batch 32, 3×256) on
//! the LF (12×100×3) and PO/RP (20×20×3) observation sizes, and on both sizes an ARL wake
//! step (K = 324, batch 64, 128 generated samples from L) and an ARL sleep generator step on
//! 192 rows. `bounds/` (printed only) times what caps a DDQN stage's share of the yardstick:
//! Adam's pass over the parameters, and the DQN forward products after the caches were
//! flushed.
//! Throughput is reported in FLOP (criterion's "elements"), so `Gelem/s` reads GFLOP/s.

mod common;

use arlpipe::learn::{Agent, ArlAgent, ArlConfig, DqnAgent, DqnConfig, DqnVariant, Gmm, GmmScratch};
use arlpipe::rng::rng_from_seed;
use common::{observations, random_obs, transition, warm_up};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::Rng;
use std::hint::black_box;

/// Runs `step` in 5 rounds of at least 0.1 s of this thread's CPU time (and `n` calls) each
/// and prints the best round's on-CPU time per call and the GFLOP/s that gives: a round can
/// only be slowed down by the rest of the machine (this VM's speed drifts by ±20 % from
/// minute to minute). The thread's CPU clock (`CLOCK_THREAD_CPUTIME_ID`, nanoseconds) does
/// not count the time the thread waited for a core.
fn report_cpu_time(name: &str, flops: u64, n: u32, step: impl FnMut()) {
    let best = best_cpu_time(n, || {}, step);
    eprintln!("{name}: {:.3} ms on-CPU per step, {:.1} GFLOP/s ({:.1} MFLOP per step)", best * 1e3, flops as f64 / best / 1e9, flops as f64 / 1e6);
}

/// The best of 5 rounds (see [`report_cpu_time`]) of `step`'s on-CPU time per call, with
/// `before` run ahead of each call and left out of the time.
fn best_cpu_time(n: u32, mut before: impl FnMut(), mut step: impl FnMut()) -> f64 {
    use arlpipe::pipeline::calibrate::thread_cpu_seconds;
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let (mut spent, mut done) = (0.0, 0u32);
        while done < n.div_ceil(5) || spent < 0.1 {
            before();
            let t0 = thread_cpu_seconds();
            step();
            spent += thread_cpu_seconds() - t0;
            done += 1;
        }
        best = best.min(spent / done as f64);
    }
    best
}


fn bench_dqn(c: &mut Criterion) {
    let mut group = c.benchmark_group("ddqn_step");
    group.sample_size(20).measurement_time(std::time::Duration::from_secs(4));
    for (name, obs_len, n_actions) in [("po_20x20x3", 1200, 4), ("lf_12x100x3", 3600, 5)] {
        let mut rng = rng_from_seed(1);
        let cfg = DqnConfig { m: 1000, ..DqnConfig::default() };
        let mut agent = DqnAgent::new(DqnVariant::Ddqn, &cfg, obs_len, n_actions, &mut rng).unwrap();
        let pool = observations(obs_len, &mut rng);
        warm_up(&mut agent, &pool, n_actions, 1000, &mut rng);
        group.throughput(Throughput::Elements(agent.step_flops()));
        let mut i = 0;
        report_cpu_time(&format!("ddqn_step/{name}"), agent.step_flops(), 100, || {
            i += 1;
            let t = transition(&pool, i, 3, n_actions);
            black_box(agent.observe(&t, &mut rng).unwrap());
        });
        group.bench_function(name, |b| {
            b.iter(|| {
                i += 1;
                let t = transition(&pool, i, 3, n_actions);
                black_box(agent.observe(&t, &mut rng).unwrap())
            })
        });
    }
    group.finish();
}

fn bench_arl(c: &mut Criterion) {
    let mut group = c.benchmark_group("arl");
    group.sample_size(20).measurement_time(std::time::Duration::from_secs(4));
    for (name, obs_len, n_actions) in [("po", 1200, 4), ("lf", 3600, 5)] {
        let mut rng = rng_from_seed(2);
        // C large so the benchmark stays in one wake phase.
        let cfg = ArlConfig { c: 1_000_000, sleeps_per_task: None, ..ArlConfig::default() };
        let mut agent = ArlAgent::new(&cfg, obs_len, n_actions, &mut rng).unwrap();
        let pool = observations(obs_len, &mut rng);
        warm_up(&mut agent, &pool, n_actions, 200, &mut rng);
        let wake = format!("wake_step_{name}_k324_b64_gen128");
        group.throughput(Throughput::Elements(agent.wake_step_flops()));
        let mut i = 0;
        report_cpu_time(&format!("arl/{wake}"), agent.wake_step_flops(), 50, || {
            i += 1;
            let t = transition(&pool, i, 5, n_actions);
            black_box(agent.observe(&t, &mut rng).unwrap());
        });
        group.bench_function(&wake, |b| {
            b.iter(|| {
                i += 1;
                let t = transition(&pool, i, 5, n_actions);
                black_box(agent.observe(&t, &mut rng).unwrap())
            })
        });
        let mut g = Gmm::new(324, obs_len, 0.01, 20f32.sqrt(), &mut rng);
        let mut one = Vec::new();
        report_cpu_time(&format!("arl/scores_one_{name}_k324"), 4 * 324 * obs_len as u64, 50, || {
            g.log_scores_one(&pool[0], &mut one);
            black_box(&one);
        });
        report_cpu_time(&format!("arl/refresh_{name}_k324"), 0, 5, || {
            g.refresh();
            black_box(&g);
        });
        let rows = 192;
        let x: Vec<f32> = (0..rows).flat_map(|r| pool[r % 64].clone()).collect();
        let w = vec![1.0 / rows as f32; rows];
        let mut s = GmmScratch::default();
        let sleep = format!("sleep_generator_step_{name}_k324_rows192");
        group.throughput(Throughput::Elements(g.step_flops(rows)));
        report_cpu_time(&format!("arl/{sleep}"), g.step_flops(rows), 50, || {
            black_box(g.sgd_step(&x, rows, &w, 1.0, 0.011, [0.0, 1.0, 0.1], &mut s));
        });
        group.bench_function(&sleep, |b| b.iter(|| black_box(g.sgd_step(&x, rows, &w, 1.0, 0.011, [0.0, 1.0, 0.1], &mut s))));
    }
    group.finish();
}

/// The yardstick of the bar: a plain f32 product of the first layer's forward shape
/// (64 rows × 1200 inputs × 256 units) through the same `compute::gemm`, single thread. The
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
        arlpipe::compute::gemm(m, k, n, 1.0, &a, false, &b, false, 0.0, &mut out);
        black_box(&out);
    });
    group.bench_function("sgemm_64x1200x256", |bch| {
        bch.iter(|| {
            arlpipe::compute::gemm(m, k, n, 1.0, &a, false, &b, false, 0.0, &mut out);
            black_box(&out);
        })
    });
    group.finish();
}

/// The learners' product shapes, read in place (`compute::product`) against matrixmultiply
/// (which packs both operands at each call): the GMM's scores (B rows × 2D × K, weights in
/// panels), its gradient (K × B × 2D) and the layers of a DQN (32 × 3600 or 1200 × 256, 32
/// × 256 × 256) and their weight gradients.
fn bench_product(c: &mut Criterion) {
    use arlpipe::compute::{Cols, product};
    let mut group = c.benchmark_group("product");
    group.sample_size(10).measurement_time(std::time::Duration::from_secs(2));
    let mut rng = rng_from_seed(4);
    // (name, m, k, n, A transposed)
    let shapes = [
        ("scores_lf_256x7200x324", 256, 7200, 324, false),
        ("scores_po_256x2400x324", 256, 2400, 324, false),
        ("gradient_lf_324x192x7200", 324, 192, 7200, true),
        ("scores_babble_lf_128x7200x324", 128, 7200, 324, false),
        ("gradient_babble_lf_324x64x7200", 324, 64, 7200, true),
        ("smoothing_192x324x324", 192, 324, 324, false),
        ("dqn_forward_lf_32x3600x256", 32, 3600, 256, false),
        ("dqn_weights_lf_3600x32x256", 3600, 32, 256, true),
        ("dqn_forward_po_32x1200x256", 32, 1200, 256, false),
        ("dqn_hidden_32x256x256", 32, 256, 256, false),
        ("dqn_weights_po_1200x32x256", 1200, 32, 256, true),
    ];
    for (name, m, k, n, ta) in shapes {
        let a = random_obs(m * k, &mut rng);
        let b = random_obs(k * n, &mut rng);
        let mut out = vec![0.0f32; m * n];
        let flops = 2 * (m * k * n) as u64;
        let (rsa, csa) = if ta { (1, m) } else { (k, 1) };
        group.throughput(Throughput::Elements(flops));
        report_cpu_time(&format!("product/{name}/in_place"), flops, 20, || {
            product(m, k, n, &a, rsa, csa, &b, Cols::RowMajor { ld: n }, 0.0, &mut out, n);
            black_box(&out);
        });
        if !ta {
            let mut panels = vec![0.0f32; n.div_ceil(16) * 16 * k];
            for kk in 0..k {
                for j in 0..n {
                    panels[(j / 16) * 16 * k + kk * 16 + j % 16] = b[kk * n + j];
                }
            }
            report_cpu_time(&format!("product/{name}/in_place_panels"), flops, 20, || {
                product(m, k, n, &a, rsa, csa, &panels, Cols::Panels, 0.0, &mut out, n);
                black_box(&out);
            });
        }
        report_cpu_time(&format!("product/{name}/matrixmultiply"), flops, 20, || {
            unsafe {
                matrixmultiply::sgemm(m, k, n, 1.0, a.as_ptr(), rsa as isize, csa as isize, b.as_ptr(), n as isize, 1, 0.0, out.as_mut_ptr(), n as isize, 1);
            }
            black_box(&out);
        });
        group.bench_function(name, |bch| {
            bch.iter(|| {
                product(m, k, n, &a, rsa, csa, &b, Cols::RowMajor { ld: n }, 0.0, &mut out, n);
                black_box(&out);
            })
        });
    }
    group.finish();
}

/// What bounds a DDQN stage's share of the yardstick (printed only, no criterion group):
/// Adam's pass over the parameters, whose time does not depend on its arithmetic but on the
/// memory it streams (p, g, m, v read, p, m, v written: 28 bytes per parameter), at the
/// parameter counts of the PO/RP and LF networks and at one that fits the 2 MB L2; and the
/// DQN products with their operands first pushed out of the caches by a 32 MB pass, as
/// Adam's pass and the environment leave them in a train stage (the yardstick's operands
/// stay in L2 from call to call).
fn bench_bounds(_: &mut Criterion) {
    use arlpipe::compute::gemm;
    use arlpipe::learn::nn::Adam;
    let mut rng = rng_from_seed(7);
    // Parameters of bench_dqn's networks (3×256 hidden), and a count that fits L2.
    let count = |sizes: &[usize]| sizes.windows(2).map(|w| w[0] * w[1] + w[1]).sum::<usize>();
    for (name, n) in [("l2", 100_000), ("po", count(&[1200, 256, 256, 256, 4])), ("lf", count(&[3600, 256, 256, 256, 5]))] {
        let mut params: Vec<f32> = (0..n).map(|_| rng.random_range(-0.1..0.1)).collect();
        let grad: Vec<f32> = (0..n).map(|_| rng.random_range(-1e-3..1e-3)).collect();
        let mut opt = Adam::new(1e-4, n);
        let best = best_cpu_time(50, || {}, || opt.step(&mut params, &grad));
        black_box(&params);
        eprintln!("bounds/adam_{name}_{n}: {:.3} ms on-CPU per step, {:.2} ns per parameter, {:.1} GB/s of its 28 bytes per parameter", best * 1e3, best * 1e9 / n as f64, 28.0 * n as f64 / best / 1e9);
    }
    let mut junk = vec![1.0f32; 8 << 20];
    for (m, k, n) in [(32, 1200, 256), (64, 1200, 256), (32, 3600, 256), (64, 3600, 256)] {
        let a = random_obs(m * k, &mut rng);
        let b = random_obs(k * n, &mut rng);
        let mut out = vec![0.0f32; m * n];
        for flushed in [false, true] {
            let flush = || {
                if flushed {
                    junk.iter_mut().for_each(|v| *v += 1.0);
                }
            };
            let best = best_cpu_time(100, flush, || gemm(m, k, n, 1.0, &a, false, &b, false, 0.0, &mut out));
            black_box((&out, &junk));
            let when = if flushed { "caches_flushed" } else { "operands_in_cache" };
            eprintln!("bounds/dqn_forward_{m}x{k}x{n}_{when}: {:.3} ms on-CPU per product, {:.1} GFLOP/s", best * 1e3, 2.0 * (m * k * n) as f64 / best / 1e9);
        }
    }
}

criterion_group!(benches, bench_reference, bench_product, bench_dqn, bench_arl, bench_bounds);
criterion_main!(benches);
