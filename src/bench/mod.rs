//! The continual-RL benchmarks of the paper (section 2.1): line following (LF), pushing
//! objects (PO) and robot pursuit (RP), four tasks each, behind the [`Env`] trait.
//!
//! An env owns its simulated world (`crate::sim`) and is deterministic given the generator
//! passed to [`Env::reset`]. Observations are `f32` in [0, 1], laid out height × width ×
//! channels (HWC), row-major, and every value is a multiple of 1/255 (an 8-bit camera), so
//! storing an observation as `u8` (replay buffers, babbling data) is lossless.

mod config;
mod env;
mod error;
pub mod gymnasium;
mod id;
mod line_following;
mod map;
mod onboard;
mod palette;
mod policy;
mod pushing_objects;
mod robot_pursuit;
mod scene;
pub mod vision;

pub use config::{BenchConfig, ValidBench};
pub use env::{CONTROL_DT, Ending, Env, ObsShape, Step};
pub(crate) use env::{check_action, check_task};
pub use error::BenchError;
pub use id::BenchmarkId;
pub use line_following::LineFollowing;
pub use palette::{
    colour_name, FLOOR_GRAY_BEFORE, PO_COLORS, PO_COLORS_BEFORE, PURE_GROUNDS, RP_COLORS, RP_COLORS_BEFORE, RP_SHAPES,
    RP_SHAPES_BEFORE, SHADED_GROUNDS, SKY_BEFORE,
};
pub use map::top_down_map;
pub use policy::{rollout, Episode, Policy, RandomPolicy, ScriptedPolicy};
pub use pushing_objects::PushingObjects;
pub use robot_pursuit::RobotPursuit;
pub use scene::Scene;

use crate::fingerprint::Component;

/// The code every benchmark runs: the env seam, configs, names, scenes and vision helpers.
/// Each benchmark's own file is its own component ([`BenchmarkId::component`]).
pub const COMPONENT: Component = Component {
    name: "bench",
    sources: &["src/bench/mod.rs", "src/bench/config.rs", "src/bench/env.rs", "src/bench/id.rs", "src/bench/onboard.rs", "src/bench/palette.rs", "src/bench/scene.rs", "src/bench/vision.rs"],
    crates: &[],
};

/// A stage's benchmark: one of the paper's, checked, or a Gymnasium task sequence.
#[derive(Debug, Clone)]
pub enum BenchSpec {
    /// LF, PO or RP (boxed: its config is twice a Gymnasium sequence's).
    Paper(Box<ValidBench>),
    /// A benchmark of kind `gymnasium`.
    Gymnasium(gymnasium::GymConfig),
}

impl BenchSpec {
    /// Its env (a Gymnasium sequence starts its worker under the stage's Python runtime).
    pub fn env(&self) -> Result<Box<dyn Env>, BenchError> {
        Ok(match self {
            BenchSpec::Paper(cfg) => env_of(cfg),
            BenchSpec::Gymnasium(cfg) => Box::new(gymnasium::GymEnv::new(cfg)?),
        })
    }

    /// The step cap of an evaluation episode.
    pub fn eval_max_steps(&self) -> usize {
        match self {
            BenchSpec::Paper(cfg) => cfg.id().eval_max_steps(),
            BenchSpec::Gymnasium(cfg) => cfg.eval_max_steps,
        }
    }

    /// The paper's benchmark it is, if one.
    pub fn paper(&self) -> Option<&ValidBench> {
        match self {
            BenchSpec::Paper(cfg) => Some(cfg.as_ref()),
            BenchSpec::Gymnasium(_) => None,
        }
    }
}

/// Builds the env of benchmark `id` with parameters `cfg` (benchmark defaults filled in by
/// [`BenchConfig::resolved`], then checked).
pub fn make_env(id: BenchmarkId, cfg: &BenchConfig) -> Result<Box<dyn Env>, BenchError> {
    Ok(env_of(&cfg.check_for(id)?))
}

/// Builds the env of a checked config (its benchmark is the one it was checked for).
pub fn env_of(cfg: &ValidBench) -> Box<dyn Env> {
    match cfg.id() {
        BenchmarkId::Lf => Box::new(LineFollowing::from_valid(cfg)),
        BenchmarkId::Po => Box::new(PushingObjects::from_valid(cfg)),
        BenchmarkId::Rp => Box::new(RobotPursuit::from_valid(cfg)),
    }
}

/// The dispatch by benchmark to each benchmark's own file (here, above the files, so that
/// `id.rs`, which every benchmark imports, imports none of them).
impl BenchmarkId {
    /// The code of this benchmark's own file (its stages are keyed by it and
    /// [`COMPONENT`]).
    pub fn component(&self) -> &'static crate::fingerprint::Component {
        match self {
            BenchmarkId::Lf => &line_following::COMPONENT,
            BenchmarkId::Po => &pushing_objects::COMPONENT,
            BenchmarkId::Rp => &robot_pursuit::COMPONENT,
        }
    }

    /// What a person calls task `task` (0-based) of `cfg`, e.g. PO's `red · heavy`, for
    /// reports.
    pub fn task_name(&self, task: usize, cfg: &BenchConfig) -> String {
        match self {
            BenchmarkId::Lf => line_following::task_name(task, cfg),
            BenchmarkId::Po => pushing_objects::task_name(task, cfg),
            BenchmarkId::Rp => robot_pursuit::task_name(task, cfg),
        }
    }
}
