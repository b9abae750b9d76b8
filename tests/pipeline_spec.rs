//! Pipeline files and the stage graph through the library: grid expansion (product, `zip`,
//! `exclude`), shared prefixes, stage counts, the shipped pipelines, and the manifest format.

use arlpipe::pipeline::{Fingerprints, Graph, Pipeline, default_registry, matches_run_id};
use serde_json::json;

const HEAD: &str = "name: t\nbenchmarks: [toy]\nseeds: [1, 2]\ndefaults: {tasks: 2, task_steps: 5, eval_episodes: 2}\n";

fn parse(methods: &str) -> Pipeline {
    Pipeline::parse("t.yaml", &format!("{HEAD}methods:\n{methods}")).unwrap()
}

fn labels(p: &Pipeline) -> Vec<String> {
    p.methods.iter().map(|m| m.label.clone()).collect()
}

#[test]
fn grid_axes_expand_to_their_product() {
    let p = parse("  s:\n    kind: toy_sum\n    params: {lr: 0.5}\n    grid: {lr: [0.1, 0.2], babble_steps: [8, 16, 32]}\n");
    assert_eq!(p.methods.len(), 6);
    assert_eq!(labels(&p)[0], "s[babble_steps=8,lr=0.1]");
    assert_eq!(p.methods[5].params["lr"], json!(0.2), "grid values override params");
    assert_eq!(p.methods[5].params["babble_steps"], json!(32));
}

#[test]
fn zipped_axes_advance_together_and_exclude_removes_points() {
    let p = parse(
        "  s:\n    kind: toy_sum\n    grid: {lr: [0.1, 0.2, 0.3], babble_steps: [8, 16, 32]}\n    zip: [[lr, babble_steps]]\n    exclude: [{lr: 0.2}]\n",
    );
    assert_eq!(labels(&p), vec!["s[babble_steps=8,lr=0.1]", "s[babble_steps=32,lr=0.3]"]);
    let err = Pipeline::parse(
        "t.yaml",
        &format!("{HEAD}methods:\n  s:\n    kind: toy_sum\n    grid: {{lr: [0.1, 0.2], babble_steps: [8]}}\n    zip: [[lr, babble_steps]]\n"),
    )
    .unwrap_err();
    assert!(err.to_string().contains("zipped axes must have equal lengths"), "{err}");
    let err = Pipeline::parse("t.yaml", &format!("{HEAD}methods:\n  s:\n    kind: toy_sum\n    grid: {{lr: [0.1]}}\n    exclude: [{{chi: 1}}]\n"))
        .unwrap_err();
    assert_eq!(err.to_string(), "t.yaml:9:15: method `s`: `exclude` names `chi`, which is not a grid axis (valid: lr)");
}

#[test]
fn grid_points_share_babbling_and_each_chain_has_init_trains_and_evals() {
    let p = parse("  s:\n    kind: toy_sum\n    grid: {lr: [0.1, 0.2, 0.3]}\n  m:\n    kind: toy_max\n");
    let g = Graph::build(&p, &default_registry(), &Fingerprints::default()).unwrap();
    let count = |k: &str| g.stages.iter().filter(|s| s.kind.name() == k).count();
    // 2 seeds; babbling once per seed shared by the 3 `s` points; `m` does not babble.
    assert_eq!(count("babble"), 2);
    assert_eq!(count("init"), 2 * 4);
    assert_eq!(count("train"), 2 * 4 * 2);
    assert_eq!(count("eval"), 2 * 4 * 3, "eval(train n, task m) for m ≤ n, n ≤ 2");
    for s in &g.stages {
        for &i in &s.inputs {
            assert!(i < g.index_of(&s.key).unwrap(), "inputs come first");
        }
    }
    let m_init = g.stages.iter().find(|s| matches_run_id("toy/seed1/m/init", &s.run_id)).unwrap();
    assert!(m_init.inputs.is_empty());
    let s_init = g.stages.iter().find(|s| matches_run_id("toy/seed1/s[lr=0.2]/init", &s.run_id)).unwrap();
    assert_eq!(g.stages[s_init.inputs[0]].kind, arlpipe::protocol::StageKind::Babble);
    // Equal methods under two names are one chain (names are not part of keys).
    let twice = parse("  a:\n    kind: toy_max\n  b:\n    kind: toy_max\n");
    let g2 = Graph::build(&twice, &default_registry(), &Fingerprints::default()).unwrap();
    assert_eq!(g2.stages.len(), 2 * (1 + 2 + 3));
}

#[test]
fn defaults_babble_steps_applies_to_methods_that_babble_and_do_not_set_it() {
    let text = "name: t\nbenchmarks: [toy]\nseeds: [1]\ndefaults: {tasks: 1, babble_steps: 99}\nmethods:\n  a:\n    kind: toy_sum\n  b:\n    kind: toy_sum\n    params: {babble_steps: 7, lr: 0.2}\n";
    let g = Graph::build(&Pipeline::parse("t.yaml", text).unwrap(), &default_registry(), &Fingerprints::default()).unwrap();
    let mut steps: Vec<u64> =
        g.stages.iter().filter(|s| s.kind.name() == "babble").map(|s| s.record.params["steps"].as_u64().unwrap()).collect();
    steps.sort();
    assert_eq!(steps, vec![7, 99]);
}

#[test]
fn shipped_pipelines_parse_and_toy_builds() {
    for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/pipelines")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "yaml") {
            Pipeline::load(&path).unwrap_or_else(|e| panic!("{e}"));
        }
    }
    let toy = Pipeline::load(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/pipelines/toy.yaml"))).unwrap();
    let g = Graph::build(&toy, &default_registry(), &Fingerprints::default()).unwrap();
    assert!(!toy.reports.is_empty());
    assert!(g.stages.iter().all(|s| !s.run_id.starts_with("report/")), "reports are not stages");
}

#[test]
fn manifest_round_trips_and_its_record_rehashes_to_its_key() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let p = parse("  m:\n    kind: toy_max\n");
    let registry = default_registry();
    let g = Graph::build(&p, &registry, &Fingerprints::default()).unwrap();
    let store = arlpipe::pipeline::Store::open(&cache).unwrap();
    let todo: Vec<usize> = (0..g.stages.len()).collect();
    let force = Default::default();
    let job = arlpipe::pipeline::exec::Job {
        graph: &g,
        store: &store,
        registry: &registry,
        todo: &todo,
        force: &force,
        lease_ttl: std::time::Duration::from_secs(30),
    };
    for i in 0..g.stages.len() {
        arlpipe::pipeline::exec::compute_stage(&job, i, false).unwrap();
    }
    for s in &g.stages {
        let text = std::fs::read_to_string(store.object_dir(&s.key).join("manifest.json")).unwrap();
        let m: arlpipe::pipeline::Manifest = serde_json::from_str(&text).unwrap();
        assert_eq!(m.record.key(), s.key);
        assert_eq!(m.key, s.key.hex());
        assert_eq!(serde_json::to_string_pretty(&m).unwrap(), text, "the manifest is written exactly as serialized");
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let fields: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(fields, ["host", "key", "outputs", "pid", "record", "run_id", "slot", "stream", "timing", "version"]);
        assert_eq!(m.stream, Some(s.stream.hex()), "the manifest names the stream the stage drew from");
        let record: Vec<&str> = v["record"].as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(record, ["code", "crates", "format", "inputs", "kind", "params"]);
        assert_eq!(store.verify(&s.key).unwrap(), m);
    }
}

proptest::proptest! {
    #![proptest_config(proptest::test_runner::Config::with_cases(64))]
    /// The grid is the product of its axes (a zip group counting as one axis), every point is
    /// distinct, and each excluded value disappears.
    #[test]
    fn grid_size_is_the_product_of_its_axes(a in 1usize..4, b in 1usize..4, c in 1usize..4, zip_ab in proptest::bool::ANY, exclude in proptest::bool::ANY) {
        let b = if zip_ab { a } else { b };
        let vals = |n: usize, base: u64| (0..n).map(|i| (base + i as u64).to_string()).collect::<Vec<_>>().join(", ");
        let mut m = format!("  s:\n    kind: toy_sum\n    grid: {{x: [{}], y: [{}], z: [{}]}}\n", vals(a, 10), vals(b, 20), vals(c, 30));
        if zip_ab {
            m.push_str("    zip: [[x, y]]\n");
        }
        let drop_one = exclude && c > 1;
        if drop_one {
            m.push_str("    exclude: [{z: 30}]\n");
        }
        let p = Pipeline::parse("t.yaml", &format!("{HEAD}methods:\n{m}")).unwrap();
        let c_left = if drop_one { c - 1 } else { c };
        let expected = if zip_ab { a * c_left } else { a * b * c_left };
        proptest::prop_assert_eq!(p.methods.len(), expected);
        let distinct: std::collections::BTreeSet<String> = labels(&p).into_iter().collect();
        proptest::prop_assert_eq!(distinct.len(), expected);
        if drop_one {
            proptest::prop_assert!(p.methods.iter().all(|m| m.grid["z"] != json!(30)));
        }
        if zip_ab {
            proptest::prop_assert!(p.methods.iter().all(|m| m.grid["y"].as_u64().unwrap() == m.grid["x"].as_u64().unwrap() + 10));
        }
    }
}

#[test]
fn values_print_as_written_not_as_their_widened_floats() {
    use arlpipe::pipeline::show_value;
    assert_eq!(show_value(&json!(0.2f32 as f64)), "0.2");
    assert_eq!(show_value(&json!(0.6f32 as f64)), "0.6");
    assert_eq!(show_value(&json!(0.1)), "0.1", "an f64 the user wrote stays as written");
    assert_eq!(show_value(&json!(5000)), "5000");
    assert_eq!(show_value(&json!({"chi": 0.3f32 as f64, "M": [1, 2]})), "{M: [1, 2], chi: 0.3}");
}

/// `profile: as-run` is the one line between "as the paper states" and "as its code ran":
/// fidelity-as-run.yaml differs from fidelity.yaml in its name and that line, and every
/// method and benchmark the profile names gets its values, over the pipeline's own.
#[test]
fn the_as_run_profile_sets_its_values_over_the_pipelines_own_and_nothing_else() {
    let paper = Pipeline::load(std::path::Path::new("pipelines/fidelity.yaml")).unwrap();
    let as_run = Pipeline::load(std::path::Path::new("pipelines/fidelity-as-run.yaml")).unwrap();
    let profile = as_run.profile.as_ref().expect("the profile is recorded");
    assert_eq!(paper.methods.len(), as_run.methods.len());
    for (p, r) in paper.methods.iter().zip(&as_run.methods) {
        assert_eq!((&p.label, &p.kind), (&r.label, &r.kind));
        let set = profile.methods.get(&r.kind).expect("the profile covers every method kind of fidelity.yaml");
        for (k, v) in &r.params {
            match set.get(k) {
                Some(pv) => assert_eq!(v, pv, "{}: {k} from the profile", r.label),
                None => assert_eq!(p.params.get(k), Some(v), "{}: {k} unchanged", r.label),
            }
        }
        assert!(set.keys().all(|k| r.params.contains_key(k)));
    }
    // fidelity.yaml's own `gen_ratio: 2` and `babble_steps: 10000` give way to the profile's.
    let arl = as_run.methods.iter().find(|m| m.kind == "arl").unwrap();
    assert_eq!((arl.params["gen_ratio"].as_f64(), arl.params["babble_steps"].as_u64()), (Some(3.0), Some(15000)));
    assert_eq!(as_run.bench_params["po"].0["lost_sight_reward"], json!(0.0));
    assert!(paper.bench_params.get("po").is_none_or(|b| !b.0.contains_key("lost_sight_reward")));
}

/// The as-run profile's per-benchmark method values, protocol values and RP order reach the
/// stages: each benchmark's baselines get their script's learning rate and bootstrap, every
/// evaluation runs 10 episodes, every train and babble stage stores truncation as terminal;
/// the paper's pipeline has none of these keys.
#[test]
fn the_as_run_profile_reaches_each_benchmarks_stages_and_the_paper_pipeline_keeps_its_keys() {
    use arlpipe::protocol::StageKind;
    let fp = Fingerprints::default();
    let load = |f: &str| Pipeline::load(std::path::Path::new(f)).unwrap();
    let (paper, as_run) = (load("pipelines/fidelity.yaml"), load("pipelines/fidelity-as-run.yaml"));
    let g = Graph::build(&as_run, &default_registry(), &fp).unwrap();
    let params = |s: &arlpipe::pipeline::Stage| s.record.params.clone();
    let mut seen = std::collections::BTreeSet::new();
    for s in &g.stages {
        let p = params(s);
        match s.kind {
            StageKind::Eval => assert_eq!(p["episodes"], json!(10), "{}", s.run_id),
            StageKind::Train | StageKind::Babble => assert_eq!(p["truncation"], json!("terminal"), "{}", s.run_id),
            StageKind::Init | StageKind::Score | StageKind::Curve | StageKind::Reference => {}
        }
        if s.kind != StageKind::Train || p["method_kind"] != json!("ddqn") {
            continue;
        }
        let (bench, m) = (p["benchmark"].as_str().unwrap().to_string(), &p["method"]);
        let (lr, boot) = (m["lr"].as_f64().unwrap() as f32, m["bootstrap"].as_str().unwrap().to_string());
        let expected = match bench.as_str() {
            "lf" => (1e-3, "online"),
            "po" => (1e-4, "target"),
            _ => (1e-4, "online"),
        };
        assert_eq!((lr, boot.as_str()), expected, "{}", s.run_id);
        assert_eq!(m["hidden"], json!([128, 64]));
        if bench == "rp" {
            let colours = &p["bench"]["runner_colors"];
            assert_eq!(colours[1], json!([0.1f32 as f64, 0.1f32 as f64, 1.0]), "blue second");
            assert_eq!(p["bench"]["timeout_steps"], json!(30));
        }
        seen.insert(bench);
    }
    assert_eq!(seen.len(), 3, "ddqn trains on every benchmark: {seen:?}");
    let g = Graph::build(&paper, &default_registry(), &fp).unwrap();
    for s in &g.stages {
        let p = params(s);
        assert!(!p.contains_key("truncation"), "{}", s.run_id);
        assert!(p.get("method").is_none_or(|m| m.get("bootstrap").is_none()), "{}", s.run_id);
        assert!(p.get("bench").is_none_or(|b| b.get("timeout_steps").is_none()), "{}", s.run_id);
    }
}

#[test]
fn a_profile_with_a_bad_protocol_value_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    for (body, needle) in [("defaults: {truncation: sometimes}", "`defaults.truncation` = `sometimes`"), ("defaults: {eval_episodes: 0}", "`defaults.eval_episodes` = 0")] {
        std::fs::write(dir.path().join("p.yaml"), format!("about: a test\n{body}\n")).unwrap();
        let file = dir.path().join("t.yaml");
        let text = format!("{HEAD}profile: p.yaml\nmethods:\n  s:\n    kind: toy_sum\n");
        let err = Pipeline::parse(file.to_str().unwrap(), &text).unwrap_err().to_string();
        assert!(err.contains(":5:10:") && err.contains(needle), "{err}");
    }
    let text = "name: t\nbenchmarks: [toy]\nseeds: [1]\ndefaults: {tasks: 2, truncation: never}\nmethods:\n  s:\n    kind: toy_sum\n";
    let err = Pipeline::parse("t.yaml", text).unwrap_err().to_string();
    assert!(err.starts_with("t.yaml:4:") && err.contains("`defaults.truncation` = `never`") && err.contains("`terminal`"), "{err}");
}

#[test]
fn a_profile_that_would_flatten_a_grid_or_does_not_exist_is_an_error_with_its_line() {
    let text = format!("{HEAD}profile: as-run\nmethods:\n  a:\n    kind: arl\n    grid: {{gamma: [0.1, 0.8]}}\n");
    let err = Pipeline::parse("t.yaml", &text).unwrap_err().to_string();
    assert!(err.starts_with("t.yaml:8:5:") && err.contains("`gamma`") && err.contains("as-run"), "{err}");
    let err = Pipeline::parse("t.yaml", &format!("{HEAD}profile: as-ran\nmethods:\n  s:\n    kind: toy_sum\n")).unwrap_err().to_string();
    assert!(err.starts_with("t.yaml:5:10:") && err.contains("unknown profile `as-ran`") && err.contains("as-run"), "{err}");
}

/// A report that normalises by reference scores adds one `score` stage per benchmark, seed,
/// task and reference policy, and changes no other stage's key; without one there are none.
#[test]
fn normalised_reports_add_reference_score_stages_and_re_key_nothing() {
    use arlpipe::protocol::StageKind;
    let head = "name: t\nbenchmarks: [po]\nseeds: [1, 2]\ndefaults: {tasks: 2, task_steps: 50, eval_episodes: 2}\nmethods:\n  d:\n    kind: ddqn\n";
    let fp = Fingerprints::default();
    let plain = Graph::build(&Pipeline::parse("t.yaml", &format!("{head}reports:\n  - {{kind: summary_table}}\n")).unwrap(), &default_registry(), &fp).unwrap();
    let scored = Graph::build(
        &Pipeline::parse("t.yaml", &format!("{head}reports:\n  - {{kind: summary_table}}\n  - {{kind: aggregate_scores}}\n  - {{kind: performance_profile}}\n")).unwrap(),
        &default_registry(),
        &fp,
    )
    .unwrap();
    assert!(plain.scores.is_empty() && plain.stages.iter().all(|s| s.kind != StageKind::Score));
    // 2 seeds × 2 tasks × 2 policies, once however many reports need them
    assert_eq!(scored.scores.len(), 8);
    assert_eq!(scored.stages.len(), plain.stages.len() + 8);
    for s in &plain.stages {
        assert!(scored.index_of(&s.key).is_some(), "{} keeps its key", s.run_id);
    }
    let policies: std::collections::BTreeSet<&str> = scored.scores.iter().map(|s| s.policy.name()).collect();
    assert_eq!(policies.into_iter().collect::<Vec<_>>(), ["random", "scripted"]);
    assert!(scored.stages[scored.scores[0].stage].run_id.starts_with("po/seed1/reference/random/score1@"));
}

#[test]
fn a_normalised_report_with_one_seed_a_t_interval_or_no_reference_policies_is_an_error_with_its_line() {
    let text = |bench: &str, seeds: &str, report: &str| {
        format!("name: t\nbenchmarks: [{bench}]\nseeds: [{seeds}]\nmethods:\n  d:\n    kind: {}\nreports:\n  - {report}\n", if bench == "toy" { "toy_sum" } else { "ddqn" })
    };
    let err = Pipeline::parse("t.yaml", &text("po", "1", "{kind: performance_profile}")).unwrap_err().to_string();
    assert!(err.starts_with("t.yaml:8:5:") && err.contains("at least 2 seeds"), "{err}");
    let err = Pipeline::parse("t.yaml", &text("po", "1, 2", "{kind: aggregate_scores, interval: {method: t}}")).unwrap_err().to_string();
    assert!(err.starts_with("t.yaml:8:") && err.contains("stratified bootstrap"), "{err}");
    let p = Pipeline::parse("t.yaml", &text("toy", "1, 2", "{kind: aggregate_scores}")).unwrap();
    let err = Graph::build(&p, &default_registry(), &Fingerprints::default()).unwrap_err().to_string();
    assert!(err.starts_with("t.yaml:8:5:") && err.contains("benchmark `toy`"), "{err}");
}

/// FT and AUC are areas under the evaluations during training: without `defaults.eval_every`
/// they are an error at the report's line, before anything runs; an unknown metric lists the
/// ones there are.
#[test]
fn ft_and_auc_without_eval_every_and_an_unknown_metric_are_errors_with_their_line() {
    let text = |defaults: &str, metrics: &str| {
        format!("name: t\nbenchmarks: [po]\nseeds: [1, 2]\n{defaults}methods:\n  d:\n    kind: ddqn\nreports:\n  - {{kind: summary_table, metrics: [{metrics}]}}\n")
    };
    let err = Pipeline::parse("t.yaml", &text("", "P, FT")).unwrap_err().to_string();
    assert_eq!(err, "t.yaml:8:5: report `summary_table`: metric FT is an area under the evaluations during training: set `defaults.eval_every: K` (steps between evaluations)");
    let err = Pipeline::parse("t.yaml", &text("", "AUC")).unwrap_err().to_string();
    assert!(err.starts_with("t.yaml:8:5:") && err.contains("metric AUC is an area"), "{err}");
    let err = Pipeline::parse("t.yaml", &text("", "P, FTT")).unwrap_err().to_string();
    assert!(err.starts_with("t.yaml:8:") && err.contains("FTT") && err.contains("P, F, BWT, FWT, INT, FT, AUC"), "{err}");
    let err = Pipeline::parse("t.yaml", &text("defaults: {task_steps: 100, eval_every: 101}\n", "FT")).unwrap_err().to_string();
    assert!(err.starts_with("t.yaml:4:") && err.contains("must be a whole number in 1..=100"), "{err}");
    let p = Pipeline::parse("t.yaml", &text("defaults: {task_steps: 100, eval_every: 50}\n", "P, FT, AUC")).unwrap();
    assert_eq!(p.defaults.eval_every, Some(50));
}

#[test]
fn a_python_methods_entry_is_checked_where_it_is_written() {
    let err = |methods: &str| Pipeline::parse("t.yaml", &format!("{HEAD}methods:\n{methods}")).unwrap_err().to_string();
    assert_eq!(
        err("  q:\n    kind: python\n"),
        "t.yaml:7:11: method `q`: a method of kind python names its agent with `entry: FILE.py:Name` (a file beside the pipeline) or `entry: package.module:Name`"
    );
    assert_eq!(err("  q:\n    kind: toy_sum\n    entry: a.py:Agent\n"), "t.yaml:8:12: method `q`: `entry` is for methods of kind python; kind `toy_sum` is arlpipe's own");
    assert_eq!(err("  q:\n    kind: python\n    entry: a.py\n"), "t.yaml:8:12: method `q`: entry `a.py` is not `FILE.py:Name` or `package.module:Name`");
    assert!(
        err("  q:\n    kind: python\n    entry: a.py:A\n    params: {python: 3}\n").starts_with("t.yaml:9:22: method `q`: parameter `python` is the engine's own"),
        "a parameter may not take the engine's names"
    );
    assert!(err("  q:\n    kind: python\n    entry: a.py:A\n    grid: {entry: [1, 2]}\n").contains("grid axis `entry` is the engine's own"));
    let p = parse("  q:\n    kind: python\n    entry: agents/q.py:Agent\n    grid: {lr: [0.1, 0.2]}\n");
    assert!(p.methods.iter().all(|m| m.entry.as_ref().is_some_and(|(e, at)| e == "agents/q.py:Agent" && at.line == 8)));
    assert_eq!(p.python, None, "no `python:`: the interpreter is looked for only when the graph is built");
}
