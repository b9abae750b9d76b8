//! The `eval` stage of the paper's runner; keyed by this file and the shared stage code.

use super::files::{EvalSummary, bench_of, check_task, parent_agent, write_json};
use crate::learn;
use crate::protocol::run::{self, mean_return};
use crate::protocol::{EvalParams, ProtocolError, StageInput, logs};
use crate::rng::StageRng;
use std::path::Path;

/// The code of `eval` stages alone, beside the shared stage code: a new stage kind, in a file
/// of its own, re-keys no stage of the others.
pub const COMPONENT: crate::fingerprint::Component =
    crate::fingerprint::Component { name: "protocol/eval", sources: &[file!()], crates: &[] };

pub(crate) fn eval(p: &EvalParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), ProtocolError> {
    let cfg = bench_of(&p.place)?;
    let mut env = cfg.env()?;
    check_task("eval", p.task, env.n_tasks())?;
    // The agent after a task, or the initial one (the column n = 0 of `eval_initial`).
    let mut agent = learn::load_agent(&parent_agent(inputs, "eval")?.join("agent"))?;
    let max_steps = cfg.eval_max_steps();
    let episodes = run::evaluate(env.as_mut(), agent.as_mut(), p.task - 1, p.episodes, max_steps, rng)?;
    logs::write_episodes(&out_dir.join("episodes.parquet"), p.task, &episodes)?;
    let summary = EvalSummary { task: p.task, mean_return: mean_return(&episodes).unwrap_or(f64::NAN), episodes };
    write_json(&out_dir.join("returns.json"), &summary)
}
