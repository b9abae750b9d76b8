//! What the three benchmarks share around their worlds: the robot's camera and how it
//! renders, the spawn yaw of PO and RP, their object-approach reward A, and the scene summary
//! scripted controllers read. Each benchmark file keeps what is its own (tasks, spawns,
//! terminals, rewards).

use super::{BenchConfig, CONTROL_DT, Scene, vision};
use crate::rng::StageRng;
use crate::sim::{Camera, CameraMount, DiffDrive, ImageRequest, RayCaster, Renderer, World};
use rand::Rng;
use std::ops::Range;

/// The robot's camera (its mount from the benchmark's config) and the CPU renderer.
pub(crate) struct OnboardCamera {
    mount: CameraMount,
    renderer: RayCaster,
}

impl OnboardCamera {
    /// The camera a resolved config describes (`camera_*`, `fov_deg`) and the light of its
    /// world (`light_direction`, `light_diffuse`, `ambient`, `sky_color`).
    pub fn new(cfg: &BenchConfig) -> OnboardCamera {
        let mount = CameraMount {
            forward: cfg.camera_forward.unwrap_or(0.0),
            height: cfg.camera_height,
            pitch: cfg.camera_pitch_deg.unwrap_or(0.0).to_radians(),
            fov: cfg.fov_deg.unwrap_or(50.0).to_radians(),
        };
        let sun = cfg.light_direction.and_then(|l| RayCaster::sun(l, cfg.light_diffuse, cfg.ambient, cfg.sky_color));
        OnboardCamera { mount, renderer: sun.unwrap_or_default() }
    }

    /// Rows `rows` of a `size`×`size` view of `world` with `supersample`² rays per pixel
    /// (HWC, quantised to 8 bits).
    pub fn render(&self, world: &World, size: usize, rows: Range<usize>, supersample: usize) -> Vec<f32> {
        let cam = Camera::on_robot(world.robot_pose(), &self.mount);
        let mut out = Vec::new();
        self.renderer.render(world, &cam, &ImageRequest { width: size, height: size, rows, supersample }, &mut out);
        out
    }

    /// The full `size`² camera image, for people to look at (`Env::camera_image`).
    pub fn full_image(&self, world: &World, size: usize) -> (usize, usize, Vec<f32>) {
        (size, size, self.render(world, size, 0..size, 1))
    }
}

/// The robot's drive under a resolved config: the default geometry with the turn-rate limit
/// `max_turn_rate` (0: none).
pub(crate) fn drive(cfg: &BenchConfig) -> DiffDrive {
    DiffDrive { max_turn_rate: (cfg.max_turn_rate > 0.0).then_some(cfg.max_turn_rate), ..DiffDrive::default() }
}

/// PO's and RP's spawn yaw: tilted ±`spawn_tilt_deg` (random sign) plus a uniform jitter of
/// ±`yaw_jitter_deg`, in that order of draws.
pub(crate) fn tilted_yaw(cfg: &BenchConfig, rng: &mut StageRng) -> f32 {
    let tilt = cfg.spawn_tilt_deg.unwrap_or(0.0).to_radians();
    let j = cfg.yaw_jitter_deg.to_radians();
    let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let jitter = if j > 0.0 { rng.random_range(-j..=j) } else { 0.0 };
    sign * tilt + jitter
}

/// PO's and RP's object observation of `obs`: the number of object pixels and the approach
/// term A (0.1·A when the action was the stop action, which would otherwise pay more than
/// pushing a light cube).
pub(crate) fn approach(cfg: &BenchConfig, obs: &[f32], stopped: bool) -> (usize, f32) {
    let (count, mu) = vision::object_pixels(obs, cfg.obs_size, cfg.saturation_threshold, cfg.object_column);
    let a = vision::approach_term(count, mu, cfg.obs_size);
    (count, if stopped { 0.1 * a } else { a })
}

/// What a scripted controller may know of a benchmark's scene besides the world.
pub(crate) struct SceneFacts {
    /// Wheel speeds of the forward action and of a turning action (before `speed_scale`).
    pub forward: (f32, f32),
    pub turn: (f32, f32),
    /// The benchmark's whole action table (before `speed_scale`).
    pub actions: &'static [(f32, f32)],
    /// Planar velocity of every object.
    pub object_velocities: Vec<(f32, f32)>,
    /// B of touching the object.
    pub touch_bonus: f32,
    /// Actions taken in the episode.
    pub steps: usize,
}

/// The privileged scene of `world` (`Env::scene`).
pub(crate) fn scene(world: &World, cfg: &BenchConfig, facts: SceneFacts) -> Scene {
    let k = cfg.scale();
    let d = world.drive();
    Scene {
        robot: world.robot_pose(),
        robot_radius: d.body_radius,
        objects: world.objects(),
        object_velocities: facts.object_velocities,
        ground: *world.ground(),
        touch_bonus: facts.touch_bonus,
        forward_step: facts.forward.0 * k * CONTROL_DT,
        turn_step: d.twist(facts.turn.0 * k, facts.turn.1 * k).1 * CONTROL_DT,
        action_turns: facts.actions.iter().map(|&(l, r)| d.twist(l * k, r * k).1 * CONTROL_DT).collect(),
        camera_ahead: cfg.camera_forward.unwrap_or(0.0),
        steps: facts.steps,
    }
}
