//! Env steps per second, single thread, rendering included (issue 2's bar: ≥ 2,000 steps/s
//! for PO and RP at supersample 2, ≥ 1,000 at supersample 5, ≥ 10,000 for LF).
//!
//! Each iteration is one `Env::step` of a uniformly random action; when an episode ends the
//! env is reset inside the measured loop, so episode starts (world rebuild, first render)
//! are included at their natural rate. Run: `cargo bench --bench env`.

use arlpipe::bench::{make_env, BenchConfig, BenchmarkId, RandomPolicy};
use arlpipe::rng::rng_from_seed;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn env_steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("env_step");
    group.throughput(Throughput::Elements(1));
    let cases = [
        (BenchmarkId::Lf, 1, 0),
        (BenchmarkId::Po, 2, 0),
        (BenchmarkId::Po, 5, 0),
        (BenchmarkId::Rp, 2, 0),
        (BenchmarkId::Rp, 5, 0),
        (BenchmarkId::Rp, 2, 3),
    ];
    for (id, s, task) in cases {
        let cfg = BenchConfig { supersample: s, ..BenchConfig::default() };
        let mut env = make_env(id, &cfg).expect("valid config");
        env.set_task(task).expect("valid task");
        let mut rng = rng_from_seed(7);
        let policy = RandomPolicy::new(env.n_actions());
        env.reset(&mut rng);
        let name = match id {
            BenchmarkId::Lf => format!("{id}{}", task + 1),
            _ => format!("{id}{}_s{s}", task + 1),
        };
        group.bench_function(name, |b| {
            b.iter(|| {
                let step = env.step(policy.sample(&mut rng)).expect("valid action");
                if step.terminal || step.truncated {
                    env.reset(&mut rng);
                }
                step.reward
            })
        });
    }
    group.finish();
}

criterion_group!(benches, env_steps);
criterion_main!(benches);
