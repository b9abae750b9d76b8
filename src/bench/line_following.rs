//! Line following (LF, paper 2.1.1): keep the left edge of a black circle line centred in
//! the camera image while driving along it. Tasks LF1..LF4: red, green, blue, yellow ground
//! (`ground_colors`, by default the authors' pure colours, so that each task shows the line
//! against its own channels; the task names follow the colours).
//!
//! - Spawn: on the line's centre (radius `track_radius`), heading counter-clockwise along
//!   its tangent turned ±`spawn_tilt_deg` (random sign; the authors' ±25°) plus a jitter of
//!   ±`yaw_jitter_deg`, at angle 0 of the circle (or, with `spawn_points: 2`, at 0 or π
//!   drawn at random).
//! - Observation: the middle `obs_rows` (4) rows of the `camera_size`² image (by default the
//!   authors' camera looking straight down with a 3 rad aperture, ≈ 0.37 m of ground
//!   across), every `obs_column_stride`-th (1st) column; the last `obs_frames` (3) such
//!   frames stacked along the row axis, oldest first → 12 × W × 3 at the paper's values, 6 ×
//!   W/2 × 3 as the authors' code ran (the first frame of an episode is repeated).
//! - Reward: d = column of the first black pixel (gray < `black_threshold`) from the left,
//!   averaged over the 4 rows that show the line; r = 1 − |d − W/2| / (W/2). No black pixel:
//!   r = −1 and terminal. Episodes are truncated after `max_episode_steps`.
//! - Actions (v_L, v_R) × `speed_scale`: (0.05, 0.35) (0.15, 0.25) (0.2, 0.2) (0.25, 0.15)
//!   (0.35, 0.05): hard left, left, straight, right, hard right.

use super::onboard::{self, OnboardCamera, SceneFacts};
use super::{check_action, check_task, vision, BenchConfig, ValidBench, BenchError, BenchmarkId, Ending, Env, ObsShape, Scene, Step, CONTROL_DT};
use crate::rng::StageRng;
use crate::sim::{Ground, Pose2, World};
use rand::Rng;

/// The paper's LF wheel-speed table (m/s, before `speed_scale`).
pub const LF_ACTIONS: [(f32, f32); 5] = [(0.05, 0.35), (0.15, 0.25), (0.2, 0.2), (0.25, 0.15), (0.35, 0.05)];

/// What a person calls task `task` (0-based) of `cfg`: its ground colour's name
/// (`bench::colour_name`), so reordered `ground_colors` keep their names.
pub fn task_name(task: usize, cfg: &BenchConfig) -> String {
    cfg.ground_colors.get(task).map_or_else(|| format!("task {}", task + 1), super::palette::colour_name)
}

/// This benchmark's code, keying its stages (the shared code is `bench::COMPONENT`).
pub const COMPONENT: crate::fingerprint::Component =
    crate::fingerprint::Component { name: "bench/lf", sources: &[file!()], crates: &[] };

/// The line-following env.
pub struct LineFollowing {
    cfg: BenchConfig,
    task: usize,
    world: World,
    camera: OnboardCamera,
    /// The last `obs_frames` frames of the observation, oldest first.
    frames: Vec<Vec<f32>>,
    steps: usize,
}

impl LineFollowing {
    /// An LF env on task 0; `cfg` is resolved for this benchmark and checked first
    /// (see [`BenchConfig::resolved`]).
    pub fn new(cfg: &BenchConfig) -> Result<Self, BenchError> {
        Ok(Self::from_valid(&cfg.check_for(BenchmarkId::Lf)?))
    }

    /// The env of a config checked for this benchmark (a stage checks its config once).
    pub fn from_valid(cfg: &ValidBench) -> Self {
        let mut env = LineFollowing {
            cfg: BenchConfig::clone(cfg),
            task: 0,
            world: Self::build(cfg, 0, Pose2::new(cfg.track_radius, 0.0, std::f32::consts::FRAC_PI_2)),
            camera: OnboardCamera::new(cfg),
            frames: Vec::new(),
            steps: 0,
        };
        env.start();
        env
    }

    fn build(cfg: &BenchConfig, task: usize, pose: Pose2) -> World {
        let ground =
            Ground::CircleLine { color: cfg.ground_colors[task], line: [cfg.line_gray; 3], radius: cfg.track_radius, width: cfg.line_width };
        let mut w = World::new(ground, onboard::drive(cfg), pose, cfg.substeps);
        w.refresh();
        w
    }

    /// Places the robot at `pose` (privileged; tests use it to construct states) and starts
    /// a new episode from there. Returns the first observation.
    pub fn reset_to(&mut self, pose: Pose2) -> Vec<f32> {
        self.world = Self::build(&self.cfg, self.task, pose);
        self.start()
    }

    fn start(&mut self) -> Vec<f32> {
        self.steps = 0;
        let (_, frame) = self.look();
        self.frames = vec![frame; self.cfg.obs_frames];
        self.obs()
    }

    /// The rows the reward reads (the middle 4) and those a frame holds (the middle
    /// `obs_rows`), as image row ranges.
    fn rows(&self) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
        let (n, k) = (self.cfg.camera_size, self.cfg.obs_rows);
        let frame_start = (n / 2).saturating_sub(k / 2).min(n - k);
        (n / 2 - 2..n / 2 + 2, frame_start..frame_start + k)
    }

    /// One look of the camera: the middle 4 rows the reward reads, and the observation's
    /// frame (its rows, every `obs_column_stride`-th column), from one render of the rows
    /// both span.
    fn look(&self) -> (Vec<f32>, Vec<f32>) {
        let n = self.cfg.camera_size;
        let (reward_rows, frame_rows) = self.rows();
        let span = reward_rows.start.min(frame_rows.start)..reward_rows.end.max(frame_rows.end);
        let image = self.camera.render(&self.world, n, span.clone(), 1);
        let row = |r: usize| &image[(r - span.start) * n * 3..(r - span.start + 1) * n * 3];
        let slice: Vec<f32> = reward_rows.clone().flat_map(row).copied().collect();
        let stride = self.cfg.obs_column_stride;
        let frame: Vec<f32> = frame_rows.flat_map(|r| row(r).chunks_exact(3).step_by(stride).flatten()).copied().collect();
        (slice, frame)
    }

    fn obs(&self) -> Vec<f32> {
        self.frames.concat()
    }

    /// The reward and terminal flag of a 4-row slice.
    fn reward(&self, slice: &[f32]) -> (f32, bool) {
        let w = self.cfg.camera_size;
        match vision::left_edge(slice, w, self.cfg.black_threshold) {
            Some(d) => (vision::line_reward(d, w), false),
            None => (-1.0, true),
        }
    }
}

impl Env for LineFollowing {
    fn reset(&mut self, rng: &mut StageRng) -> Vec<f32> {
        let phi = if self.cfg.spawn_points == 2 && rng.random_bool(0.5) { std::f32::consts::PI } else { 0.0 };
        let j = self.cfg.yaw_jitter_deg.to_radians();
        let tilt = self.cfg.spawn_tilt_deg.unwrap_or(0.0).to_radians();
        let sign = if tilt > 0.0 && rng.random_bool(0.5) { -1.0 } else { 1.0 };
        let jitter = if j > 0.0 { rng.random_range(-j..=j) } else { 0.0 };
        let r = self.cfg.track_radius;
        let yaw = phi + std::f32::consts::FRAC_PI_2 + sign * tilt + jitter;
        self.reset_to(Pose2::new(r * phi.cos(), r * phi.sin(), yaw))
    }

    fn step(&mut self, action: usize) -> Result<Step, BenchError> {
        check_action("lf", action, LF_ACTIONS.len())?;
        let (l, r) = LF_ACTIONS[action];
        let k = self.cfg.scale();
        self.world.step(l * k, r * k, CONTROL_DT);
        self.steps += 1;
        let (s, frame) = self.look();
        let (reward, terminal) = self.reward(&s);
        self.frames.rotate_left(1);
        if let Some(last) = self.frames.last_mut() {
            *last = frame;
        }
        let truncated = !terminal && self.steps >= self.cfg.max_episode_steps;
        let ending = if terminal { Some(Ending::LostLine) } else { truncated.then_some(Ending::StepCap) };
        Ok(Step { obs: self.obs(), reward, terminal, truncated, ending })
    }

    fn set_task(&mut self, task: usize) -> Result<(), BenchError> {
        check_task("lf", task, 4)?;
        self.task = task;
        Ok(())
    }

    fn obs_shape(&self) -> ObsShape {
        let (cfg, frames) = (&self.cfg, self.cfg.obs_frames);
        ObsShape { height: cfg.obs_rows * frames, width: cfg.camera_size / cfg.obs_column_stride, channels: 3 }
    }

    fn n_actions(&self) -> usize {
        LF_ACTIONS.len()
    }

    fn scene(&self) -> Option<Scene> {
        let facts = SceneFacts {
            forward: LF_ACTIONS[2],
            turn: LF_ACTIONS[0],
            actions: &LF_ACTIONS,
            object_velocities: Vec::new(),
            touch_bonus: 0.0,
            steps: self.steps,
        };
        Some(onboard::scene(&self.world, &self.cfg, facts))
    }

    fn camera_image(&self) -> Option<(usize, usize, Vec<f32>)> {
        Some(self.camera.full_image(&self.world, self.cfg.camera_size))
    }
}
