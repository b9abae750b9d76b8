//! The stage DAG of a pipeline: for every benchmark × seed × method grid point the chain
//! `babble → init → train 1 → … → train N`, `eval(train n, task m)` for every m ≤ n, and
//! nothing else: reports are not stages (they are rendered from the cache after every run,
//! `pipeline::reports`). Stages with equal keys are one node, so grid points that agree on
//! benchmark, seed and babbling share those stages.
//!
//! **Run ids** name stages for people: `po/seed1/ddqn-er[M=1000]/train2@8cc1222c`. The part
//! before `@` names a configuration, so two pipelines of one cache that differ in anything
//! but code get different ids: the method's name carries its grid values (`[M=1000]`), and
//! a tag `~` + 6 hex digits ([`config_tag`]) when anything else of its run differs from the
//! defaults: benchmark parameters, method parameters outside the grid, babbling steps, task
//! steps, evaluation episodes (`po/seed1/ddqn-er~3fa2c1/train2`). Babbling stages carry the
//! tag of their benchmark parameters (`po/seed1/babble2000~9b0e41`). A run at the defaults
//! has no tag, so its ids read as before. The number of tasks and `eval_tasks` are not in
//! the tag: they add stages but change none.

use super::key::{Fingerprints, InputRef, KEY_FORMAT, KeyRecord, StageKey, StreamKey};
use crate::fingerprint::Component;
use super::registry::Registry;
use super::spec::{Loc, MethodPoint, Pipeline};
use super::PipelineError;
use crate::protocol::{BabbleParams, CurveParams, EvalParams, ReferenceParams, InitParams, Method, ParamMap, Place, ReferencePolicy, ScoreParams, StageKind, StageParams, StageRunner, TrainParams};
use crate::pybridge::{InterpreterSource, ProbeError, PythonRecord, PythonRuntime};
use serde_json::Value;
use std::collections::{BTreeMap, HashMap};

/// One node of the DAG.
#[derive(Debug, Clone)]
pub struct Stage {
    /// What it computes.
    pub kind: StageKind,
    /// Its key.
    pub key: StageKey,
    /// What it means: the seed of its random stream (see `key.rs`).
    pub stream: StreamKey,
    /// What the key was computed from (its `params` are what the runner receives).
    pub record: KeyRecord,
    /// Human-readable id: `toy/seed1/sum[lr=0.2]/train3@1a2b3c4d`.
    pub run_id: String,
    /// Its place without grid values (`train/toy/seed1/sum/3`), to find the closest cached
    /// stage when explaining a miss.
    pub slot: String,
    /// Indices of its input stages, in order.
    pub inputs: Vec<usize>,
    /// Index of its runner in the registry.
    pub runner: usize,
    /// The method kind of its chain (`None` for babble).
    pub method_kind: Option<String>,
    /// What its generator is seeded from: its `stream`, except for a `curve` stage, which
    /// replays its train stage's training and so draws the train stage's stream, and a
    /// reference run with evaluations during its training, which draws the stream of the
    /// same reference without them.
    pub rng_seed: StreamKey,
    /// Its outputs may differ between two runs of its key: a Python method's agent that does
    /// not claim `deterministic` computed it or one of its inputs.
    pub nondeterministic: bool,
}

/// One run of the protocol: a benchmark × seed × method grid point and its stages, for
/// gathering results into reports. (Stages are shared between chains where keys agree, so
/// a stage index may appear in several chains.)
#[derive(Debug, Clone)]
pub struct Chain {
    /// Benchmark name.
    pub benchmark: String,
    /// Seed.
    pub seed: u64,
    /// The method's name in the pipeline.
    pub method: String,
    /// This point's grid values alone.
    pub grid: ParamMap,
    /// The train stage of task n (1-based) at index n − 1.
    pub trains: Vec<usize>,
    /// (n, m, stage): the eval of task m after training task n (n = 0: of the initial agent,
    /// with `eval_initial`).
    pub evals: Vec<(usize, usize, usize)>,
    /// The init stage.
    pub init: usize,
    /// (n, stage): the curve of task n (`eval_every`), replaying the train stage of task n.
    pub curves: Vec<(usize, usize)>,
    /// (m, stage): task m ≥ 2 trained alone from the init (a report's metric INT).
    pub references: Vec<(usize, usize)>,
}

/// A reference policy's score of one task (a `score` stage), for normalised scores.
#[derive(Debug, Clone)]
pub struct ScoreRef {
    /// Benchmark name.
    pub benchmark: String,
    /// Seed.
    pub seed: u64,
    /// The task scored (1-based).
    pub task: usize,
    /// The policy.
    pub policy: ReferencePolicy,
    /// The stage.
    pub stage: usize,
}

/// A pipeline expanded into stages, inputs before the stages that read them.
#[derive(Debug, Clone)]
pub struct Graph {
    /// The pipeline's name.
    pub name: String,
    /// Every stage, in an order where inputs come first.
    pub stages: Vec<Stage>,
    /// Every protocol run of the pipeline, in benchmark, seed, method order.
    pub chains: Vec<Chain>,
    /// The reference scores a report normalises by (none unless a report needs them), in
    /// benchmark, seed, task, policy order.
    pub scores: Vec<ScoreRef>,
    /// The interpreter and folder of its Python methods (none without them): what the
    /// executors hand each stage beside its parameters (`pybridge::with_runtime`).
    pub python: Option<PythonRuntime>,
    by_key: HashMap<StageKey, usize>,
}

struct Builder<'a> {
    fp: &'a Fingerprints,
    graph: Graph,
}

/// A stage to add to the graph (the arguments of [`Builder::add`]).
struct NewStage {
    kind: StageKind,
    params: ParamMap,
    inputs: Vec<usize>,
    components: Vec<&'static Component>,
    /// The run id without its `@key` suffix.
    path: String,
    slot: String,
    runner: usize,
    method_kind: Option<String>,
    /// The stage whose random stream this one draws (a curve: its train stage).
    replays: Option<usize>,
    /// Draw the stream of the stage these parameters (kind and inputs as this one's) would
    /// make: a reference run that evaluates during its training (FT) trains as the reference
    /// without those evaluations (INT) does.
    seed_as: Option<ParamMap>,
}

impl Stage {
    /// Its class, `kind benchmark method-kind` (`-` for babble): the stages `accept` samples
    /// one of, and whose past durations estimate a run's remaining time.
    pub fn class(&self) -> String {
        class_of(&self.record)
    }
}

/// The class of the stage a key record describes (see [`Stage::class`]); a manifest's record
/// gives the same class as the stage it was computed for.
pub fn class_of(record: &KeyRecord) -> String {
    let text = |name: &str, none: &'static str| record.params.get(name).and_then(|v| v.as_str()).unwrap_or(none).to_string();
    format!("{} {} {}", record.kind, text("benchmark", "?"), text("method_kind", "-"))
}

impl Builder<'_> {
    /// Adds `s` unless a stage with its key exists; returns the stage's index either way.
    fn add(&mut self, s: NewStage) -> usize {
        let (code, crates) = self.fp.record_of(&s.components);
        let record = KeyRecord {
            format: KEY_FORMAT,
            kind: s.kind.name().to_string(),
            params: s.params,
            inputs: s
                .inputs
                .iter()
                .map(|&i| InputRef { kind: self.graph.stages[i].kind.name().to_string(), key: self.graph.stages[i].key.hex() })
                .collect(),
            code,
            crates,
        };
        let key = record.key();
        if let Some(&i) = self.graph.by_key.get(&key) {
            return i;
        }
        let input_streams: Vec<StreamKey> = s.inputs.iter().map(|&i| self.graph.stages[i].stream).collect();
        let stream = record.stream(&input_streams);
        let run_id = format!("{}@{}", s.path, key.short());
        let rng_seed = match (s.replays, s.seed_as) {
            (Some(j), _) => self.graph.stages[j].stream,
            (None, Some(params)) => KeyRecord { params, ..record.clone() }.stream(&input_streams),
            (None, None) => stream,
        };
        let claims_none = record.params.get("method").and_then(|m| m.get("python")).and_then(|p| p.get("deterministic")) == Some(&Value::Bool(false));
        let nondeterministic = claims_none || s.inputs.iter().any(|&j| self.graph.stages[j].nondeterministic);
        let i = self.graph.stages.len();
        self.graph.stages.push(Stage {
            kind: s.kind,
            key,
            stream,
            record,
            run_id,
            slot: s.slot,
            inputs: s.inputs,
            runner: s.runner,
            method_kind: s.method_kind,
            rng_seed,
            nondeterministic,
        });
        self.graph.by_key.insert(key, i);
        i
    }
}

fn spec_err(p: &Pipeline, at: Loc, message: String) -> PipelineError {
    super::position::spec_err(&p.file, at, message)
}

/// One benchmark of a pipeline, resolved by its runner: what every chain on it shares.
struct OnBenchmark<'a> {
    name: &'a str,
    /// The name its runner serves it under and keys its code by: `name`, or `gymnasium` for a
    /// benchmark of that kind.
    served: &'a str,
    /// Where the pipeline names it (errors of its runner point here).
    at: Loc,
    /// Its runner's index in the registry.
    runner: usize,
    /// Its resolved parameters, as the stages' `place` holds them.
    bench: Value,
    /// Its number of tasks.
    n_tasks: usize,
    /// The run-id tag of its babbling stages (the parameters that differ from the defaults).
    babble_tag: String,
    /// The parameters that differ from the benchmark's defaults.
    bench_dev: ParamMap,
}

/// One method grid point resolved on one benchmark: the parameters its stages hash, its
/// babbling steps (None: no babbling) and the tag of its run ids.
struct ResolvedMethod<'p> {
    point: &'p MethodPoint,
    params: Value,
    babble_steps: Option<usize>,
    tag: String,
}

/// Resolves benchmark `name` of `p` (written at `at`) through its runner, and checks that it
/// has the tasks the pipeline asks for.
fn resolve_benchmark<'a>(p: &Pipeline, registry: &Registry, name: &'a str, at: Loc, python: Option<&mut (PythonRuntime, InterpreterSource)>) -> Result<OnBenchmark<'a>, PipelineError> {
    let (mut raw_bench, params_at) = p.bench_params.get(name).cloned().unwrap_or((ParamMap::new(), at));
    let gym = crate::protocol::is_gymnasium(&raw_bench);
    let served: &'a str = if gym { crate::protocol::GYMNASIUM } else { name };
    let ri = registry.lookup(served).map_err(|m| spec_err(p, at, m))?;
    let runner = registry.get(ri);
    if gym {
        // the probe makes every task once: its record and shape are parameters
        let Some((rt, source)) = python else { return Err(spec_err(p, params_at, "no Python runtime for a gymnasium benchmark".into())) };
        let tasks = raw_bench.get("tasks").cloned().unwrap_or(Value::Null);
        if !tasks.is_array() {
            return Err(spec_err(p, params_at, format!("benchmark `{name}`: a benchmark of kind gymnasium lists its `tasks` ({{id, kwargs, wrappers}} each)")));
        }
        let probed = crate::pybridge::probe_env(rt, source, &tasks).map_err(|e| match e {
            ProbeError::Interpreter(m) => spec_err(p, p.python.as_ref().map(|(_, at)| *at).unwrap_or(params_at), format!("benchmark `{name}`: {m}")),
            ProbeError::Entry(m) => spec_err(p, params_at, format!("benchmark `{name}`: {m}")),
        })?;
        rt.worker = Some(probed.worker.clone());
        raw_bench.insert("python".into(), serde_json::to_value(&probed.record).map_err(|e| spec_err(p, params_at, e.to_string()))?);
        raw_bench.insert("obs_size".into(), Value::from(probed.obs_size));
        raw_bench.insert("n_actions".into(), Value::from(probed.n_actions));
        raw_bench.insert("caps".into(), Value::from(probed.caps.clone()));
    }
    let bench = runner.resolve_benchmark(served, &raw_bench).map_err(|e| spec_err(p, params_at, format!("benchmark `{name}`: {e}")))?;
    let n_tasks = runner.n_tasks(served, &bench).map_err(|e| spec_err(p, at, format!("benchmark `{name}`: {e}")))?;
    let d = &p.defaults;
    if d.tasks > n_tasks {
        return Err(spec_err(p, d.tasks_at, format!("`defaults.tasks` = {}, but benchmark `{name}` has tasks 1..={n_tasks}", d.tasks)));
    }
    let bench_dev = deviations(&bench, runner.resolve_benchmark(served, &ParamMap::new()).ok().as_ref(), &ParamMap::new());
    let babble_tag = config_tag(&config(&[("bench", object(bench_dev.clone()))]));
    Ok(OnBenchmark { name, served, at, runner: ri, bench: Value::Object(crate::protocol::to_json(&bench)), n_tasks, babble_tag, bench_dev })
}

/// Resolves grid point `mp` of `p` on benchmark `on` through its runner: errors point at
/// the parameter the runner refuses, when it refuses that one alone the same way, else at the
/// method.
fn resolve_method<'p>(p: &'p Pipeline, runner: &dyn StageRunner, on: &OnBenchmark<'_>, mp: &'p MethodPoint, probed: &BTreeMap<String, PythonRecord>) -> Result<ResolvedMethod<'p>, PipelineError> {
    let d = &p.defaults;
    let mut params = mp.params_on(on.name);
    // a Python method's entry and the probe's record of what it runs are parameters: the key
    // holds them, and its defaults (for the run id's tag) are the method without the agent's
    // own parameters
    let mut engine_own = ParamMap::new();
    if let (Some((entry, _)), Some(record)) = (&mp.entry, probed.get(&mp.method)) {
        engine_own.insert("entry".into(), Value::from(entry.clone()));
        engine_own.insert("python".into(), serde_json::to_value(record).map_err(|e| spec_err(p, mp.at, e.to_string()))?);
        params.extend(engine_own.clone());
    }
    let resolved = runner.resolve_method(&mp.kind, &params).map_err(|e| {
        let message = e.to_string();
        let culprit = params.iter().find(|(k, v)| {
            let alone: ParamMap = [((*k).clone(), (*v).clone())].into_iter().collect();
            runner.resolve_method(&mp.kind, &alone).is_err_and(|e| e.to_string() == message)
        });
        let at = culprit.and_then(|(k, _)| mp.param_at.get(k)).copied().unwrap_or(mp.at);
        spec_err(p, at, format!("method `{}` on benchmark `{}`: {message}", mp.label, on.name))
    })?;
    let mut steps = runner.babble_steps(&mp.kind, &resolved);
    if steps.is_some() && !params.contains_key("babble_steps") {
        steps = d.babble_steps.or(steps);
    }
    let defaults = runner.resolve_method(&mp.kind, &engine_own).ok();
    let default_steps = defaults.as_ref().and_then(|m| runner.babble_steps(&mp.kind, m));
    let differs = |v: usize, default: usize| (v != default).then(|| Value::from(v as u64));
    let tag = config_tag(&config(&[
        ("bench", object(on.bench_dev.clone())),
        ("method", object(deviations(&resolved, defaults.as_ref(), &mp.grid))),
        ("babble_steps", if steps == default_steps { None } else { steps.map(|s| Value::from(s as u64)) }),
        ("task_steps", differs(d.task_steps, super::spec::DEFAULT_TASK_STEPS)),
        ("eval_episodes", differs(d.eval_episodes, super::spec::DEFAULT_EVAL_EPISODES)),
        ("truncation", (!d.truncation.is_default()).then(|| Value::from("terminal"))),
    ]));
    Ok(ResolvedMethod { point: mp, params: Value::Object(crate::protocol::to_json(&resolved)), babble_steps: steps, tag })
}

impl Builder<'_> {
    /// Adds the chain of method `m` on benchmark `on` with `seed`: its babbling (where the
    /// method babbles), init, a train stage per task and the evaluations after each.
    fn add_chain(&mut self, p: &Pipeline, runner: &dyn StageRunner, on: &OnBenchmark<'_>, seed: u64, m: &ResolvedMethod<'_>) -> Result<(), PipelineError> {
        let (d, mp, bench_name, ri) = (&p.defaults, m.point, on.name, on.runner);
        let components = |kind: StageKind, method_kind: Option<&str>| {
            runner.components(kind, on.served, method_kind).map_err(|e| spec_err(p, on.at, format!("benchmark `{bench_name}`: {e}")))
        };
        let base = format!("{bench_name}/seed{seed}");
        let place = Place { benchmark: bench_name.to_string(), bench: on.bench.clone(), seed };
        let mut inputs = Vec::new();
        if let Some(steps) = m.babble_steps {
            let params = StageParams::Babble(BabbleParams { place: place.clone(), steps, truncation: d.truncation }).to_map();
            inputs.push(self.add(NewStage {
                kind: StageKind::Babble,
                params,
                inputs: vec![],
                components: components(StageKind::Babble, None)?,
                path: format!("{base}/babble{steps}{}", on.babble_tag),
                slot: format!("babble/{bench_name}/{seed}"),
                runner: ri,
                method_kind: None,
                replays: None,
                seed_as: None,
            }));
        }
        let mk = Some(mp.kind.clone());
        let chain = format!("{base}/{}{}", mp.label, m.tag);
        let method = Method { method_kind: mp.kind.clone(), method: m.params.clone() };
        let mut parent = self.add(NewStage {
            kind: StageKind::Init,
            params: StageParams::Init(InitParams { place: place.clone(), method: method.clone() }).to_map(),
            inputs,
            components: components(StageKind::Init, Some(&mp.kind))?,
            path: format!("{chain}/init"),
            slot: format!("init/{bench_name}/{seed}/{}", mp.method),
            runner: ri,
            method_kind: mk.clone(),
            replays: None,
            seed_as: None,
        });
        let mut chain_record = Chain {
            benchmark: bench_name.to_string(),
            seed,
            method: mp.method.clone(),
            grid: mp.grid.clone(),
            trains: Vec::new(),
            evals: Vec::new(),
            init: parent,
            curves: Vec::new(),
            references: Vec::new(),
        };
        // Reference runs: tasks 2..=N alone from the init (task 1 alone is the chain's own).
        if p.reports.iter().any(|r| r.render.needs_reference_runs()) {
            let code = components(StageKind::Reference, Some(&mp.kind))?;
            // FT's areas need the reference's own curve; INT alone keeps the references' keys
            let every = p.reports.iter().any(|r| r.render.metrics().iter().any(|m| m == "FT")).then_some(d.eval_every).flatten();
            for task in 2..=d.tasks {
                let reference = ReferenceParams {
                    place: place.clone(),
                    method: method.clone(),
                    task,
                    task_steps: d.task_steps,
                    truncation: d.truncation,
                    episodes: d.eval_episodes,
                    every,
                };
                // with evaluations during its training, it trains as the one without them
                let seed_as = every.map(|_| StageParams::Reference(ReferenceParams { every: None, ..reference.clone() }).to_map());
                let params = StageParams::Reference(reference).to_map();
                let r = self.add(NewStage {
                    kind: StageKind::Reference,
                    params,
                    inputs: vec![parent],
                    components: code.clone(),
                    path: match every {
                        None => format!("{chain}/reference{task}"),
                        Some(k) => format!("{chain}/reference{task}/curve{k}"),
                    },
                    slot: format!("reference/{bench_name}/{seed}/{}/{task}", mp.method),
                    runner: ri,
                    method_kind: mk.clone(),
                    replays: None,
                    seed_as,
                });
                chain_record.references.push((task, r));
            }
        }
        let train_code = components(StageKind::Train, Some(&mp.kind))?;
        let eval_code = components(StageKind::Eval, Some(&mp.kind))?;
        // The eval of task `e_task` by the agent of stage `agent` (`after`: the task it was
        // trained on last, 0 for the initial agent; `at`: its run id's folder).
        let eval_stage = |e_task: usize, agent: usize, after: usize, at: &str| NewStage {
            kind: StageKind::Eval,
            params: StageParams::Eval(EvalParams { place: place.clone(), task: e_task, episodes: d.eval_episodes }).to_map(),
            inputs: vec![agent],
            components: eval_code.clone(),
            path: format!("{chain}/{at}/eval{e_task}"),
            slot: format!("eval/{bench_name}/{seed}/{}/{after}/{e_task}", mp.method),
            runner: ri,
            method_kind: mk.clone(),
            replays: None,
            seed_as: None,
        };
        // The column n = 0: the initial agent on every task (`eval_initial`).
        if d.eval_initial {
            for e_task in 1..=on.n_tasks {
                let e = self.add(eval_stage(e_task, parent, 0, "init"));
                chain_record.evals.push((0, e_task, e));
            }
        }
        for task in 1..=d.tasks {
            let train =
                TrainParams { place: place.clone(), method: method.clone(), task, tasks: on.n_tasks, task_steps: d.task_steps, truncation: d.truncation };
            let params = StageParams::Train(train.clone()).to_map();
            let before = parent;
            parent = self.add(NewStage {
                kind: StageKind::Train,
                params,
                inputs: vec![parent],
                components: train_code.clone(),
                path: format!("{chain}/train{task}"),
                slot: format!("train/{bench_name}/{seed}/{}/{task}", mp.method),
                runner: ri,
                method_kind: mk.clone(),
                replays: None,
                seed_as: None,
            });
            chain_record.trains.push(parent);
            if let Some(every) = d.eval_every {
                let curve = CurveParams::of(train, every, d.eval_episodes, if d.eval_all_tasks { on.n_tasks } else { task });
                let c = self.add(NewStage {
                    kind: StageKind::Curve,
                    params: StageParams::Curve(curve).to_map(),
                    inputs: vec![before],
                    components: components(StageKind::Curve, Some(&mp.kind))?,
                    path: format!("{chain}/train{task}/curve{every}"),
                    slot: format!("curve/{bench_name}/{seed}/{}/{task}", mp.method),
                    runner: ri,
                    method_kind: mk.clone(),
                    replays: Some(parent),
                    seed_as: None,
                });
                chain_record.curves.push((task, c));
            }
            let evaluated = if d.eval_all_tasks { on.n_tasks } else { task };
            for e_task in 1..=evaluated {
                let e = self.add(eval_stage(e_task, parent, task, &format!("train{task}")));
                chain_record.evals.push((task, e_task, e));
            }
        }
        self.graph.chains.push(chain_record);
        Ok(())
    }
}

impl Builder<'_> {
    /// Adds the reference scores of benchmark `on` with `seed`: the random policy and the
    /// scripted controller on every task the pipeline trains, as many episodes as an
    /// evaluation (report `r` needs them; its place is where a benchmark without reference
    /// policies is named as the problem).
    fn add_scores(&mut self, p: &Pipeline, runner: &dyn StageRunner, on: &OnBenchmark<'_>, seed: u64, r: &super::spec::ReportSpec) -> Result<(), PipelineError> {
        let code = runner.components(StageKind::Score, on.served, None).map_err(|e| {
            spec_err(p, r.at, format!("report `{}` normalises by reference scores, which benchmark `{}` cannot give: {e}", r.name, on.name))
        })?;
        let place = Place { benchmark: on.name.to_string(), bench: on.bench.clone(), seed };
        for task in 1..=p.defaults.tasks {
            for policy in ReferencePolicy::ALL {
                let params = StageParams::Score(ScoreParams { place: place.clone(), policy, task, episodes: p.defaults.eval_episodes }).to_map();
                let stage = self.add(NewStage {
                    kind: StageKind::Score,
                    params,
                    inputs: vec![],
                    components: code.clone(),
                    path: format!("{}/seed{seed}/reference{}/{}/score{task}", on.name, on.babble_tag, policy.name()),
                    slot: format!("score/{}/{seed}/{}/{task}", on.name, policy.name()),
                    runner: on.runner,
                    method_kind: None,
                    replays: None,
                    seed_as: None,
                });
                self.graph.scores.push(ScoreRef { benchmark: on.name.to_string(), seed, task, policy, stage });
            }
        }
        Ok(())
    }
}

/// The interpreter of `p`'s Python methods and, per method, the probe's record of what its
/// stages run (one probe per method, shared by its grid points and benchmarks). A missing
/// interpreter is an error at `python:` (or at the first Python method), a wrong entry one at
/// its `entry:`. None and empty for a pipeline without Python methods: no interpreter is
/// looked for.
fn probe_python_methods(p: &Pipeline, python: Option<&mut (PythonRuntime, InterpreterSource)>) -> Result<BTreeMap<String, PythonRecord>, PipelineError> {
    let mut probed = BTreeMap::new();
    let Some(first) = p.methods.iter().find(|m| m.entry.is_some()) else { return Ok(probed) };
    let Some((rt, source)) = python else { return Err(spec_err(p, first.at, "no Python runtime for a Python method".into())) };
    for mp in &p.methods {
        let Some((entry, entry_at)) = &mp.entry else { continue };
        if probed.contains_key(&mp.method) {
            continue;
        }
        let (record, worker) = crate::pybridge::probe(rt, source, entry).map_err(|e| match e {
            ProbeError::Interpreter(m) => spec_err(p, p.python.as_ref().map(|(_, at)| *at).unwrap_or(first.at), format!("method `{}`: {m}", mp.method)),
            ProbeError::Entry(m) => spec_err(p, *entry_at, format!("method `{}`: {m}", mp.method)),
        })?;
        rt.worker = Some(worker);
        probed.insert(mp.method.clone(), record);
    }
    Ok(probed)
}

impl Graph {
    /// Expands `p` into its stages, resolving every benchmark and method through the
    /// registry's runners (errors point at the pipeline line that names them).
    pub fn build(p: &Pipeline, registry: &Registry, fp: &Fingerprints) -> Result<Graph, PipelineError> {
        // an interpreter is looked for only where something runs in Python
        let needs_python = p.methods.iter().any(|m| m.entry.is_some()) || p.bench_params.values().any(|(b, _)| crate::protocol::is_gymnasium(b));
        let mut python = needs_python.then(|| PythonRuntime::find(p.python.as_ref().map(|(s, _)| s.as_str()), &p.root));
        let probed = probe_python_methods(p, python.as_mut())?;
        let mut benchmarks = Vec::new();
        for (bench_name, bench_at) in &p.benchmarks {
            benchmarks.push(resolve_benchmark(p, registry, bench_name, *bench_at, python.as_mut())?);
        }
        let graph = Graph { name: p.name.clone(), stages: Vec::new(), chains: Vec::new(), scores: Vec::new(), python: python.map(|(rt, _)| rt), by_key: HashMap::new() };
        let mut b = Builder { fp, graph };
        let scored = p.reports.iter().find(|r| r.render.needs_reference_scores());
        for on in &benchmarks {
            let runner = registry.get(on.runner);
            let methods = p.methods.iter().map(|mp| resolve_method(p, runner, on, mp, &probed)).collect::<Result<Vec<_>, _>>()?;
            for &seed in &p.seeds {
                for m in &methods {
                    b.add_chain(p, runner, on, seed, m)?;
                }
                if let Some(r) = scored {
                    b.add_scores(p, runner, on, seed, r)?;
                }
            }
        }
        Ok(b.graph)
    }

    /// The stage of `key`, if it is part of this graph.
    pub fn index_of(&self, key: &StageKey) -> Option<usize> {
        self.by_key.get(key).copied()
    }

    /// Stages matching `pattern`: a key prefix (≥ 4 hex digits), a run id with or without its
    /// `@hash` suffix, or a glob over run ids (`*` any text, `?` one character).
    pub fn find(&self, pattern: &str) -> Vec<usize> {
        (0..self.stages.len()).filter(|&i| matches_stage(pattern, &self.stages[i].key.hex(), &self.stages[i].run_id)).collect()
    }

    /// The stages matching any of `patterns` (see [`Graph::find`]); a pattern that matches
    /// none is an error naming `flag`, the option it came from.
    pub fn select(&self, patterns: &[String], flag: &str) -> Result<std::collections::BTreeSet<usize>, PipelineError> {
        let mut out = std::collections::BTreeSet::new();
        for pattern in patterns {
            let found = self.find(pattern);
            if found.is_empty() {
                return Err(PipelineError::NoSuchStage(format!("{flag} `{pattern}` matches no stage of pipeline `{}`", self.name)));
            }
            out.extend(found);
        }
        Ok(out)
    }

    /// `stages` with every stage they read, transitively (what `run --only` computes).
    pub fn with_inputs(&self, mut stages: std::collections::BTreeSet<usize>) -> std::collections::BTreeSet<usize> {
        let mut stack: Vec<usize> = stages.iter().copied().collect();
        while let Some(i) = stack.pop() {
            for &j in &self.stages[i].inputs {
                if stages.insert(j) {
                    stack.push(j);
                }
            }
        }
        stages
    }

    /// For every stage, the stages that read it.
    pub fn dependents(&self) -> Vec<Vec<usize>> {
        let mut out = vec![Vec::new(); self.stages.len()];
        for (i, s) in self.stages.iter().enumerate() {
            for &j in &s.inputs {
                out[j].push(i);
            }
        }
        out
    }
}

/// The entries of `resolved` that differ from `defaults` (every entry when the defaults are
/// unknown), leaving out the names in `skip` (grid axes, which the run id shows itself).
fn deviations(resolved: &ParamMap, defaults: Option<&ParamMap>, skip: &ParamMap) -> ParamMap {
    resolved
        .iter()
        .filter(|(k, v)| !skip.contains_key(*k) && defaults.and_then(|d| d.get(*k)) != Some(*v))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect()
}

/// `map` as a JSON object, `None` when empty.
fn object(map: ParamMap) -> Option<Value> {
    (!map.is_empty()).then(|| Value::Object(crate::protocol::to_json(&map)))
}

/// The present parts of a configuration, by name.
fn config(parts: &[(&str, Option<Value>)]) -> ParamMap {
    parts.iter().filter_map(|(k, v)| v.clone().map(|v| (k.to_string(), v))).collect()
}

/// The run-id tag of a configuration given as its settings that differ from the defaults:
/// empty when there are none, else `~` and the first 6 hex digits of blake3 over their
/// canonical JSON (object keys sorted, numbers as written by `serde_json`). It only tells
/// configurations apart in names; keys are computed from the full record.
pub fn config_tag(non_default: &ParamMap) -> String {
    if non_default.is_empty() {
        return String::new();
    }
    let text = serde_json::to_string(non_default).unwrap_or_default();
    format!("~{}", &blake3::hash(text.as_bytes()).to_hex()[..6])
}

/// Whether `pattern` names the stage of key `key_hex` and run id `run_id`: a key prefix of
/// at least 4 hex digits, or a run id (see [`matches_run_id`]). `Graph::find` and
/// `arlpipe show` (over the cache) both match with it.
pub fn matches_stage(pattern: &str, key_hex: &str, run_id: &str) -> bool {
    let is_hex = pattern.len() >= 4 && pattern.chars().all(|c| c.is_ascii_hexdigit());
    (is_hex && key_hex.starts_with(&pattern.to_ascii_lowercase())) || matches_run_id(pattern, run_id)
}

/// Whether `pattern` names `run_id`: exactly, without the `@hash` suffix, without its
/// configuration tags (`~3fa2c1`, see [`config_tag`]), or as a glob over any of these. So
/// within one pipeline nobody has to type a tag; over a whole cache, `po/seed1/arl/init`
/// names the `arl` init of every configuration there, and the tag picks one.
pub fn matches_run_id(pattern: &str, run_id: &str) -> bool {
    let base = run_id.split('@').next().unwrap_or(run_id);
    let plain = plain_run_id(run_id);
    if pattern == run_id || pattern == base || pattern == plain {
        return true;
    }
    (pattern.contains('*') || pattern.contains('?'))
        && [run_id, base, plain.as_str()].iter().any(|id| glob(pattern.as_bytes(), id.as_bytes()))
}

/// A run id without its `@key` and its configuration tags: `po/seed1/arl~3fa2c1/init@ab12cd34`
/// → `po/seed1/arl/init` (what names the stage within one pipeline).
pub fn plain_run_id(id: &str) -> String {
    let id = id.split('@').next().unwrap_or(id);
    let untag = |seg: &str| match seg.rsplit_once('~') {
        Some((head, tag)) if tag.len() == 6 && tag.bytes().all(|b| b.is_ascii_hexdigit()) => head.to_string(),
        _ => seg.to_string(),
    };
    id.split('/').map(untag).collect::<Vec<_>>().join("/")
}

fn glob(p: &[u8], s: &[u8]) -> bool {
    // Iterative wildcard matching with backtracking to the last `*`.
    let (mut pi, mut si, mut star, mut mark) = (0, 0, None, 0);
    while si < s.len() {
        if pi < p.len() && (p[pi] == b'?' || p[pi] == s[si]) {
            pi += 1;
            si += 1;
        } else if pi < p.len() && p[pi] == b'*' {
            star = Some(pi);
            mark = si;
            pi += 1;
        } else if let Some(st) = star {
            pi = st + 1;
            mark += 1;
            si = mark;
        } else {
            return false;
        }
    }
    while pi < p.len() && p[pi] == b'*' {
        pi += 1;
    }
    pi == p.len()
}


#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glob_matches_like_a_shell() {
        assert!(glob(b"toy/*/train2*", b"toy/seed1/sum/train2@abcd"));
        assert!(!glob(b"toy/*/train3*", b"toy/seed1/sum/train2@abcd"));
        assert!(glob(b"t?y*", b"toy"));
        assert!(matches_run_id("toy/seed1/babble16", "toy/seed1/babble16@0123abcd"));
        assert!(matches_run_id("toy/*/train2", "toy/seed1/sum/train2@0123abcd"));
        assert!(!matches_run_id("toy/*/train2", "toy/seed1/sum/train2/eval1@0123abcd"));
    }

    #[test]
    fn run_ids_match_with_or_without_their_configuration_tags() {
        let id = "po/seed1/ddqn-er[M=1000]~3fa2c1/train2@0123abcd";
        for pattern in ["po/seed1/ddqn-er[M=1000]/train2", "po/seed1/ddqn-er[M=1000]~3fa2c1/train2", "po/*/ddqn-er*/train2", "po/seed1/*/train2"] {
            assert!(matches_run_id(pattern, id), "{pattern}");
        }
        assert!(!matches_run_id("po/seed1/ddqn-er[M=1000]~000000/train2", id), "another configuration's tag");
        assert_eq!(plain_run_id("po/seed1/babble2000~9b0e41@0123abcd"), "po/seed1/babble2000");
        assert_eq!(plain_run_id("po/seed1/my~name/init"), "po/seed1/my~name/init", "a `~` in a method name is no tag");
        assert_eq!(config_tag(&ParamMap::new()), "", "defaults: no tag");
        let m: ParamMap = [("method".to_string(), serde_json::json!({"M": 2000}))].into_iter().collect();
        let n: ParamMap = [("method".to_string(), serde_json::json!({"M": 5001}))].into_iter().collect();
        assert!(config_tag(&m).starts_with('~') && config_tag(&m).len() == 7);
        assert_ne!(config_tag(&m), config_tag(&n));
    }
}
