//! What a stage is expected to take: a model of its work, fitted to the stages that ran.
//!
//! A stage's **work** is a number computed from its parameters alone ([`work`]), in units
//! that its time is close to proportional to:
//!
//! | stage | work |
//! |---|---|
//! | `babble` | env steps (`steps`) |
//! | `eval`, `score` | env steps at most: `episodes` × the benchmark's episode cap (LF, PO 30; RP 80) |
//! | `init` of `arl` | K · D · (babbling SGD steps · batch + babbled steps): the GMM's products |
//! | `init` of the DQN kinds | 1 (a fixed stage) |
//! | `train` of `arl` | K · D · (4 · task_steps + sleeps · sleep_max_steps · batch · (1 + gen_ratio)) |
//! | `train` of `dqn`, `ddqn`, `sft` | task_steps · P · (rows + 1): P the network's weights (D → hidden → actions), rows the minibatch (1 for `replay: none`) |
//! | `curve` | until a curve of its class is measured: its train stage's estimate plus ⌈task_steps / every⌉ · evaluated eval stages' |
//! | `reference` | until one of its class is measured: a train stage's estimate of its task plus its evaluations (⌈task_steps / every⌉ + 1 with `every`, else 1) |
//! | anything else (`toy`) | `task_steps`, `steps` or `episodes`, else 1 |
//!
//! D is the length of an observation (PO, RP: obs_size² · 3; LF: 12 · camera_size · 3). The
//! learners' products are most of a paper stage's time (docs/results/paper-main-bar/costs.md:
//! 55-77 % of the yardstick in every train and init class), so a work that counts them
//! carries a measured rate to other sizes, parameters and benchmarks.
//!
//! The **rate** of a class (`kind benchmark method-kind`, e.g. `train po arl`) is fitted from
//! its measured stages: seconds = a + b · work, least squares where the stages have at least
//! two sizes (a and b ≥ 0, else through the origin), b = Σ seconds / Σ work where they have
//! one. The seconds are each stage's time on a CPU where recorded (its wall time includes
//! whatever else shared the cores), else its wall time. A stage is then:
//! - [`Basis::Measured`]: its class has stages of its own size;
//! - [`Basis::Scaled`]: its class was measured at other sizes: extrapolated;
//! - [`Basis::OtherBenchmark`]: only the same kind and method kind on another benchmark were
//!   measured (their rate per unit of work, pooled), or its class only at sizes more than 8×
//!   from its own while another benchmark has a stage within 8× of it: then the fit over
//!   every size of the kind and method kind (a small stage's fixed part, read as rate by a
//!   one-size fit, made `paper-main`'s LF stages 3× too long from `refactor-check`'s);
//! - [`Basis::Unmeasured`]: nothing of its kind and method kind ran: its kind's mean, or
//!   any stage's, or 1 s: a guess, and `plan` says so.
//!
//! A multiplier for stages that use several threads belongs here too: the model's seconds
//! are one core's.

use super::super::graph::{Graph, class_of};
use super::super::key::KeyRecord;
use serde_json::Value;
use std::collections::BTreeMap;

/// How an estimate was come by (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub enum Basis {
    /// Stages of the same class and size ran.
    Measured,
    /// Stages of the same class ran at other sizes; `ratio` is this stage's work over theirs
    /// (their mean).
    Scaled {
        /// This stage's work over the measured stages' mean work.
        ratio: f64,
    },
    /// Only the same kind and method kind ran, on other benchmarks.
    OtherBenchmark,
    /// Nothing of the same kind and method kind ran.
    Unmeasured,
}

impl Basis {
    /// `measured`, `extrapolated ×R`, `other benchmark` or `never measured`.
    pub fn label(&self) -> String {
        match self {
            Basis::Measured => "measured".into(),
            Basis::Scaled { ratio } => format!("extrapolated ×{ratio:.2}"),
            Basis::OtherBenchmark => "other benchmark".into(),
            Basis::Unmeasured => "never measured".into(),
        }
    }
}

/// One stage's expected seconds and their basis.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Expected seconds on one idle core.
    pub seconds: f64,
    /// Where they come from.
    pub basis: Basis,
}

/// The measured stages of one group: (work, seconds on a CPU).
#[derive(Debug, Clone, Default)]
struct Samples {
    points: Vec<(f64, f64)>,
}

impl Samples {
    /// (a, b) of seconds = a + b · work.
    fn fit(&self) -> (f64, f64) {
        let n = self.points.len() as f64;
        let (su, ss) = self.points.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        let proportional = (0.0, if su > 0.0 { ss / su } else { 0.0 });
        let (mu, ms) = (su / n, ss / n);
        let var: f64 = self.points.iter().map(|p| (p.0 - mu).powi(2)).sum();
        if var <= 1e-12 * mu * mu * n || self.points.len() < 2 {
            return proportional;
        }
        let b = self.points.iter().map(|p| (p.0 - mu) * (p.1 - ms)).sum::<f64>() / var;
        let a = ms - b * mu;
        if a < 0.0 || b < 0.0 { proportional } else { (a, b) }
    }

    fn mean_work(&self) -> f64 {
        self.points.iter().map(|p| p.0).sum::<f64>() / self.points.len().max(1) as f64
    }

    fn mean_seconds(&self) -> f64 {
        self.points.iter().map(|p| p.1).sum::<f64>() / self.points.len().max(1) as f64
    }

    /// Seconds of a stage of `work`.
    fn predict(&self, work: f64) -> f64 {
        let (a, b) = self.fit();
        if b == 0.0 { self.mean_seconds() } else { a + b * work }
    }

    fn has_size(&self, work: f64) -> bool {
        self.points.iter().any(|p| (p.0 - work).abs() <= 1e-6 * work.abs().max(1.0))
    }
}

/// The measured stages, by class, by kind and method kind on any benchmark, and by kind, with
/// the wall and CPU seconds they took in all (for the load they ran under).
#[derive(Debug, Clone, Default)]
pub struct Model {
    by: BTreeMap<String, Samples>,
    wall: f64,
    cpu: f64,
}

/// The group names of a record: its class, the same kind and method kind on any benchmark,
/// and its kind.
fn groups(record: &KeyRecord) -> [String; 3] {
    [class_of(record), any_benchmark_group(record), record.kind.clone()]
}

/// The group of a record's kind and method kind on any benchmark (`train * arl`).
pub(super) fn any_benchmark_group(record: &KeyRecord) -> String {
    let method = record.params.get("method_kind").and_then(Value::as_str).unwrap_or("-");
    format!("{} * {method}", record.kind)
}

impl Model {
    /// Records a stage of `record` that took `wall` seconds, `cpu` of them on a CPU (where
    /// recorded).
    pub fn add(&mut self, record: &KeyRecord, wall: f64, cpu: Option<f64>) {
        let secs = cpu.unwrap_or(wall);
        let w = work(record);
        for g in groups(record) {
            self.by.entry(g).or_default().points.push((w, secs));
        }
        self.wall += wall;
        self.cpu += secs;
    }

    /// Number of measured stages of `record`'s class.
    pub fn measured_in_class(&self, record: &KeyRecord) -> usize {
        self.by.get(&class_of(record)).map_or(0, |s| s.points.len())
    }

    /// Has any stage of this kind (`train`, `eval`, …) been measured?
    pub fn knows_kind(&self, kind: &str) -> bool {
        self.by.contains_key(kind)
    }

    /// Has anything been measured?
    pub fn is_empty(&self) -> bool {
        self.by.is_empty()
    }

    /// The measured stages' wall time over their time on a CPU (1 where nothing was
    /// measured): how much slower than on idle cores they ran.
    pub fn load(&self) -> f64 {
        if self.cpu > 0.0 { (self.wall / self.cpu).max(1.0) } else { 1.0 }
    }

    /// What a stage of `record` is expected to take on one idle core.
    pub fn estimate(&self, record: &KeyRecord) -> Estimate {
        if matches!(record.kind.as_str(), "curve" | "reference") && !self.by.contains_key(&class_of(record)) {
            return self.curve_estimate(record);
        }
        let [class, any_bench, kind] = groups(record);
        let w = work(record);
        if let Some(s) = self.by.get(&class) {
            if s.has_size(w) {
                let same: Vec<f64> = s.points.iter().filter(|p| (p.0 - w).abs() <= 1e-6 * w.abs().max(1.0)).map(|p| p.1).collect();
                return Estimate { seconds: same.iter().sum::<f64>() / same.len() as f64, basis: Basis::Measured };
            }
            let ratio = w / s.mean_work().max(f64::MIN_POSITIVE);
            // A class measured only far from this size (the quickstart's or a test's small
            // stages, whose fixed part a one-size fit reads as rate) extrapolates worse than
            // the same kind and method kind measured near it on another benchmark: their fit
            // over every size, which holds this class's points too.
            if let Some(near) = self.by.get(&any_bench).filter(|g| far(ratio) && g.points.iter().any(|p| !far(w / p.0.max(f64::MIN_POSITIVE)))) {
                return Estimate { seconds: near.predict(w), basis: Basis::OtherBenchmark };
            }
            return Estimate { seconds: s.predict(w), basis: Basis::Scaled { ratio } };
        }
        if let Some(s) = self.by.get(&any_bench) {
            return Estimate { seconds: s.predict(w), basis: Basis::OtherBenchmark };
        }
        let seconds = match self.by.get(&kind) {
            Some(s) => s.mean_seconds(),
            None => {
                // any stage's mean, over the kind groups (which hold every stage once)
                let (t, n) = self.by.iter().filter(|(k, _)| !k.contains(' ')).fold((0.0, 0), |a, (_, s)| (a.0 + s.points.iter().map(|p| p.1).sum::<f64>(), a.1 + s.points.len()));
                if n > 0 { t / n as f64 } else { 1.0 }
            }
        };
        Estimate { seconds, basis: Basis::Unmeasured }
    }

    /// A curve or reference stage none of its class has been measured for: the training of
    /// one task it runs, as a train stage's, plus its evaluations (one eval stage's worth per
    /// task evaluated, every `every` steps and at the end; a reference evaluates its one task,
    /// and once more after training), each as measured.
    fn curve_estimate(&self, record: &KeyRecord) -> Estimate {
        let num = |k: &str| record.params.get(k).and_then(Value::as_u64).unwrap_or(1).max(1);
        let steps = num("task_steps");
        // a reference without `every` evaluates once, at the end
        let every = record.params.get("every").and_then(Value::as_u64).unwrap_or(steps).max(1);
        let evaluated = num("evaluated");
        let mut train = record.clone();
        train.kind = "train".into();
        for k in ["every", "episodes", "evaluated"] {
            train.params.remove(k);
        }
        let mut eval = record.clone();
        eval.kind = "eval".into();
        eval.params.retain(|k, _| matches!(k.as_str(), "benchmark" | "bench" | "seed" | "task" | "episodes"));
        let points = steps.div_ceil(every) * evaluated + u64::from(record.kind == "reference" && record.params.contains_key("every"));
        let t = self.estimate(&train);
        Estimate { seconds: t.seconds + points as f64 * self.estimate(&eval).seconds, basis: t.basis }
    }

    /// [`Model::estimate`] of stage `i` of `graph`.
    pub fn estimate_stage(&self, graph: &Graph, i: usize) -> Estimate {
        self.estimate(&graph.stages[i].record)
    }
}

/// Whether a work ratio is too far from 1 for a fit to carry (8× either way).
fn far(ratio: f64) -> bool {
    !(1.0 / 8.0..=8.0).contains(&ratio)
}

fn num(v: Option<&Value>) -> Option<f64> {
    v.and_then(Value::as_f64)
}

/// The length of an observation of the benchmark a stage's params name, from its resolved
/// parameters (`None` for other benchmarks, such as `toy`).
fn obs_len(params: &crate::protocol::ParamMap) -> Option<f64> {
    let bench = params.get("bench")?;
    let field = |name: &str| num(bench.get(name));
    match params.get("benchmark").and_then(Value::as_str)? {
        "po" | "rp" => field("obs_size").map(|s| s * s * 3.0),
        "lf" => field("camera_size").map(|w| 12.0 * w * 3.0),
        _ => None,
    }
}

/// The number of discrete actions of a benchmark.
fn n_actions(params: &crate::protocol::ParamMap) -> f64 {
    let name = params.get("benchmark").and_then(Value::as_str).unwrap_or("");
    name.parse::<crate::bench::BenchmarkId>().map_or(4.0, |b| b.n_actions() as f64)
}

/// The work of a stage (see the module doc's table), from its key record.
pub fn work(record: &KeyRecord) -> f64 {
    let p = &record.params;
    let method = p.get("method").cloned().unwrap_or(Value::Null);
    let m = |name: &str| num(method.get(name));
    let kind = p.get("method_kind").and_then(Value::as_str).unwrap_or("");
    let d = obs_len(p);
    let generic = || num(p.get("task_steps")).or_else(|| num(p.get("steps"))).or_else(|| num(p.get("episodes"))).unwrap_or(1.0);
    let Some(d) = d else { return generic() };
    match (record.kind.as_str(), kind) {
        ("babble", _) => num(p.get("steps")).unwrap_or(1.0),
        ("eval" | "score", _) => {
            let cap = p.get("benchmark").and_then(Value::as_str).and_then(|b| b.parse::<crate::bench::BenchmarkId>().ok()).map_or(30, |b| b.eval_max_steps());
            num(p.get("episodes")).unwrap_or(1.0) * cap as f64
        }
        ("init", "arl") => {
            let (k, batch) = (m("K").unwrap_or(324.0), m("batch").unwrap_or(64.0));
            k * d * (m("babble_max_steps").unwrap_or(0.0) * batch + m("babble_steps").unwrap_or(0.0))
        }
        ("train", "arl") => {
            let (k, batch, t) = (m("K").unwrap_or(324.0), m("batch").unwrap_or(64.0), num(p.get("task_steps")).unwrap_or(0.0));
            let c = m("C").unwrap_or(2500.0).max(1.0);
            let sleeps = m("sleeps_per_task").unwrap_or((t / c).floor());
            let rows = batch * (1.0 + m("gen_ratio").unwrap_or(2.0));
            k * d * (4.0 * t + sleeps * m("sleep_max_steps").unwrap_or(2500.0) * rows)
        }
        ("init", _) => 1.0,
        ("train", "dqn" | "ddqn" | "sft") => {
            let hidden: Vec<f64> = method.get("hidden").and_then(Value::as_array).map(|a| a.iter().filter_map(Value::as_f64).collect()).unwrap_or_default();
            let mut widths = vec![d];
            widths.extend(hidden);
            widths.push(n_actions(p));
            let weights: f64 = widths.windows(2).map(|w| w[0] * w[1]).sum();
            let rows = if method.get("replay").and_then(Value::as_str) == Some("none") { 1.0 } else { m("batch").unwrap_or(32.0) };
            num(p.get("task_steps")).unwrap_or(0.0) * weights * (rows + 1.0)
        }
        _ => generic(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn record(kind: &str, params: Value) -> KeyRecord {
        let Value::Object(map) = params else { unreachable!() };
        KeyRecord {
            format: 0,
            kind: kind.into(),
            params: crate::protocol::from_json(map),
            inputs: Vec::new(),
            code: Default::default(),
            crates: Default::default(),
        }
    }

    fn arl_train(task_steps: usize, k: usize, benchmark: &str) -> KeyRecord {
        record(
            "train",
            json!({"benchmark": benchmark, "bench": {"obs_size": 20, "camera_size": 100}, "seed": 1, "task": 1, "tasks": 4,
                   "task_steps": task_steps, "method_kind": "arl",
                   "method": {"K": k, "C": 2500, "batch": 64, "gen_ratio": 2.0, "sleeps_per_task": 1, "sleep_max_steps": 2500}}),
        )
    }

    fn ddqn_train(task_steps: usize) -> KeyRecord {
        record(
            "train",
            json!({"benchmark": "po", "bench": {"obs_size": 20}, "seed": 1, "task": 1, "tasks": 4, "task_steps": task_steps,
                   "method_kind": "ddqn", "method": {"batch": 32, "hidden": [256, 256, 256], "replay": "er"}}),
        )
    }

    #[test]
    fn doubling_task_steps_doubles_the_estimate_and_says_it_extrapolates() {
        let mut m = Model::default();
        m.add(&ddqn_train(1000), 12.0, Some(5.0));
        m.add(&ddqn_train(1000), 11.0, Some(5.0));
        let same = m.estimate(&ddqn_train(1000));
        assert_eq!(same, Estimate { seconds: 5.0, basis: Basis::Measured });
        let double = m.estimate(&ddqn_train(2000));
        assert!((double.seconds - 10.0).abs() < 1e-9, "{double:?}");
        assert_eq!(double.basis, Basis::Scaled { ratio: 2.0 });
        // the load the stages ran under: 23 s of wall time for 10 s on a CPU
        assert!((m.load() - 2.3).abs() < 1e-9);
    }

    #[test]
    fn two_sizes_fit_a_fixed_part_and_a_rate() {
        let mut m = Model::default();
        m.add(&ddqn_train(1000), 3.0, None);
        m.add(&ddqn_train(2000), 5.0, None);
        // 1 s fixed + 2 s per 1000 steps
        assert!((m.estimate(&ddqn_train(4000)).seconds - 9.0).abs() < 1e-6);
    }

    #[test]
    fn a_class_never_measured_is_reported_as_such() {
        let mut m = Model::default();
        assert_eq!(m.estimate(&ddqn_train(1000)), Estimate { seconds: 1.0, basis: Basis::Unmeasured });
        m.add(&ddqn_train(1000), 5.0, None);
        // ARL's train stages never ran: the train kind's mean, flagged
        assert_eq!(m.estimate(&arl_train(5000, 324, "po")), Estimate { seconds: 5.0, basis: Basis::Unmeasured });
    }

    #[test]
    fn another_benchmark_scales_by_the_observation_and_k() {
        let mut m = Model::default();
        m.add(&arl_train(5000, 100, "po"), 10.0, None);
        // LF's observations are 3600 long against PO's 1200; K 324 against 100
        let lf = m.estimate(&arl_train(5000, 324, "lf"));
        assert_eq!(lf.basis, Basis::OtherBenchmark);
        assert!((lf.seconds - 10.0 * 3.0 * 3.24).abs() < 1e-6, "{lf:?}");
    }

    /// A class measured only at a small size (a fixed second that a one-size fit reads as
    /// rate) is estimated from another benchmark's stages near its size instead.
    #[test]
    fn a_class_measured_far_from_this_size_takes_another_benchmarks_near_one() {
        let mut m = Model::default();
        // every stage 1 s fixed + 10 s per full PO stage's work (K 324, T 5000): LF measured
        // tiny only, PO at full size
        let full = work(&arl_train(5000, 324, "po"));
        let tiny = work(&arl_train(50, 10, "lf"));
        m.add(&arl_train(50, 10, "lf"), 1.0 + 10.0 * tiny / full, None);
        m.add(&arl_train(5000, 324, "po"), 11.0, None);
        let lf = m.estimate(&arl_train(5000, 324, "lf"));
        assert_eq!(lf.basis, Basis::OtherBenchmark);
        // the fit through both sizes: 1 s + 3 × 10 s (LF's observations are 3× PO's), where
        // the tiny class alone, through the origin, says twice that
        assert!((lf.seconds - 31.0).abs() < 1e-6, "{lf:?}");
        let alone = Samples { points: vec![(tiny, 1.0 + 10.0 * tiny / full)] }.predict(work(&arl_train(5000, 324, "lf")));
        assert!(alone > 60.0, "{alone}");
        // near its own size the class is extrapolated as before
        assert!(matches!(m.estimate(&arl_train(100, 10, "lf")).basis, Basis::Scaled { .. }));
    }

    /// A reference run none of its class has run is its task's training, as a train stage
    /// of its class would take, plus its evaluations.
    #[test]
    fn an_unmeasured_reference_is_a_train_stage_and_its_evaluations() {
        let mut m = Model::default();
        m.add(&ddqn_train(1000), 5.0, None);
        let eval = record("eval", json!({"benchmark": "po", "bench": {"obs_size": 20}, "seed": 1, "task": 2, "episodes": 10}));
        m.add(&eval, 0.5, None);
        let reference = |every: Option<u64>| {
            let mut r = ddqn_train(1000);
            r.kind = "reference".into();
            r.params.insert("episodes".into(), json!(10));
            if let Some(k) = every {
                r.params.insert("every".into(), json!(k));
            }
            m.estimate(&r).seconds
        };
        assert!((reference(None) - 5.5).abs() < 1e-9);
        // every 250 of 1000 steps: 4 evaluations during training and 1 after
        assert!((reference(Some(250)) - 7.5).abs() < 1e-9);
    }

    #[test]
    fn the_observation_length_is_the_envs() {
        use crate::bench::{BenchConfig, BenchmarkId, make_env};
        for id in BenchmarkId::ALL {
            let cfg = BenchConfig::default().resolved(id);
            let env = make_env(id, &cfg).unwrap();
            let Value::Object(bench) = serde_json::to_value(&cfg).unwrap() else { unreachable!() };
            let params = crate::protocol::from_json(serde_json::Map::from_iter([
                ("benchmark".to_string(), json!(id.name())),
                ("bench".to_string(), Value::Object(bench)),
            ]));
            assert_eq!(obs_len(&params), Some(env.obs_shape().len() as f64), "{id}");
            assert_eq!(n_actions(&params), env.n_actions() as f64);
        }
    }
}
