//! Non-learning policies: a random one (the babbling phase, the "not trivial" baseline) and a
//! hand-written scripted controller per benchmark (the "solvable" proof), plus [`rollout`].

use super::{BenchError, BenchmarkId, Env, Scene};
use crate::rng::StageRng;
use crate::sim::{Ground, Pose2, wrap_angle};
use rand::Rng;

/// Something that picks an action from what the env shows.
pub trait Policy {
    /// The action for observation `obs` of `env` (a scripted policy may read
    /// [`Env::scene`], the privileged state; a random one draws from `rng`).
    fn act(&mut self, env: &dyn Env, obs: &[f32], rng: &mut StageRng) -> usize;
}

/// Uniformly random actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RandomPolicy {
    /// Number of actions to draw from.
    pub n_actions: usize,
}

impl RandomPolicy {
    /// A uniform policy over `n_actions` actions (at least 1).
    pub fn new(n_actions: usize) -> Self {
        RandomPolicy { n_actions: n_actions.max(1) }
    }

    /// Draws an action.
    pub fn sample(&self, rng: &mut StageRng) -> usize {
        rng.random_range(0..self.n_actions)
    }
}

impl Policy for RandomPolicy {
    fn act(&mut self, _env: &dyn Env, _obs: &[f32], rng: &mut StageRng) -> usize {
        self.sample(rng)
    }
}

/// The hand-written controller of a benchmark.
///
/// - LF reads the privileged scene: the camera point's offset e from the line's left edge
///   and the heading relative to the line; it wants the heading from which turning back at
///   the largest turning step lands on the edge (a Dubins turn of radius ρ = forward step /
///   turn step: acos(1 − |e|/ρ), at most 1 rad) and picks the action whose turn comes
///   closest. Under the turn-rate limit (3.82° a step) this converges fastest without
///   overshoot; the earlier rule (close e over 8 steps, at most 24° off) lost 1.6-1.8 of a
///   30-step return.
/// - PO reads the privileged scene: it turns towards the cube when its bearing exceeds half a
///   turning step, else drives forward; for a heavy cube (negative touch bonus) it stops as
///   soon as one more forward step could touch it.
/// - RP reads the scene too and steers at the runner the same way (pure pursuit: leading
///   the runner catches no more often and keeps it less centred).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScriptedPolicy {
    /// The benchmark it drives.
    pub benchmark: BenchmarkId,
}

impl ScriptedPolicy {
    /// The scripted controller of `benchmark`.
    pub fn new(benchmark: BenchmarkId) -> Self {
        ScriptedPolicy { benchmark }
    }

    fn line_following(s: &Scene) -> usize {
        let Ground::CircleLine { radius, width, .. } = s.ground else { return 2 };
        let (c, sn) = s.robot.heading();
        let (cx, cy) = (s.robot.x + c * s.camera_ahead, s.robot.y + sn * s.camera_ahead);
        // e > 0: the camera point lies outside the line's left (inner) edge: go left
        let e = cx.hypot(cy) - (radius - 0.5 * width);
        // ψ: heading relative to the counter-clockwise tangent, left positive
        let psi = wrap_angle(s.robot.yaw - (cy.atan2(cx) + std::f32::consts::FRAC_PI_2));
        // the heading from which turning back at the largest turning step lands on the edge
        // (a Dubins turn of radius ρ = forward step / turn step: ψ* = acos(1 − |e|/ρ)), at
        // most 1 rad off the line
        let theta = s.action_turns.iter().fold(0.0f32, |m, t| m.max(t.abs()));
        let rho = s.forward_step / theta.max(1e-6);
        let want = e.signum() * (1.0 - e.abs() / rho).clamp(-1.0, 1.0).acos().min(1.0);
        let turns = &s.action_turns;
        (0..turns.len()).min_by(|&a, &b| (psi + turns[a] - want).abs().total_cmp(&(psi + turns[b] - want).abs())).unwrap_or(2)
    }

    /// Steers towards ground point `(x, y)`: left (2), right (1) or forward (3).
    fn steer(robot: &Pose2, x: f32, y: f32, turn_step: f32) -> usize {
        let b = robot.bearing_to(x, y);
        if b > 0.5 * turn_step {
            2
        } else if b < -0.5 * turn_step {
            1
        } else {
            3
        }
    }

    fn pushing(s: &Scene) -> usize {
        let Some(cube) = s.objects.first() else { return 0 };
        let (dx, dy) = (cube.pose.x - s.robot.x, cube.pose.y - s.robot.y);
        let gap = (dx * dx + dy * dy).sqrt() - s.robot_radius - cube.shape.footprint_radius();
        if s.touch_bonus < 0.0 && gap < 1.5 * s.forward_step {
            return 0;
        }
        Self::steer(&s.robot, cube.pose.x, cube.pose.y, s.turn_step)
    }

    fn pursuit(s: &Scene) -> usize {
        let Some(r) = s.objects.first() else { return 3 };
        Self::steer(&s.robot, r.pose.x, r.pose.y, s.turn_step)
    }
}

impl Policy for ScriptedPolicy {
    fn act(&mut self, env: &dyn Env, _obs: &[f32], _rng: &mut StageRng) -> usize {
        match self.benchmark {
            BenchmarkId::Lf => env.scene().map_or(2, |s| Self::line_following(&s)),
            BenchmarkId::Po => env.scene().map_or(3, |s| Self::pushing(&s)),
            BenchmarkId::Rp => env.scene().map_or(3, |s| Self::pursuit(&s)),
        }
    }
}

/// One episode as [`rollout`] records it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Episode {
    /// The actions taken.
    pub actions: Vec<usize>,
    /// The reward of each step.
    pub rewards: Vec<f32>,
    /// The robot's pose before the first step and after each step (when the env exposes
    /// its scene).
    pub poses: Vec<Pose2>,
    /// Did the episode end by a terminal state (rather than the step cap)?
    pub terminal: bool,
    /// Why it ended (None: `max_steps` cut it).
    pub ending: Option<super::Ending>,
}

impl Episode {
    /// The undiscounted return.
    pub fn total(&self) -> f32 {
        self.rewards.iter().sum()
    }
}

/// Runs one episode of `env`'s current task with `policy`, at most `max_steps` steps (and
/// until a terminal or truncation); `on_step` sees every observation (the first one too).
pub fn rollout(
    env: &mut dyn Env,
    policy: &mut dyn Policy,
    rng: &mut StageRng,
    max_steps: usize,
    mut on_step: impl FnMut(&dyn Env, &[f32], Option<f32>),
) -> Result<Episode, BenchError> {
    let mut ep = Episode::default();
    let mut obs = env.reset(rng);
    on_step(&*env, &obs, None);
    if let Some(s) = env.scene() {
        ep.poses.push(s.robot);
    }
    for _ in 0..max_steps {
        let a = policy.act(&*env, &obs, rng);
        let step = env.step(a)?;
        ep.actions.push(a);
        ep.rewards.push(step.reward);
        obs = step.obs;
        on_step(&*env, &obs, Some(step.reward));
        if let Some(s) = env.scene() {
            ep.poses.push(s.robot);
        }
        if step.terminal || step.truncated {
            ep.terminal = step.terminal;
            ep.ending = step.ending;
            break;
        }
    }
    Ok(ep)
}
