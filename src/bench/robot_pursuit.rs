//! Robot pursuit (RP, paper 2.1.3): catch a runner that moves inside a square arena without
//! leaving the arena. Tasks RP1..RP4: red cube, green capsule, blue sphere, yellow cylinder
//! (`runner_colors`, `runner_shapes`: the authors' albedos and sizes, each shape standing on
//! the floor; the task names follow them).
//!
//! - Arena: a gray (`floor_gray`) square of half side `arena_half_size` with a black border
//!   line of width `border_width` inside its edge. The runner starts at the centre heading away from the
//!   robot turned by ±`runner_heading_deg` (random sign; or in a uniform random direction
//!   with `runner_heading_uniform`), at `runner_speed` m/s; when it reaches the border it
//!   heads back towards the centre, turned by a uniform random angle of at most
//!   ±`runner_turn_deg`.
//! - Spawn: the robot at `start_distance` left of the centre, facing it, tilted
//!   ±`spawn_tilt_deg` (random sign) plus a jitter of ±`yaw_jitter_deg`.
//! - Observation, A and actions as in PO. Terminals, first that applies: a catch B = +10
//!   (the robot's body touching the runner, or with `catch_box` > 0 the two centres within
//!   ±`catch_box` in x and y); the robot's body touching the border line (leaving the arena)
//!   B = `leave_reward` (paper −1); fewer than `min_object_pixels` object pixels B =
//!   `lost_sight_reward` (paper −1); `timeout_steps` (paper 80) actions without a catch B =
//!   `timeout_reward` (−10).
//!   r = A + B, or B alone on a terminal step with `terminal_replaces_a` (the authors').

use super::onboard::{self, OnboardCamera, SceneFacts};
use super::pushing_objects::{FORWARD, LEFT, PO_ACTIONS, STOP};
use super::{check_action, check_task, BenchConfig, ValidBench, BenchError, BenchmarkId, Ending, Env, ObsShape, Scene, Step, CONTROL_DT};
use crate::rng::StageRng;
use crate::sim::{Ground, ObjectId, ObjectShape, ObjectSpec, Pose2, World};
use rand::Rng;

/// What a person calls task `task` (0-based) of `cfg`: the runner's colour
/// (`bench::colour_name`) and shape, e.g. `red cube`.
pub fn task_name(task: usize, cfg: &BenchConfig) -> String {
    match (cfg.runner_colors.get(task), cfg.runner_shapes.get(task)) {
        (Some(c), Some(s)) => format!("{} {}", super::palette::colour_name(c), s.name()),
        _ => format!("task {}", task + 1),
    }
}

/// This benchmark's code, keying its stages (the shared code is `bench::COMPONENT`).
pub const COMPONENT: crate::fingerprint::Component =
    crate::fingerprint::Component { name: "bench/rp", sources: &[file!()], crates: &[] };

/// The robot-pursuit env.
pub struct RobotPursuit {
    cfg: BenchConfig,
    task: usize,
    world: World,
    camera: OnboardCamera,
    steps: usize,
    runner_vel: (f32, f32),
    /// Random angles of the runner's turns, drawn at reset (the env keeps no generator).
    turn_rng: StageRng,
}

impl RobotPursuit {
    /// An RP env on task 0; `cfg` is resolved for this benchmark and checked first
    /// (see [`BenchConfig::resolved`]).
    pub fn new(cfg: &BenchConfig) -> Result<Self, BenchError> {
        Ok(Self::from_valid(&cfg.check_for(BenchmarkId::Rp)?))
    }

    /// The env of a config checked for this benchmark (a stage checks its config once).
    pub fn from_valid(cfg: &ValidBench) -> Self {
        let mut env = RobotPursuit {
            cfg: BenchConfig::clone(cfg),
            task: 0,
            world: World::new(super::pushing_objects::floor(cfg), onboard::drive(cfg), Pose2::default(), 1),
            camera: OnboardCamera::new(cfg),
            steps: 0,
            runner_vel: (0.0, 0.0),
            turn_rng: crate::rng::rng_from_seed(0),
        };
        env.reset_to(Pose2::new(-cfg.start_distance, 0.0, 0.0), Pose2::default(), 0);
        env
    }

    /// The runner's shape in the current task.
    fn shape(&self) -> ObjectShape {
        self.cfg.runner_shapes[self.task]
    }

    fn runner_speed(&self) -> f32 {
        self.cfg.runner_speed
    }

    /// Starts an episode with the robot at `robot`, the runner at `runner` heading along its
    /// yaw, and the runner's later turns drawn from a generator seeded by `turn_seed`
    /// (privileged; tests use it to construct states). Returns the first observation.
    pub fn reset_to(&mut self, robot: Pose2, runner: Pose2, turn_seed: u64) -> Vec<f32> {
        let line = [self.cfg.line_gray; 3];
        let color = [self.cfg.floor_gray; 3];
        let ground = Ground::Arena { color, line, half_size: self.cfg.arena_half_size, border: self.cfg.border_width };
        let mut w = World::new(ground, onboard::drive(&self.cfg), robot, self.cfg.substeps);
        let id = w.add_object(ObjectSpec {
            shape: self.shape(),
            color: self.cfg.runner_colors[self.task],
            mass: 1.0,
            pose: Pose2::new(runner.x, runner.y, 0.0),
            kinematic: true,
        });
        let v = self.runner_speed();
        self.runner_vel = (v * runner.yaw.cos(), v * runner.yaw.sin());
        w.set_object_velocity(id, self.runner_vel.0, self.runner_vel.1);
        w.refresh();
        self.world = w;
        self.turn_rng = crate::rng::rng_from_seed(turn_seed);
        self.steps = 0;
        self.render()
    }

    /// The runner's current state.
    pub fn runner(&self) -> crate::sim::ObjectState {
        self.world.object(ObjectId(0))
    }

    fn render(&self) -> Vec<f32> {
        let n = self.cfg.obs_size;
        self.camera.render(&self.world, n, 0..n, self.cfg.supersample)
    }

    /// Turns the runner back towards the centre when it reaches the border moving outwards.
    fn steer_runner(&mut self) {
        let p = self.world.object(ObjectId(0)).pose;
        let limit = self.cfg.arena_half_size - self.cfg.border_width - self.shape().footprint_radius();
        let (vx, vy) = self.runner_vel;
        let out_x = p.x.abs() >= limit && p.x * vx > 0.0;
        let out_y = p.y.abs() >= limit && p.y * vy > 0.0;
        if out_x || out_y {
            let max = self.cfg.runner_turn_deg.to_radians();
            let turn = if max > 0.0 { self.turn_rng.random_range(-max..=max) } else { 0.0 };
            let heading = (-p.y).atan2(-p.x) + turn;
            let v = self.runner_speed();
            self.runner_vel = (v * heading.cos(), v * heading.sin());
            self.world.set_object_velocity(ObjectId(0), self.runner_vel.0, self.runner_vel.1);
        }
    }

    /// Has the robot caught the runner in the last step: its body touched the runner
    /// (`touched`), or with `catch_box` > 0 their centres lie within ±`catch_box` in x and y.
    fn caught(&self, touched: bool) -> bool {
        let b = self.cfg.catch_box;
        if b > 0.0 {
            let (p, q) = (self.world.robot_pose(), self.world.object(ObjectId(0)).pose);
            (p.x - q.x).abs() <= b && (p.y - q.y).abs() <= b
        } else {
            touched
        }
    }

    /// True when the robot's body touches the border line (has left the arena).
    fn left_arena(&self) -> bool {
        let p = self.world.robot_pose();
        let r = self.world.drive().body_radius;
        p.x.abs().max(p.y.abs()) + r >= self.cfg.arena_half_size - self.cfg.border_width
    }
}

impl Env for RobotPursuit {
    fn reset(&mut self, rng: &mut StageRng) -> Vec<f32> {
        let yaw = onboard::tilted_yaw(&self.cfg, rng);
        // away from the robot (+x), turned ±runner_heading_deg; or any direction
        let heading = if self.cfg.runner_heading_uniform {
            rng.random_range(0.0..std::f32::consts::TAU)
        } else if rng.random_bool(0.5) {
            self.cfg.runner_heading_deg.to_radians()
        } else {
            -self.cfg.runner_heading_deg.to_radians()
        };
        let turn_seed: u64 = rng.random();
        let robot = Pose2::new(-self.cfg.start_distance, 0.0, yaw);
        self.reset_to(robot, Pose2::new(0.0, 0.0, heading), turn_seed)
    }

    fn step(&mut self, action: usize) -> Result<Step, BenchError> {
        check_action("rp", action, PO_ACTIONS.len())?;
        let (l, r) = PO_ACTIONS[action];
        let k = self.cfg.scale();
        let contact = self.world.step(l * k, r * k, CONTROL_DT);
        self.steer_runner();
        self.steps += 1;
        let obs = self.render();
        let (count, a) = onboard::approach(&self.cfg, &obs, action == STOP);
        let (b, ending) = if self.caught(contact.touched[0]) {
            (10.0, Some(Ending::Caught))
        } else if self.left_arena() {
            (self.cfg.leave_reward, Some(Ending::LeftArena))
        } else if count < self.cfg.min_object_pixels {
            (self.cfg.lost_sight_reward, Some(Ending::LostSight))
        } else if self.steps >= self.cfg.timeout_steps {
            (self.cfg.timeout_reward, Some(Ending::Timeout))
        } else {
            (0.0, None)
        };
        let terminal = ending.is_some();
        let reward = if terminal && self.cfg.terminal_replaces_a { b } else { a + b };
        Ok(Step { obs, reward, terminal, truncated: false, ending })
    }

    fn set_task(&mut self, task: usize) -> Result<(), BenchError> {
        check_task("rp", task, 4)?;
        self.task = task;
        Ok(())
    }

    fn obs_shape(&self) -> ObsShape {
        ObsShape { height: self.cfg.obs_size, width: self.cfg.obs_size, channels: 3 }
    }

    fn n_actions(&self) -> usize {
        PO_ACTIONS.len()
    }

    fn scene(&self) -> Option<Scene> {
        let facts = SceneFacts {
            forward: PO_ACTIONS[FORWARD],
            turn: PO_ACTIONS[LEFT],
            actions: &PO_ACTIONS,
            object_velocities: vec![self.runner_vel],
            touch_bonus: 10.0,
            steps: self.steps,
        };
        Some(onboard::scene(&self.world, &self.cfg, facts))
    }

    fn camera_image(&self) -> Option<(usize, usize, Vec<f32>)> {
        Some(self.camera.full_image(&self.world, self.cfg.camera_size))
    }
}
