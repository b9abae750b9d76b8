//! The `score` stage of the paper's runner: a reference policy (uniformly random, or the
//! benchmark's scripted controller) on one task, by the evaluation's own episode rules, so
//! that a method's returns can be normalised per task (random 0, scripted 1; the aggregate
//! scores of `report::normalised`). Keyed by this file, the shared stage code and the world's.

use super::files::{EvalSummary, bench_of, check_task, write_json};
use crate::bench::{RandomPolicy, ScriptedPolicy, rollout};
use crate::protocol::run::{EpisodeRecord, mean_return};
use crate::protocol::{ProtocolError, ReferencePolicy, ScoreParams, logs};
use crate::rng::StageRng;
use std::path::Path;

/// The code of `score` stages alone, beside the shared stage code.
pub const COMPONENT: crate::fingerprint::Component =
    crate::fingerprint::Component { name: "protocol/score", sources: &[file!()], crates: &[] };

pub(crate) fn score(p: &ScoreParams, out_dir: &Path, rng: &mut StageRng) -> Result<(), ProtocolError> {
    let cfg = bench_of(&p.place)?;
    let mut env = cfg.env()?;
    check_task("score", p.task, env.n_tasks())?;
    env.set_task(p.task - 1)?;
    let mut policy: Box<dyn crate::bench::Policy> = match p.policy {
        ReferencePolicy::Random => Box::new(RandomPolicy::new(env.n_actions())),
        ReferencePolicy::Scripted => match cfg.paper() {
            Some(paper) => Box::new(ScriptedPolicy::new(paper.id())),
            None => return Err(ProtocolError::Params(format!("benchmark `{}` has no scripted controller to score", p.place.benchmark))),
        },
    };
    // the evaluation's cap: a reference is scored exactly as an agent is
    let max_steps = cfg.eval_max_steps();
    let mut episodes = Vec::with_capacity(p.episodes);
    for episode in 0..p.episodes {
        let ep = rollout(env.as_mut(), policy.as_mut(), rng, max_steps, |_, _, _| {})?;
        let length = ep.rewards.len();
        let episode_return = ep.rewards.iter().map(|&r| r as f64).sum();
        episodes.push(EpisodeRecord { episode, episode_return, length, end_step: length, terminal: ep.terminal });
    }
    logs::write_episodes(&out_dir.join("episodes.parquet"), p.task, &episodes)?;
    let summary = EvalSummary { task: p.task, mean_return: mean_return(&episodes).unwrap_or(f64::NAN), episodes };
    write_json(&out_dir.join("returns.json"), &summary)
}
