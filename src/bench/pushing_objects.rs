//! Pushing objects (PO, paper 2.1.2): approach a cube; push it if it is light, stop in front
//! of it if it is heavy. Tasks PO1..PO4: red, blue, green, yellow cubes; the tasks in
//! `heavy_tasks` (default 1 and 3) have a 20 kg cube, the others a light one.
//!
//! - Spawn: robot at the origin, the cube `cube_distance` (± `cube_distance_jitter`) ahead;
//!   the robot's yaw tilted ±`spawn_tilt_deg` away from it (random sign) plus a uniform
//!   jitter of ±`yaw_jitter_deg` (default 0: the authors' two exact spawn poses).
//! - Observation: `obs_size`² × 3 rendered directly with `supersample`² rays per pixel
//!   (level camera).
//! - Reward r = A + B. Object pixels: saturation > `saturation_threshold`; μx their mean
//!   column; A = 1 − |μx − W/2| / (W/2) (0 when none is seen), and 0.1·A for the stop action.
//!   Terminals, first that applies: touching the cube B = +10 (light) or −10 (heavy); fewer
//!   than `min_object_pixels` object pixels B = `lost_sight_reward` (paper −1); 30 actions
//!   B = 0.
//! - World: a floor of gray albedo `floor_gray` lit by the authors' sun (see
//!   `BenchConfig`); cube albedos `cube_colors`.
//! - Actions (v_L, v_R) × `speed_scale`: stop (0, 0), right (2, 0.4), left (0.4, 2),
//!   forward (1.2, 1.2).

use super::onboard::{self, OnboardCamera, SceneFacts};
use super::{check_action, check_task, BenchConfig, ValidBench, BenchError, BenchmarkId, Ending, Env, ObsShape, Scene, Step, CONTROL_DT};
use crate::rng::StageRng;
use crate::sim::{Ground, ObjectId, ObjectShape, ObjectSpec, Pose2, World};
use rand::Rng;

/// The paper's PO/RP wheel-speed table (m/s, before `speed_scale`): stop, right, left, forward.
pub const PO_ACTIONS: [(f32, f32); 4] = [(0.0, 0.0), (2.0, 0.4), (0.4, 2.0), (1.2, 1.2)];

/// Index of the stop action.
pub const STOP: usize = 0;
/// Index of the left-turn action.
pub const LEFT: usize = 2;
/// Index of the forward action.
pub const FORWARD: usize = 3;

/// What a person calls task `task` (0-based) of `cfg`: the cube's colour (a known colour's
/// name, `bench::colour_name`, else its RGB) and whether it is heavy.
pub fn task_name(task: usize, cfg: &BenchConfig) -> String {
    let Some(rgb) = cfg.cube_colors.get(task) else { return format!("task {}", task + 1) };
    format!("{} · {}", super::palette::colour_name(rgb), if cfg.is_heavy(task) { "heavy" } else { "light" })
}

/// The unsaturated gray floor of PO and RP (`floor_gray`).
pub(crate) fn floor(cfg: &BenchConfig) -> Ground {
    Ground::Plain { color: [cfg.floor_gray; 3] }
}

/// This benchmark's code, keying its stages (the shared code is `bench::COMPONENT`).
pub const COMPONENT: crate::fingerprint::Component =
    crate::fingerprint::Component { name: "bench/po", sources: &[file!()], crates: &[] };

/// The pushing-objects env.
pub struct PushingObjects {
    cfg: BenchConfig,
    task: usize,
    world: World,
    camera: OnboardCamera,
    steps: usize,
}

impl PushingObjects {
    /// A PO env on task 0; `cfg` is resolved for this benchmark and checked first
    /// (see [`BenchConfig::resolved`]).
    pub fn new(cfg: &BenchConfig) -> Result<Self, BenchError> {
        Ok(Self::from_valid(&cfg.check_for(BenchmarkId::Po)?))
    }

    /// The env of a config checked for this benchmark (a stage checks its config once).
    pub fn from_valid(cfg: &ValidBench) -> Self {
        let mut env = PushingObjects {
            cfg: BenchConfig::clone(cfg),
            task: 0,
            world: World::new(floor(cfg), onboard::drive(cfg), Pose2::default(), 1),
            camera: OnboardCamera::new(cfg),
            steps: 0,
        };
        env.reset_to(Pose2::default(), cfg.cube_distance);
        env
    }

    /// Starts an episode with the robot at `robot` and the cube `distance` ahead along +x
    /// of the origin (privileged; tests use it to construct states). Returns the first
    /// observation.
    pub fn reset_to(&mut self, robot: Pose2, distance: f32) -> Vec<f32> {
        let mut w = World::new(floor(&self.cfg), onboard::drive(&self.cfg), robot, self.cfg.substeps);
        let mass = if self.cfg.is_heavy(self.task) { self.cfg.heavy_mass } else { self.cfg.light_mass };
        w.add_object(ObjectSpec {
            shape: ObjectShape::Cube { size: self.cfg.cube_size },
            color: self.cfg.cube_colors[self.task],
            mass,
            pose: Pose2::new(distance, 0.0, 0.0),
            kinematic: false,
        });
        w.refresh();
        self.world = w;
        self.steps = 0;
        self.render()
    }

    /// The cube's current state.
    pub fn cube(&self) -> crate::sim::ObjectState {
        self.world.object(ObjectId(0))
    }

    fn render(&self) -> Vec<f32> {
        let n = self.cfg.obs_size;
        self.camera.render(&self.world, n, 0..n, self.cfg.supersample)
    }

    fn touch_bonus(&self) -> f32 {
        if self.cfg.is_heavy(self.task) { -10.0 } else { 10.0 }
    }
}

impl Env for PushingObjects {
    fn reset(&mut self, rng: &mut StageRng) -> Vec<f32> {
        let yaw = onboard::tilted_yaw(&self.cfg, rng);
        let dj = self.cfg.cube_distance_jitter;
        let scale = if dj > 0.0 { 1.0 + rng.random_range(-dj..=dj) } else { 1.0 };
        self.reset_to(Pose2::new(0.0, 0.0, yaw), self.cfg.cube_distance * scale)
    }

    fn step(&mut self, action: usize) -> Result<Step, BenchError> {
        check_action("po", action, PO_ACTIONS.len())?;
        let (l, r) = PO_ACTIONS[action];
        let k = self.cfg.scale();
        let contact = self.world.step(l * k, r * k, CONTROL_DT);
        self.steps += 1;
        let obs = self.render();
        let (count, a) = onboard::approach(&self.cfg, &obs, action == STOP);
        let (b, ending) = if contact.touched[0] {
            (self.touch_bonus(), Some(Ending::Touched))
        } else if count < self.cfg.min_object_pixels {
            (self.cfg.lost_sight_reward, Some(Ending::LostSight))
        } else if self.steps >= BenchmarkId::Po.eval_max_steps() {
            (0.0, Some(Ending::Timeout))
        } else {
            (0.0, None)
        };
        Ok(Step { obs, reward: a + b, terminal: ending.is_some(), truncated: false, ending })
    }

    fn set_task(&mut self, task: usize) -> Result<(), BenchError> {
        check_task("po", task, self.cfg.cube_colors.len())?;
        self.task = task;
        Ok(())
    }

    fn obs_shape(&self) -> ObsShape {
        ObsShape { height: self.cfg.obs_size, width: self.cfg.obs_size, channels: 3 }
    }

    fn n_actions(&self) -> usize {
        PO_ACTIONS.len()
    }

    fn n_tasks(&self) -> usize {
        self.cfg.cube_colors.len()
    }

    fn scene(&self) -> Option<Scene> {
        let facts = SceneFacts {
            forward: PO_ACTIONS[FORWARD],
            turn: PO_ACTIONS[LEFT],
            actions: &PO_ACTIONS,
            object_velocities: vec![(0.0, 0.0)],
            touch_bonus: self.touch_bonus(),
            steps: self.steps,
        };
        Some(onboard::scene(&self.world, &self.cfg, facts))
    }

    fn camera_image(&self) -> Option<(usize, usize, Vec<f32>)> {
        Some(self.camera.full_image(&self.world, self.cfg.camera_size))
    }
}
