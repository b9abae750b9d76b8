//! The `train` stage of the paper's runner; keyed by this file and the shared stage code.

use super::files::{TrainSummary, bench_of, check_task, method_config, parent_agent, save_agent, write_json};
use crate::protocol::run::{self, mean_return};
use crate::protocol::{ProtocolError, StageInput, TrainParams, logs};
use crate::rng::StageRng;
use std::path::Path;

/// The code of `train` stages alone, beside the shared stage code: a new stage kind, in a file
/// of its own, re-keys no stage of the others.
pub const COMPONENT: crate::fingerprint::Component =
    crate::fingerprint::Component { name: "protocol/train", sources: &[file!()], crates: &[] };

pub(crate) fn train(p: &TrainParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), ProtocolError> {
    let cfg = bench_of(&p.place)?;
    let mut env = cfg.env()?;
    check_task("train", p.task, env.n_tasks())?;
    let method = method_config(&p.method)?;
    let mut agent = method.resume(&parent_agent(inputs, "train")?.join("agent"), rng)?;
    let log = run::train_task(env.as_mut(), agent.as_mut(), &method, p.task - 1, p.task_steps, p.truncation, rng)?;
    logs::write_train_log(&out_dir.join("train_log.parquet"), p.task, &log.steps)?;
    logs::write_episodes(&out_dir.join("episodes.parquet"), p.task, &log.episodes)?;
    let summary = TrainSummary {
        task: p.task,
        steps: p.task_steps,
        episodes: log.episodes.len(),
        mean_return: mean_return(&log.episodes),
        memory_bytes: agent.memory_bytes(),
    };
    write_json(&out_dir.join("summary.json"), &summary)?;
    save_agent(agent.as_ref(), env.obs_shape(), out_dir, true)
}
