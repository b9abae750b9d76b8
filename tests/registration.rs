//! Every learner and benchmark is registered everywhere it must be: a kind added to one
//! list but not another fails here, not in a user's run.
//!
//! A learner is registered in `learn::MethodKind` (name, code component), `MethodConfig`
//! (parsing, defaults), `make_agent` and `load_agent`; a benchmark in `bench::BenchmarkId`
//! (name, code component, step caps), `bench::env_of`, `BenchConfig::owned_by` and the
//! engine's `pipeline::default_registry`. (That every source file is in some component is
//! checked in `src/fingerprint.rs`.)

use arlpipe::bench::{BenchConfig, BenchmarkId, make_env};
use arlpipe::learn::{MethodConfig, MethodKind, load_agent, make_agent};
use arlpipe::pipeline::default_registry;
use arlpipe::protocol::{ParamMap, StageKind};
use arlpipe::rng::rng_from_seed;

#[test]
fn every_method_kind_parses_builds_saves_loads_and_is_served_on_every_paper_benchmark() {
    let registry = default_registry();
    for kind in MethodKind::ALL {
        let name = kind.name();
        assert_eq!(name.parse::<MethodKind>().unwrap(), kind);
        if kind == MethodKind::Python {
            python_kind_is_registered(&registry);
            continue;
        }
        let cfg = MethodConfig::from_parts(name, &Default::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(cfg.kind(), name);
        let agent = make_agent(&cfg, 12, 3, &mut rng_from_seed(1)).unwrap();
        let dir = tempfile::tempdir().unwrap();
        agent.save(dir.path()).unwrap();
        let back = load_agent(dir.path()).unwrap_or_else(|e| panic!("{name}: load_agent does not know its checkpoint: {e}"));
        assert_eq!(back.memory_bytes(), agent.memory_bytes(), "{name}");
        assert!(arlpipe::pipeline::all_components().contains(&kind.component()), "{name}: its component is not listed");
        for bench in BenchmarkId::ALL {
            let runner = registry.get(registry.lookup(bench.name()).unwrap());
            runner.resolve_method(name, &ParamMap::new()).unwrap_or_else(|e| panic!("{bench}: {name}: {e}"));
            let code = runner.components(StageKind::Train, bench.name(), Some(name)).unwrap();
            assert!(code.contains(&kind.component()), "{bench}/{name}: its train stages are not keyed by its code");
        }
    }
    assert!("ppo".parse::<MethodKind>().is_err());
}

/// A Python method parses only with its entry and the probe's record (the engine adds both
/// at plan time), resolves on every benchmark and keys its stages by its bridge's code. Its
/// agent needs an interpreter: python/tests/test_python_method.py builds, saves, loads and
/// runs one through whole pipelines.
fn python_kind_is_registered(registry: &arlpipe::pipeline::Registry) {
    let err = MethodConfig::from_parts("python", &Default::default()).unwrap_err().to_string();
    assert!(err.contains("`entry` is missing"), "{err}");
    let record = serde_json::json!({
        "protocol": arlpipe::pybridge::PROTOCOL, "interpreter": "cpython 3.11.7", "sources": {"a.py": "00"},
        "worker": "00", "distributions": {"arlpipe": "0.1.0"}, "deterministic": true,
    });
    let params: ParamMap = [("entry".to_string(), serde_json::json!("a.py:Agent")), ("python".to_string(), record), ("lr".to_string(), serde_json::json!(0.1))].into_iter().collect();
    for bench in BenchmarkId::ALL {
        let runner = registry.get(registry.lookup(bench.name()).unwrap());
        let resolved = runner.resolve_method("python", &params).unwrap_or_else(|e| panic!("{bench}: python: {e}"));
        assert_eq!(resolved["lr"], serde_json::json!(0.1), "the agent's own parameters pass through as written");
        assert_eq!(resolved["eps_end"], serde_json::json!(0.2f32), "the engine's ε schedule is filled in");
        let code = runner.components(StageKind::Train, bench.name(), Some("python")).unwrap();
        assert!(code.contains(&MethodKind::Python.component()), "{bench}/python: its train stages are not keyed by its code");
    }
    assert!(arlpipe::pipeline::all_components().contains(&MethodKind::Python.component()));
}

#[test]
fn every_benchmark_is_served_built_keyed_and_owns_its_parameters() {
    let registry = default_registry();
    let served: Vec<&str> = registry.benchmarks().into_iter().filter(|b| !["toy", arlpipe::protocol::GYMNASIUM].contains(b)).collect();
    let names: Vec<&str> = BenchmarkId::ALL.iter().map(|b| b.name()).collect();
    assert_eq!(served, names, "the engine serves exactly the benchmarks bench::BenchmarkId lists, and Gymnasium sequences");
    assert!(registry.lookup(arlpipe::protocol::GYMNASIUM).is_ok(), "a benchmark of kind gymnasium is served");
    let runner = registry.get(registry.lookup(arlpipe::protocol::GYMNASIUM).unwrap());
    let code = runner.components(StageKind::Train, arlpipe::protocol::GYMNASIUM, Some("ddqn")).unwrap();
    assert!(code.contains(&&arlpipe::bench::gymnasium::COMPONENT), "a Gymnasium sequence's stages are keyed by its bridge's code");
    assert!(!code.contains(&&arlpipe::sim::COMPONENT), "and not by the simulator, which it does not run");
    for id in BenchmarkId::ALL {
        assert_eq!(id.name().parse::<BenchmarkId>().unwrap(), id);
        let env = make_env(id, &BenchConfig::default()).unwrap();
        assert_eq!(env.n_actions(), id.n_actions(), "{id}");
        assert_eq!(env.n_tasks(), id.n_tasks(), "{id}");
        assert!(id.eval_max_steps() > 0);
        assert!(BenchConfig::owned_by(id).len() > 9, "{id} owns only the shared parameters");
        assert!(arlpipe::pipeline::all_components().contains(&id.component()), "{id}: its component is not listed");
        let runner = registry.get(registry.lookup(id.name()).unwrap());
        let code = runner.components(StageKind::Babble, id.name(), None).unwrap();
        assert!(code.contains(&id.component()), "{id}: its stages are not keyed by its code");
        runner.resolve_benchmark(id.name(), &ParamMap::new()).unwrap();
    }
}

#[test]
fn arlpipe_list_prints_every_benchmark_method_and_parameter_with_its_meaning() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_arlpipe")).arg("list").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for id in BenchmarkId::ALL {
        assert!(text.contains(&format!("\n  {id}  ")), "{id} missing");
        for p in BenchConfig::owned_by(id) {
            assert!(text.contains(&format!("    {p} ")), "{id}: parameter {p} missing");
        }
    }
    assert!(text.contains("tasks: 1 red · heavy, 2 blue · light"), "{text}");
    for kind in MethodKind::ALL {
        assert!(text.contains(&format!("\n  {}  ", kind.name())), "{} missing", kind.name());
    }
    for (config, p, doc) in arlpipe::docs::PARAM_DOCS {
        assert!(text.contains(doc), "{config}.{p}: its doc comment is not printed");
    }
}

#[test]
fn arlpipe_list_name_filters_by_benchmark_method_kind_or_parameter() {
    let list = |args: &[&str]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_arlpipe")).arg("list").args(args).output().unwrap();
        (o.status.code(), String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    // a method kind: its section whole, nothing else
    let (code, arl, _) = list(&["arl"]);
    assert_eq!(code, Some(0));
    assert!(arl.contains("\n  arl  ") && arl.contains("    sigma0 ") && arl.contains("    K "), "{arl}");
    assert!(!arl.contains("\n  ddqn  ") && !arl.contains("\n  po  "), "{arl}");
    // a benchmark
    let (_, po, _) = list(&["po"]);
    assert!(po.contains("\n  po  ") && po.contains("tasks: 1 red · heavy") && !po.contains("\n  lf  ") && !po.contains("\n  arl  "), "{po}");
    // part of a parameter name, case-insensitive: those rows wherever they are
    let (_, sigma, _) = list(&["SIGMA"]);
    assert!(sigma.contains("    sigma0 ") && sigma.contains("    sigma_floor "), "{sigma}");
    assert!(!sigma.contains("    K ") && !sigma.contains("\n  ddqn  "), "{sigma}");
    assert!(sigma.lines().count() < 20, "{sigma}");
    let (code, _, err) = list(&["no-such-thing"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("nothing matches `no-such-thing`") && err.contains("lf, po, rp"), "{err}");
}

#[test]
fn version_names_the_commit_the_binary_was_built_from() {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_arlpipe")).arg("--version").output().unwrap();
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.starts_with(&format!("arlpipe {} (", env!("CARGO_PKG_VERSION"))), "{text}");
    let head = std::process::Command::new("git").args(["rev-parse", "--short", "HEAD"]).current_dir(env!("CARGO_MANIFEST_DIR")).output();
    match head {
        // In a checkout (CI's clean clone too): the built commit is HEAD's, as cargo re-runs
        // build.rs when HEAD moves.
        Ok(h) if h.status.success() => {
            let hash = String::from_utf8_lossy(&h.stdout).trim().to_string();
            assert!(text.contains(&format!("({hash})")) || text.contains(&format!("({hash}-dirty)")), "{text} vs HEAD {hash}");
        }
        _ => assert!(text.contains("(unknown)"), "{text}"),
    }
}
