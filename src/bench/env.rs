//! The seam between a benchmark and the protocol: the [`Env`] trait, its observation shape
//! and step result, the control period, and the checks every env makes of its task and action.

use super::BenchError;
use super::scene::Scene;
use crate::rng::StageRng;

/// Simulated seconds of one env step (control and observation at 15 Hz).
pub const CONTROL_DT: f32 = 1.0 / 15.0;

/// Checks a 0-based task index against `n_tasks`.
pub(crate) fn check_task(benchmark: &'static str, task: usize, n_tasks: usize) -> Result<(), BenchError> {
    if task < n_tasks {
        Ok(())
    } else {
        Err(BenchError::TaskOutOfRange { benchmark, task: task + 1, n_tasks })
    }
}

/// Checks an action index against `n_actions`.
pub(crate) fn check_action(benchmark: &'static str, action: usize, n_actions: usize) -> Result<(), BenchError> {
    if action < n_actions {
        Ok(())
    } else {
        Err(BenchError::ActionOutOfRange { benchmark, action, n_actions })
    }
}

/// The shape of an observation: height × width × channels, stored HWC row-major.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ObsShape {
    /// Rows.
    pub height: usize,
    /// Columns.
    pub width: usize,
    /// Channels per pixel (3 for RGB).
    pub channels: usize,
}

impl ObsShape {
    /// Number of `f32` values in one observation.
    pub fn len(&self) -> usize {
        self.height * self.width * self.channels
    }

    /// True when the shape holds no value (never for a real benchmark).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Why a step ended its episode: for people, outcome tables and the maps (no learner and no
/// stage output sees it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Ending {
    /// RP: the robot caught the runner (+10).
    Caught,
    /// PO: the robot touched the cube (+10 light, −10 heavy).
    Touched,
    /// RP: the robot's body reached the border line.
    LeftArena,
    /// PO/RP: too few object pixels (the object is out of sight).
    LostSight,
    /// LF: no black pixel in the reward rows (the line is lost).
    LostLine,
    /// PO's 30 and RP's `timeout_steps` actions: the benchmark's own time limit.
    Timeout,
    /// LF's `max_episode_steps`: a step cap that is not a terminal rule (truncation); a
    /// Gymnasium env's truncation.
    StepCap,
    /// A Gymnasium env's own terminal rule (`terminated`).
    Terminated,
}

impl Ending {
    /// Every ending, in table order.
    pub const ALL: [Ending; 8] =
        [Ending::Caught, Ending::Touched, Ending::LeftArena, Ending::LostSight, Ending::LostLine, Ending::Timeout, Ending::StepCap, Ending::Terminated];

    /// Its name in tables (`catch`, `left arena`, …).
    pub fn name(&self) -> &'static str {
        match self {
            Ending::Caught => "catch",
            Ending::Touched => "touch",
            Ending::LeftArena => "left arena",
            Ending::LostSight => "lost sight",
            Ending::LostLine => "line lost",
            Ending::Timeout => "timeout",
            Ending::StepCap => "step cap",
            Ending::Terminated => "terminated",
        }
    }
}

/// What one env step returns.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The observation after the action (HWC, values in [0, 1]).
    pub obs: Vec<f32>,
    /// The reward r_t of the paper for this step.
    pub reward: f32,
    /// The episode ended by the benchmark's rules (line lost, cube touched, …): no bootstrap.
    pub terminal: bool,
    /// The episode was cut by a step limit that is not part of the task's terminal rules
    /// (e.g. LF's 25000-step training cap): bootstrapping from `obs` stays valid.
    pub truncated: bool,
    /// Why the episode ended, when it did (`terminal` or `truncated`).
    pub ending: Option<Ending>,
}

/// A continual-RL benchmark: a simulated world with a current task.
///
/// Tasks are indexed from 0 (`set_task(0)` is the paper's task 1, e.g. PO1).
pub trait Env: Send {
    /// Starts a new episode of the current task; spawn jitter and every later random event
    /// of the episode are drawn from `rng`. Returns the first observation.
    fn reset(&mut self, rng: &mut StageRng) -> Vec<f32>;
    /// Applies discrete action `action` for one control period (1/15 s of simulated time).
    fn step(&mut self, action: usize) -> Result<Step, BenchError>;
    /// Switches to task `task` (0-based); takes effect at the next `reset`.
    fn set_task(&mut self, task: usize) -> Result<(), BenchError>;
    /// The observation shape.
    fn obs_shape(&self) -> ObsShape;
    /// Number of discrete actions.
    fn n_actions(&self) -> usize;
    /// Number of tasks (4 for every benchmark of the paper).
    fn n_tasks(&self) -> usize {
        4
    }
    /// The privileged state of the world (robot and object poses), for maps and scripted
    /// controllers; `None` for an env that does not expose it.
    fn scene(&self) -> Option<Scene> {
        None
    }
    /// The full camera image (`camera_size`² pixels, HWC, quantised) of the current state,
    /// for people to look at (`arlpipe sim`); `None` for an env without a camera.
    fn camera_image(&self) -> Option<(usize, usize, Vec<f32>)> {
        None
    }
}
