//! `arlpipe list`: the benchmarks (tasks, observation, actions, parameters) and the methods
//! (every parameter with its default and meaning), from the code itself.

use super::global::Failure;
use anyhow::anyhow;
use arlpipe::bench::{BenchConfig, BenchmarkId, make_env};
use arlpipe::docs::params_of;
use arlpipe::learn::{MethodConfig, MethodKind};
use arlpipe::pipeline::show_value;
use std::io::Write;

/// Arguments of `arlpipe list`.
#[derive(Debug, clap::Args)]
pub struct ListArgs {
    /// Only this benchmark (`po`) or method kind (`arl`), or the parameters whose name holds
    /// this text (`sigma`, case-insensitive) wherever they are.
    pub name: Option<String>,
}

/// What `arlpipe list NAME` shows.
enum Filter {
    /// Everything.
    All,
    /// One benchmark or method kind, whole.
    Section(String),
    /// The parameters whose name holds this (lowercase) text.
    Param(String),
}

impl Filter {
    fn of(name: Option<&str>) -> Filter {
        let Some(n) = name.map(str::to_lowercase) else { return Filter::All };
        let sections = BenchmarkId::ALL.iter().map(|b| b.name()).chain(MethodKind::ALL.iter().map(|k| k.name()));
        if sections.into_iter().any(|s| s == n) { Filter::Section(n) } else { Filter::Param(n) }
    }

    /// The rows of section `name` to print, or `None` to skip it.
    fn rows(&self, name: &str, rows: Vec<(String, String, String)>) -> Option<Vec<(String, String, String)>> {
        match self {
            Filter::All => Some(rows),
            Filter::Section(s) => (s == name).then_some(rows),
            Filter::Param(p) => {
                let kept: Vec<_> = rows.into_iter().filter(|r| r.0.to_lowercase().contains(p.as_str())).collect();
                (!kept.is_empty()).then_some(kept)
            }
        }
    }
}

/// What each method kind is, in a line.
fn method_line(kind: MethodKind) -> &'static str {
    match kind {
        MethodKind::Dqn => "DQN without target network, with a replay buffer (paper 2.2)",
        MethodKind::Ddqn => "double DQN with uniform (er) or prioritized (per) replay of M transitions (paper 2.2)",
        MethodKind::Sft => "sequential fine-tuning: double DQN without any buffer, lr / 10 (paper 2.2)",
        MethodKind::Arl => "adiabatic RL: SGD-trained GMM generator + linear readout, wake/sleep, no buffer across tasks (paper 2.3)",
        MethodKind::Python => "your own agent in Python (`entry: FILE.py:Name`; python/arlpipe/agent.py has the protocol); every parameter but these is the agent's",
    }
}

/// What each benchmark is, in a line.
fn bench_line(id: BenchmarkId) -> &'static str {
    match id {
        BenchmarkId::Lf => "line following: follow a black line on a coloured ground (paper 2.1.1)",
        BenchmarkId::Po => "pushing objects: push light cubes, stop in front of heavy ones (paper 2.1.2)",
        BenchmarkId::Rp => "robot pursuit: catch a moving runner without leaving the arena (paper 2.1.3)",
    }
}

/// Prints `(name, default, meaning)` rows as an aligned table.
fn table(w: &mut impl Write, rows: &[(String, String, String)]) -> std::io::Result<()> {
    let nw = rows.iter().map(|r| r.0.chars().count()).max().unwrap_or(0);
    let dw = rows.iter().map(|r| r.1.chars().count()).max().unwrap_or(0).min(24);
    for (n, d, m) in rows {
        writeln!(w, "    {n:<nw$}  {d:<dw$}  {m}")?;
    }
    Ok(())
}

/// Runs `arlpipe list`.
pub fn list(a: ListArgs) -> Result<(), Failure> {
    let filter = Filter::of(a.name.as_deref());
    let mut shown = 0;
    let mut w = std::io::BufWriter::new(std::io::stdout().lock());
    let io = |e: std::io::Error| Failure::run(anyhow!("cannot write: {e}"));
    let docs = params_of("BenchConfig");
    let mut header = Some("Benchmarks (pipeline `benchmarks:`; parameters under `bench: {NAME: {...}}`)");
    for id in BenchmarkId::ALL {
        let cfg = BenchConfig::default().check_for(id).map_err(Failure::run)?;
        let env = make_env(id, &BenchConfig::default()).map_err(Failure::run)?;
        let s = env.obs_shape();
        let values = serde_json::to_value(&*cfg).unwrap_or_default();
        let rows: Vec<(String, String, String)> = BenchConfig::owned_by(id)
            .into_iter()
            .map(|p| {
                let default = values.get(p).map(show_value).unwrap_or_default();
                let doc = docs.iter().find(|(n, _)| *n == p).map(|(_, d)| d.to_string()).unwrap_or_default();
                (p.to_string(), default, doc)
            })
            .collect();
        let Some(rows) = filter.rows(id.name(), rows) else { continue };
        shown += 1;
        if let Some(h) = header.take() {
            writeln!(w, "{h}").map_err(io)?;
        }
        let tasks: Vec<String> = (0..cfg.n_tasks(id)).map(|t| format!("{} {}", t + 1, id.task_name(t, &cfg))).collect();
        writeln!(w, "\n  {id}  {}", bench_line(id)).map_err(io)?;
        writeln!(w, "    tasks: {}", tasks.join(", ")).map_err(io)?;
        writeln!(
            w,
            "    observation {}×{}×{} (HWC, values in [0, 1]); {} actions; evaluation episodes of at most {} steps",
            s.height,
            s.width,
            s.channels,
            env.n_actions(),
            id.eval_max_steps()
        )
        .map_err(io)?;
        table(&mut w, &rows).map_err(io)?;
    }
    let mut header = Some("Methods (pipeline `methods: {NAME: {kind: KIND, params: {...}, grid: {...}}}`)");
    for kind in MethodKind::ALL {
        let (values, docs) = match kind {
            // a Python method's own defaults are the ε schedule; its entry has none
            MethodKind::Python => (serde_json::Value::Object(arlpipe::learn::python::PythonConfig::schedule_defaults()), params_of("PythonConfig")),
            _ => {
                let cfg = MethodConfig::from_parts(kind.name(), &Default::default()).map_err(Failure::run)?;
                (serde_json::Value::Object(cfg.to_params()), params_of(if kind == MethodKind::Arl { "ArlConfig" } else { "DqnConfig" }))
            }
        };
        let rows: Vec<(String, String, String)> = docs
            .iter()
            .map(|(p, d)| (p.to_string(), values.get(*p).map(show_value).unwrap_or_default(), d.to_string()))
            .collect();
        let Some(rows) = filter.rows(kind.name(), rows) else { continue };
        if let Some(h) = header.take() {
            writeln!(w, "{}{h}", if shown > 0 { "\n" } else { "" }).map_err(io)?;
        }
        shown += 1;
        writeln!(w, "\n  {}  {}", kind.name(), method_line(kind)).map_err(io)?;
        table(&mut w, &rows).map_err(io)?;
    }
    if shown == 0 {
        drop(w);
        let name = a.name.unwrap_or_default();
        let benches: Vec<&str> = BenchmarkId::ALL.iter().map(|b| b.name()).collect();
        let methods: Vec<&str> = MethodKind::ALL.iter().map(|k| k.name()).collect();
        return Err(Failure::usage(anyhow!(
            "nothing matches `{name}`: name a benchmark ({}), a method kind ({}) or part of a parameter name; `arlpipe list` shows everything",
            benches.join(", "),
            methods.join(", ")
        )));
    }
    if !matches!(filter, Filter::All) {
        return w.flush().map_err(io);
    }
    writeln!(w, "\nThe engine's own test benchmark `toy` (methods `toy_sum`, `toy_max`) is described in docs/engine.md.").map_err(io)?;
    w.flush().map_err(io)
}
