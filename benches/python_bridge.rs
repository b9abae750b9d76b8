//! What a Python method's step costs beyond the env's, for the cheapest agent
//! (python/benchmarks/trivial_agent.py) through the worker's pipes, with PO's (1200) and LF's
//! (3600) observations: `observe_and_act` (one round trip: every step whose episode goes on)
//! and `act` then `observe` (two: an episode's last step). The bar: under 20 µs a
//! step. `ARLPIPE_PYTHON_PIN=0` measures them without the stage and its worker sharing a CPU.
//!
//! Needs an interpreter with the arlpipe package: `ARLPIPE_PYTHON=PATH cargo bench --bench
//! python_bridge` (skips, saying so, without it). A whole train stage of that agent beside
//! the env's native stepping is `python python/benchmarks/python_method.py`.

use arlpipe::pybridge::{PythonRuntime, with_runtime};
use arlpipe::learn::{MethodConfig, Transition, make_agent};
use arlpipe::rng::rng_from_seed;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::path::Path;

fn bridge(c: &mut Criterion) {
    let Some(python) = std::env::var_os("ARLPIPE_PYTHON") else {
        eprintln!("python_bridge: skipped (set ARLPIPE_PYTHON to an interpreter with the arlpipe package)");
        return;
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("python/benchmarks");
    let mut rt = PythonRuntime { interpreter: python.into(), root: root.clone(), worker: None };
    let (_, source) = PythonRuntime::find(Some(&rt.interpreter.to_string_lossy()), &root);
    let entry = "trivial_agent.py:Agent";
    let (record, worker) = arlpipe::pybridge::probe(&rt, &source, entry).expect("the trivial agent probes");
    rt.worker = Some(worker);
    let params = serde_json::json!({"entry": entry, "python": record});
    let cfg = MethodConfig::from_parts("python", params.as_object().expect("a map")).expect("a valid config");
    let mut group = c.benchmark_group("python_bridge");
    group.throughput(Throughput::Elements(1));
    for (name, obs_len) in [("po", 1200usize), ("lf", 3600)] {
        with_runtime(Some(&rt), || {
            let mut rng = rng_from_seed(1);
            let mut agent = make_agent(&cfg, obs_len, 4, &mut rng).expect("the worker starts");
            let obs: Vec<f32> = (0..obs_len).map(|i| (i % 255) as f32 / 255.0).collect();
            group.bench_function(format!("{name}_observe_and_act"), |b| {
                b.iter(|| {
                    let t = Transition { obs: &obs, action: 1, reward: 0.5, next_obs: &obs, terminal: false };
                    agent.observe_and_act(&t, 0.5, &mut rng).expect("observe_and_act")
                })
            });
            group.bench_function(format!("{name}_act_then_observe"), |b| {
                b.iter(|| {
                    let action = agent.act(&obs, 0.5, &mut rng).expect("act");
                    let t = Transition { obs: &obs, action, reward: 0.5, next_obs: &obs, terminal: false };
                    agent.observe(&t, &mut rng).expect("observe")
                })
            });
        });
    }
    group.finish();
}

criterion_group!(benches, bridge);
criterion_main!(benches);
