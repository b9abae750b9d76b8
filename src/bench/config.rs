//! The parameters of the benchmarks: one struct for all three, with per-benchmark defaults.
//!
//! Parameters whose default depends on the benchmark (`speed_scale`, `fov_deg`,
//! `camera_forward`, `camera_pitch_deg`, `spawn_tilt_deg`, `light_direction`) are `Option`s:
//! absent means "the benchmark's default".
//! [`BenchConfig::resolved`] fills them in, so the resolved config serializes every value a
//! stage key needs. Each benchmark owns a subset of the parameters ([`BenchConfig::owned_by`]):
//! setting another's in a pipeline is an error that names the owned ones.
//! [`BenchConfig::check_for`] resolves and checks a config once into a [`ValidBench`], which
//! is what the envs are built from.

use super::palette::{PO_COLORS, PURE_GROUNDS, RP_COLORS, RP_SHAPES};
use super::vision::ObjectColumn;
use super::{BenchError, BenchmarkId};
use crate::sim::{ObjectShape, SUN_LF, SUN_PO_RP, towards_light};

/// Every parameter of the benchmarks (docs/simulator.md: the world, line following, pushing
/// objects, robot pursuit). Each default says where it comes from: the paper, or
/// the authors' public implementation (aidagroup/adiabatic-rl, file and line) where the
/// paper is silent; docs/simulator.md lists the values they replaced.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BenchConfig {
    /// Factor on the paper's wheel-speed tables (m/s). Default: LF 1.5 (the authors'
    /// `1.5*` on the table, LineFollowing.py:16), PO and RP 0.5 (their robot model drives at
    /// half the commanded speed: wheel_radius 0.032 on 0.016 m wheels).
    pub speed_scale: Option<f32>,
    /// PO/RP: s, the number of rays per pixel side when rendering the 20×20 observation
    /// directly (s = 5 is exactly the 100×100 image area-downsampled).
    pub supersample: usize,
    /// Side of the camera image in pixels (paper: 100; LF observes its middle 4 rows;
    /// `arlpipe sim` writes frames of this size).
    pub camera_size: usize,
    /// PO/RP: side of the observation in pixels (the paper's 20).
    pub obs_size: usize,
    /// Horizontal aperture of the camera (degrees). Default: PO/RP 50 (paper 2.1: the front
    /// camera's aperture), LF 171.887 = 3 rad (the authors' downward camera,
    /// 3pi_robot/model.sdf).
    pub fov_deg: Option<f32>,
    /// Height of the camera above the ground (m; the authors' 1.3 cm for both cameras).
    pub camera_height: f32,
    /// Distance of the camera ahead of the robot's centre (m). Default: LF 0.04, PO/RP
    /// 0.048 (the authors' models).
    pub camera_forward: Option<f32>,
    /// Camera pitch below the horizon (degrees). Default: LF 90 (straight down, the
    /// authors'), PO/RP 0 (level).
    pub camera_pitch_deg: Option<f32>,
    /// Physics sub-steps per control step of 1/15 s (paper: 15 Hz).
    pub substeps: u32,
    /// Largest yaw rate of the robot (rad/s): the wheel speeds give the body twist (v, ω),
    /// ω is clamped to ±this, v is kept. Default 1.0, all three benchmarks: gz-sim's
    /// DiffDrive limits the angular velocity of every robot of the authors to 1 rad/s
    /// (models/3pi_robot/model.sdf:888-902, models/po_models/3pi_front_cam_robot/
    /// model.sdf:918-932, models/cr_models/catcher_robot/model.sdf:889-903), so every
    /// turning action turns 3.82° per step. 0: no limit (this project before 2026-12-17:
    /// PO/RP turns 34°, LF 19° and 6.4° per step).
    pub max_turn_rate: f32,
    /// Direction the sun's light travels, as an sdf `<direction>` (z-up: planar x, y, then
    /// height). Default: PO/RP (1, 0, −0.7), from behind a robot facing +x, 35° high
    /// (catching_robot.sdf:40-52, pushing_objects.sdf); LF (−0.5, 0.1, −0.9)
    /// (colored_line_following.sdf:40-52). Before 2026-12-17: (0.4, 0.3, −1.0).
    pub light_direction: Option<[f32; 3]>,
    /// The sun's diffuse intensity: a surface of albedo c with normal n shows
    /// c·(`ambient` + `light_diffuse`·max(0, n·l)), each channel at most 1 (the authors'
    /// sun, diffuse 0.8, catching_robot.sdf:40-52; before 2026-12-17: 0.65).
    pub light_diffuse: f32,
    /// The ambient light (the authors' scene ambient 0.4, catching_robot.sdf,
    /// colored_line_following.sdf; before 2026-12-17: 0.35).
    pub ambient: f32,
    /// Colour of what no ray hits, unlit (sdformat's default background 0.7 gray: the
    /// authors' worlds have no `<scene>` element; before 2026-12-17: (0.78, 0.80, 0.84)).
    pub sky_color: [f32; 3],
    /// Spawn yaw tilt away from the target (degrees, random sign). Default: PO/RP 15
    /// (paper), LF 25 from the line's tangent (the authors' two LF spawns,
    /// LineFollowing.py:9-13).
    pub spawn_tilt_deg: Option<f32>,
    /// Uniform spawn yaw jitter ± this (degrees; 0: the authors' exact spawn poses).
    pub yaw_jitter_deg: f32,
    /// LF: radius of the circle line (m; the authors' 4).
    pub track_radius: f32,
    /// LF: width of the line (m; the authors' 0.2).
    pub line_width: f32,
    /// LF/RP: gray value of the black lines (0: the authors' black line).
    pub line_gray: f32,
    /// LF: the ground colours of LF1..LF4, linear RGB (the authors' pure (1,0,0),
    /// (0,0.5,0), (0,0,1), (1,1,0), colored_line_following.sdf:40-52, in the paper's task
    /// order red, green, blue, yellow; the authors ran red, blue, green, yellow,
    /// x-lf.bash): each task lights its own channels. Task names follow the colours.
    pub ground_colors: Vec<[f32; 3]>,
    /// LF: spawn points on the circle, 1 (angle 0, the authors' one point per task) or 2
    /// (angles 0 and π, drawn at random).
    pub spawn_points: usize,
    /// LF: gray value below which a pixel counts as the black line (the authors' 0.1).
    pub black_threshold: f32,
    /// LF: training episodes are truncated after this many steps (the paper's 25000).
    pub max_episode_steps: usize,
    /// LF: rows of the camera image one frame of the observation holds, centred on the
    /// image's middle (the paper's 4 middle rows; the authors' code keeps 2, rows 1-2 of its
    /// 4-row image, LineFollowing.py:72,99). The reward reads the middle 4 rows either way.
    /// Left out of a stage's parameters at its default, so stages from before it keep their
    /// meaning (and random streams).
    #[serde(skip_serializing_if = "is_paper_obs_rows")]
    pub obs_rows: usize,
    /// LF: a frame keeps every this-many-th column (1: the paper's whole 100-wide image; the
    /// authors' `[1:3, ::2, :]`, LineFollowing.py:72,99, keeps every 2nd). Must divide
    /// `camera_size`. Left out of a stage's parameters at its default.
    #[serde(skip_serializing_if = "is_one")]
    pub obs_column_stride: usize,
    /// LF: the last this-many frames are stacked along the rows, oldest first (the paper's and
    /// the authors' 3, LineFollowing.py:30); the first is repeated at an episode's start.
    /// Left out of a stage's parameters at its default.
    #[serde(skip_serializing_if = "is_paper_obs_frames")]
    pub obs_frames: usize,
    /// PO/RP: saturation above which a pixel belongs to the object (the authors' 0.3).
    pub saturation_threshold: f32,
    /// PO/RP: fewer object pixels than this means the object is out of sight. Default 1:
    /// lost sight is "only background pixels in the image" (paper 2.1.2; the authors' RP
    /// too, `csum < 1`, CatchingRobot.py:179); the authors' PO used 5 (PushingObjects.py:127),
    /// this project's default before 2026-12-24.
    pub min_object_pixels: usize,
    /// PO/RP: each object pixel's column in μx, the mean column of A = 1 − |μx − W/2| / (W/2):
    /// `index` (0..W−1, the authors', PushingObjects.py:121-125, CatchingRobot.py:165-167; a
    /// centred object earns A = 0.95) or `centre` (index + 0.5, this project before
    /// 2026-12-24: A = 1). Left out of a stage's parameters at its default.
    #[serde(skip_serializing_if = "is_index_column")]
    pub object_column: ObjectColumn,
    /// PO/RP: gray albedo of the floor (the authors' 0.3, models/po_models/*/model.sdf,
    /// models/cr_models/arena_ground_plane/model.sdf; before 2026-12-17: 0.55).
    pub floor_gray: f32,
    /// PO/RP: B of the step that loses sight of the object (paper: −1; the authors' PO
    /// paid 0, PushingObjects.py:129-132, their RP −10, CatchingRobot.py:179-182).
    pub lost_sight_reward: f32,
    /// PO: side of the cube (m; the authors' 0.1).
    pub cube_size: f32,
    /// PO: distance from the robot's centre to the cube's centre at spawn (m; the
    /// authors' 0.6: robot x 0.4, cube x 1.0).
    pub cube_distance: f32,
    /// PO: relative uniform jitter of `cube_distance` at spawn (0.1 = ±10 %; 0: the
    /// authors' fixed distance).
    pub cube_distance_jitter: f32,
    /// PO: mass of the "massless" cubes (kg): light enough to be pushed away freely.
    pub light_mass: f32,
    /// PO: mass of the massive cubes (kg; paper: 20): the robot cannot move them.
    pub heavy_mass: f32,
    /// PO: the cube albedo of each task, linear RGB, one per task: their number is PO's
    /// number of tasks. Default the authors' four, red (0.8, .1, .1), blue (.1, .1, .8),
    /// green (.1, .8, .1), yellow (.8, .8, .1) (models/po_models/*/model.sdf); more colours
    /// make longer task streams (the held-out scale check's 8 and 16 tasks,
    /// `pipelines/scale-check.yaml`). Before 2026-12-17: `PO_COLORS_BEFORE`.
    pub cube_colors: Vec<[f32; 3]>,
    /// PO: the tasks (1-based) whose cube is heavy. Default [1, 3]: heavy, light, heavy,
    /// light, as the authors' code (PushingObjects.py:13-17) and the paper's own Tables 1
    /// and 3 have it; the paper's text says [1, 4].
    pub heavy_tasks: Vec<usize>,
    /// RP: half the side of the square arena, to the outer edge of its border (m; the
    /// authors' 2.5).
    pub arena_half_size: f32,
    /// RP: width of the black border line (m).
    pub border_width: f32,
    /// RP: distance from the arena's centre to the robot at spawn (m; the authors' 1.2).
    pub start_distance: f32,
    /// RP: the runner albedo of RP1..RP4, linear RGB: the authors' red (1, .1, .1), green
    /// (.1, 1, .1), blue (.1, .1, 1), yellow (1, 1, .1) (models/cr_models/*_runner_robot/
    /// model.sdf:676-703). Task names follow the colours and shapes.
    pub runner_colors: Vec<[f32; 3]>,
    /// RP: the runner shape of RP1..RP4, each standing on the floor: the authors' 0.2 m
    /// cube, capsule of radius 0.1 and length 0.2 (0.4 m tall), sphere of radius 0.1,
    /// cylinder of radius 0.1 and length 0.2 (models/cr_models/*_runner_robot/
    /// model.sdf:676-703). YAML: `[{cube: {size: 0.2}}, {capsule: {radius: 0.1,
    /// half_height: 0.1}}, {sphere: {radius: 0.1}}, {cylinder: {radius: 0.1, half_height:
    /// 0.1}}]`. Before 2026-12-17: `RP_SHAPES_BEFORE`.
    pub runner_shapes: Vec<ObjectShape>,
    /// RP: B of the step that leaves the arena (paper: −1; the authors' −10,
    /// CatchingRobot.py:175-178).
    pub leave_reward: f32,
    /// RP: B of the `timeout_steps`-th action without a catch (paper and the authors: −10).
    pub timeout_reward: f32,
    /// RP: actions without a catch after which an episode ends with `timeout_reward`, in
    /// training and evaluation (paper: 80; the authors' RP script ran 30,
    /// `--max_steps_per_episode 30`, x-cr.bash:143, their timeout, CatchingRobot.py:183-186:
    /// a 30-step episode earns at most about 29 + 10, so RP returns of 50 cannot come from
    /// it). Left out of a stage's parameters at its default.
    #[serde(skip_serializing_if = "is_paper_timeout")]
    pub timeout_steps: usize,
    /// RP: the catch rule. 0 (default): the robot's body touches the runner (physics
    /// contact). > 0: the robot's and the runner's centres lie within ±this (m) of each
    /// other in x and in y (the authors' 0.21: `runner_collision_thickness` 0.42 / 2,
    /// CatchingRobot.py:53,169-171; their runners are visuals without collision).
    pub catch_box: f32,
    /// RP: on a terminal step the reward is B alone instead of A + B (false: the paper's
    /// r = A + B; true: the authors' RP, CatchingRobot.py:171-186).
    pub terminal_replaces_a: bool,
    /// RP: the runner's speed (m/s; the authors' 0.25).
    pub runner_speed: f32,
    /// RP: the runner's initial heading, ± this from the direction away from the robot
    /// (degrees, random sign; the authors' ±60).
    pub runner_heading_deg: f32,
    /// RP: draw the runner's initial heading uniformly from all directions instead.
    pub runner_heading_uniform: bool,
    /// RP: at the boundary the runner heads back to the centre turned by a uniform random
    /// angle of at most this (degrees; the authors' ±60).
    pub runner_turn_deg: f32,
}

impl Default for BenchConfig {
    fn default() -> Self {
        BenchConfig {
            speed_scale: None,
            supersample: 2,
            camera_size: 100,
            obs_size: 20,
            fov_deg: None,
            camera_height: 0.013,
            camera_forward: None,
            camera_pitch_deg: None,
            substeps: 4,
            max_turn_rate: 1.0,
            light_direction: None,
            light_diffuse: 0.8,
            ambient: 0.4,
            sky_color: [0.7; 3],
            spawn_tilt_deg: None,
            yaw_jitter_deg: 0.0,
            track_radius: 4.0,
            line_width: 0.2,
            line_gray: 0.0,
            ground_colors: PURE_GROUNDS.to_vec(),
            spawn_points: 1,
            black_threshold: 0.1,
            obs_rows: 4,
            obs_column_stride: 1,
            obs_frames: 3,
            max_episode_steps: 25_000,
            saturation_threshold: 0.3,
            min_object_pixels: 1,
            object_column: ObjectColumn::Index,
            floor_gray: 0.3,
            lost_sight_reward: -1.0,
            cube_size: 0.1,
            cube_distance: 0.6,
            cube_distance_jitter: 0.0,
            light_mass: 0.02,
            heavy_mass: 20.0,
            cube_colors: PO_COLORS.to_vec(),
            heavy_tasks: vec![1, 3],
            arena_half_size: 2.5,
            border_width: 0.03,
            start_distance: 1.2,
            runner_colors: RP_COLORS.to_vec(),
            runner_shapes: RP_SHAPES.to_vec(),
            leave_reward: -1.0,
            timeout_reward: -10.0,
            timeout_steps: 80,
            catch_box: 0.0,
            terminal_replaces_a: false,
            runner_speed: 0.25,
            runner_heading_deg: 60.0,
            runner_heading_uniform: false,
            runner_turn_deg: 60.0,
        }
    }
}

/// The defaults that differ per benchmark (the `Option` fields of [`BenchConfig`]).
struct PerBenchmark {
    speed_scale: f32,
    fov_deg: f32,
    camera_forward: f32,
    camera_pitch_deg: f32,
    spawn_tilt_deg: f32,
    light_direction: [f32; 3],
}

fn per_benchmark(id: BenchmarkId) -> PerBenchmark {
    match id {
        BenchmarkId::Lf => PerBenchmark {
            speed_scale: 1.5,
            fov_deg: 3.0f32.to_degrees(),
            camera_forward: 0.04,
            camera_pitch_deg: 90.0,
            spawn_tilt_deg: 25.0,
            light_direction: SUN_LF,
        },
        BenchmarkId::Po | BenchmarkId::Rp => PerBenchmark {
            speed_scale: 0.5,
            fov_deg: 50.0,
            camera_forward: 0.048,
            camera_pitch_deg: 0.0,
            spawn_tilt_deg: 15.0,
            light_direction: SUN_PO_RP,
        },
    }
}

fn invalid(name: &'static str, value: impl ToString, expected: &str) -> BenchError {
    BenchError::InvalidParam { name, value: value.to_string(), expected: expected.to_string() }
}

fn positive(name: &'static str, v: f32) -> Result<(), BenchError> {
    if v.is_finite() && v > 0.0 { Ok(()) } else { Err(invalid(name, v, "must be a finite number > 0")) }
}

fn in_range(name: &'static str, v: f32, lo: f32, hi: f32) -> Result<(), BenchError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(invalid(name, v, &format!("must lie in [{lo}, {hi}]")))
    }
}

fn count(name: &'static str, v: usize, lo: usize, hi: usize) -> Result<(), BenchError> {
    if (lo..=hi).contains(&v) { Ok(()) } else { Err(invalid(name, v, &format!("must lie in {lo}..={hi}"))) }
}

/// The parameters every benchmark uses: the robot, its camera and its spawn.
const SHARED: &[&str] = &[
    "speed_scale",
    "camera_size",
    "fov_deg",
    "camera_height",
    "camera_forward",
    "camera_pitch_deg",
    "substeps",
    "max_turn_rate",
    "light_direction",
    "light_diffuse",
    "ambient",
    "sky_color",
    "spawn_tilt_deg",
    "yaw_jitter_deg",
];
/// The paper's LF frame height (its middle 4 rows): left out of a stage's parameters.
fn is_paper_obs_rows(v: &usize) -> bool {
    *v == 4
}

/// The paper's whole image width (every column): left out of a stage's parameters.
fn is_one(v: &usize) -> bool {
    *v == 1
}

/// The authors' index columns (the default): left out of a stage's parameters.
fn is_index_column(v: &ObjectColumn) -> bool {
    *v == ObjectColumn::Index
}

/// The paper's RP timeout of 80 actions: left out of a stage's parameters.
fn is_paper_timeout(v: &usize) -> bool {
    *v == 80
}

/// The paper's 3 stacked frames: left out of a stage's parameters.
fn is_paper_obs_frames(v: &usize) -> bool {
    *v == 3
}

/// LF's own parameters.
const LF_OWN: &[&str] =
    &["track_radius", "line_width", "line_gray", "ground_colors", "spawn_points", "black_threshold", "max_episode_steps", "obs_rows", "obs_column_stride", "obs_frames"];
/// PO's own parameters.
const PO_OWN: &[&str] = &[
    "supersample",
    "obs_size",
    "saturation_threshold",
    "min_object_pixels",
    "object_column",
    "floor_gray",
    "lost_sight_reward",
    "cube_size",
    "cube_distance",
    "cube_distance_jitter",
    "light_mass",
    "heavy_mass",
    "cube_colors",
    "heavy_tasks",
];
/// RP's own parameters.
const RP_OWN: &[&str] = &[
    "supersample",
    "obs_size",
    "saturation_threshold",
    "min_object_pixels",
    "object_column",
    "floor_gray",
    "lost_sight_reward",
    "arena_half_size",
    "border_width",
    "line_gray",
    "start_distance",
    "runner_colors",
    "runner_shapes",
    "leave_reward",
    "timeout_reward",
    "timeout_steps",
    "catch_box",
    "terminal_replaces_a",
    "runner_speed",
    "runner_heading_deg",
    "runner_heading_uniform",
    "runner_turn_deg",
];

/// A config resolved for one benchmark and checked: what envs are built from, so a stage
/// checks its config once.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidBench {
    id: BenchmarkId,
    cfg: BenchConfig,
}

impl ValidBench {
    /// The benchmark it was checked for.
    pub fn id(&self) -> BenchmarkId {
        self.id
    }
}

impl std::ops::Deref for ValidBench {
    type Target = BenchConfig;
    fn deref(&self) -> &BenchConfig {
        &self.cfg
    }
}

impl BenchConfig {
    /// The parameters benchmark `id` uses (the others would change nothing but its key).
    pub fn owned_by(id: BenchmarkId) -> Vec<&'static str> {
        let own = match id {
            BenchmarkId::Lf => LF_OWN,
            BenchmarkId::Po => PO_OWN,
            BenchmarkId::Rp => RP_OWN,
        };
        SHARED.iter().chain(own).copied().collect()
    }

    /// Parses a pipeline's `bench: {id: {...}}` parameters: unknown names and names another
    /// benchmark owns are errors listing the ones `id` has; values are checked.
    pub fn from_params(id: BenchmarkId, params: &serde_json::Map<String, serde_json::Value>) -> Result<ValidBench, BenchError> {
        let owned = BenchConfig::owned_by(id);
        if let Some(k) = params.keys().find(|k| !owned.contains(&k.as_str())) {
            return Err(BenchError::NotOwned { benchmark: id.name(), name: k.clone(), owned: owned.join(", ") });
        }
        let cfg: BenchConfig = serde_json::from_value(serde_json::Value::Object(params.clone()))
            .map_err(|e| BenchError::Params(format!("benchmark {id} parameters: {e}")))?;
        cfg.check_for(id)
    }

    /// Resolves the defaults of `id` and checks every value.
    pub fn check_for(&self, id: BenchmarkId) -> Result<ValidBench, BenchError> {
        let cfg = self.resolved(id);
        cfg.check()?;
        Ok(ValidBench { id, cfg })
    }

    /// The config with every benchmark-dependent default of `id` filled in.
    pub fn resolved(&self, id: BenchmarkId) -> BenchConfig {
        let d = per_benchmark(id);
        BenchConfig {
            speed_scale: Some(self.speed_scale.unwrap_or(d.speed_scale)),
            fov_deg: Some(self.fov_deg.unwrap_or(d.fov_deg)),
            camera_forward: Some(self.camera_forward.unwrap_or(d.camera_forward)),
            camera_pitch_deg: Some(self.camera_pitch_deg.unwrap_or(d.camera_pitch_deg)),
            spawn_tilt_deg: Some(self.spawn_tilt_deg.unwrap_or(d.spawn_tilt_deg)),
            light_direction: Some(self.light_direction.unwrap_or(d.light_direction)),
            ..self.clone()
        }
    }

    /// Rejects every invalid value with an error naming the parameter, the value and the
    /// valid range.
    pub fn check(&self) -> Result<(), BenchError> {
        if let Some(s) = self.speed_scale {
            positive("speed_scale", s)?;
        }
        count("supersample", self.supersample, 1, 16)?;
        count("camera_size", self.camera_size, 4, 4096)?;
        count("obs_size", self.obs_size, 2, 1024)?;
        if let Some(f) = self.fov_deg {
            in_range("fov_deg", f, 1.0, 175.0)?;
        }
        in_range("camera_height", self.camera_height, 0.001, 1.0)?;
        if let Some(f) = self.camera_forward {
            in_range("camera_forward", f, 0.0, 0.2)?;
        }
        if let Some(p) = self.camera_pitch_deg {
            in_range("camera_pitch_deg", p, -60.0, 90.0)?;
        }
        count("substeps", self.substeps as usize, 1, 100)?;
        in_range("max_turn_rate", self.max_turn_rate, 0.0, 1000.0)?;
        if let Some(l) = self.light_direction
            && towards_light(l).is_none()
        {
            return Err(invalid("light_direction", format!("{l:?}"), "must be a nonzero vector [x, y, z] of finite numbers"));
        }
        in_range("light_diffuse", self.light_diffuse, 0.0, 1.0)?;
        in_range("ambient", self.ambient, 0.0, 1.0)?;
        if self.sky_color.iter().any(|c| !(0.0..=1.0).contains(c)) {
            return Err(invalid("sky_color", format!("{:?}", self.sky_color), "must be a colour [r, g, b], each channel in [0, 1]"));
        }
        if let Some(t) = self.spawn_tilt_deg {
            in_range("spawn_tilt_deg", t, 0.0, 90.0)?;
        }
        in_range("yaw_jitter_deg", self.yaw_jitter_deg, 0.0, 90.0)?;
        positive("track_radius", self.track_radius)?;
        if !(self.line_width.is_finite() && self.line_width > 0.0 && self.line_width < self.track_radius) {
            return Err(invalid("line_width", self.line_width, "must be > 0 and below track_radius"));
        }
        in_range("line_gray", self.line_gray, 0.0, 1.0)?;
        if self.ground_colors.len() != 4 || self.ground_colors.iter().flatten().any(|c| !(0.0..=1.0).contains(c)) {
            return Err(invalid("ground_colors", format!("{:?}", self.ground_colors), "must be 4 colours [r, g, b], each channel in [0, 1]"));
        }
        count("spawn_points", self.spawn_points, 1, 2)?;
        in_range("black_threshold", self.black_threshold, 0.0, 1.0)?;
        count("max_episode_steps", self.max_episode_steps, 1, usize::MAX)?;
        count("obs_rows", self.obs_rows, 1, self.camera_size)?;
        count("obs_frames", self.obs_frames, 1, 16)?;
        count("obs_column_stride", self.obs_column_stride, 1, self.camera_size)?;
        if !self.camera_size.is_multiple_of(self.obs_column_stride) {
            return Err(invalid(
                "obs_column_stride",
                self.obs_column_stride,
                &format!("must divide camera_size = {} (a frame keeps camera_size / obs_column_stride columns)", self.camera_size),
            ));
        }
        in_range("saturation_threshold", self.saturation_threshold, 0.0, 1.0)?;
        count("min_object_pixels", self.min_object_pixels, 0, self.obs_size * self.obs_size)?;
        in_range("floor_gray", self.floor_gray, 0.0, 1.0)?;
        in_range("lost_sight_reward", self.lost_sight_reward, -100.0, 100.0)?;
        positive("cube_size", self.cube_size)?;
        positive("cube_distance", self.cube_distance)?;
        in_range("cube_distance_jitter", self.cube_distance_jitter, 0.0, 0.9)?;
        positive("light_mass", self.light_mass)?;
        positive("heavy_mass", self.heavy_mass)?;
        if !(1..=64).contains(&self.cube_colors.len()) || self.cube_colors.iter().flatten().any(|c| !(0.0..=1.0).contains(c)) {
            return Err(invalid("cube_colors", format!("{:?}", self.cube_colors), "must be 1 to 64 colours [r, g, b], each channel in [0, 1]"));
        }
        let n = self.cube_colors.len();
        if let Some(t) = self.heavy_tasks.iter().find(|t| !(1..=n).contains(*t)) {
            return Err(invalid("heavy_tasks", t, &format!("must list tasks in 1..={n} (one per cube colour)")));
        }
        positive("arena_half_size", self.arena_half_size)?;
        if !(self.border_width.is_finite() && self.border_width > 0.0 && self.border_width < self.arena_half_size) {
            return Err(invalid("border_width", self.border_width, "must be > 0 and below arena_half_size"));
        }
        if !(self.start_distance.is_finite() && self.start_distance >= 0.0 && self.start_distance < self.arena_half_size) {
            return Err(invalid("start_distance", self.start_distance, "must be >= 0 and below arena_half_size"));
        }
        if self.runner_colors.len() != 4 || self.runner_colors.iter().flatten().any(|c| !(0.0..=1.0).contains(c)) {
            return Err(invalid("runner_colors", format!("{:?}", self.runner_colors), "must be 4 colours [r, g, b], each channel in [0, 1]"));
        }
        let too_big = |s: &ObjectShape| s.dimensions().iter().any(|d| !(d.is_finite() && *d > 0.0 && *d <= 1.0));
        if self.runner_shapes.len() != 4 || self.runner_shapes.iter().any(too_big) {
            return Err(invalid(
                "runner_shapes",
                format!("{:?}", self.runner_shapes),
                "must be 4 shapes ({cube: {size}}, {capsule: {radius, half_height}}, {sphere: {radius}} or {cylinder: {radius, half_height}}), every dimension in (0, 1] m",
            ));
        }
        in_range("leave_reward", self.leave_reward, -100.0, 100.0)?;
        in_range("timeout_reward", self.timeout_reward, -100.0, 100.0)?;
        count("timeout_steps", self.timeout_steps, 1, 1_000_000)?;
        in_range("catch_box", self.catch_box, 0.0, self.arena_half_size)?;
        in_range("runner_speed", self.runner_speed, 0.0, 10.0)?;
        in_range("runner_heading_deg", self.runner_heading_deg, 0.0, 180.0)?;
        in_range("runner_turn_deg", self.runner_turn_deg, 0.0, 180.0)?;
        Ok(())
    }

    /// The resolved speed scale (call on a [`BenchConfig::resolved`] config).
    pub(crate) fn scale(&self) -> f32 {
        self.speed_scale.unwrap_or(1.0)
    }

    /// The number of tasks of benchmark `id` under this config: PO has one per cube colour,
    /// LF and RP the paper's four.
    pub fn n_tasks(&self, id: BenchmarkId) -> usize {
        match id {
            BenchmarkId::Po => self.cube_colors.len(),
            BenchmarkId::Lf | BenchmarkId::Rp => id.n_tasks(),
        }
    }

    /// PO: is the cube of task `task` (0-based) heavy?
    pub fn is_heavy(&self, task: usize) -> bool {
        self.heavy_tasks.contains(&(task + 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolved_defaults_differ_per_benchmark_and_serialize_fully() {
        let c = BenchConfig::default();
        assert_eq!(c.resolved(BenchmarkId::Lf).speed_scale, Some(1.5));
        assert_eq!(c.resolved(BenchmarkId::Lf).camera_pitch_deg, Some(90.0));
        assert_eq!(c.resolved(BenchmarkId::Po).camera_pitch_deg, Some(0.0));
        let json = serde_json::to_value(c.resolved(BenchmarkId::Rp)).unwrap();
        assert!(json.as_object().unwrap().values().all(|v| !v.is_null()));
        let back: BenchConfig = serde_json::from_value(json).unwrap();
        assert_eq!(back, c.resolved(BenchmarkId::Rp));
        assert_eq!(c.resolved(BenchmarkId::Po).resolved(BenchmarkId::Po), c.resolved(BenchmarkId::Po));
    }

    #[test]
    fn invalid_values_name_the_parameter_and_unknown_keys_are_errors() {
        let e = BenchConfig { speed_scale: Some(-1.0), ..Default::default() }.check().unwrap_err();
        assert!(e.to_string().contains("speed_scale") && e.to_string().contains("-1"), "{e}");
        let e = BenchConfig { camera_size: 0, ..Default::default() }.check().unwrap_err();
        assert!(e.to_string().contains("camera_size"), "{e}");
        let e = BenchConfig { supersample: 0, ..Default::default() }.check().unwrap_err();
        assert!(e.to_string().contains("supersample"), "{e}");
        assert!(serde_json::from_str::<BenchConfig>(r#"{"speed_scal": 1.0}"#).is_err());
        assert!(BenchConfig::default().check().is_ok());
    }

    #[test]
    fn each_new_parameter_is_checked_and_named_in_its_error() {
        let d = BenchConfig::default;
        let cases = [
            (BenchConfig { max_turn_rate: -1.0, ..d() }, "max_turn_rate"),
            (BenchConfig { max_turn_rate: f32::NAN, ..d() }, "max_turn_rate"),
            (BenchConfig { light_direction: Some([0.0; 3]), ..d() }, "light_direction"),
            (BenchConfig { light_direction: Some([f32::INFINITY, 0.0, -1.0]), ..d() }, "light_direction"),
            (BenchConfig { light_diffuse: 1.5, ..d() }, "light_diffuse"),
            (BenchConfig { ambient: -0.1, ..d() }, "ambient"),
            (BenchConfig { sky_color: [1.2, 0.0, 0.0], ..d() }, "sky_color"),
            (BenchConfig { floor_gray: 2.0, ..d() }, "floor_gray"),
            (BenchConfig { lost_sight_reward: f32::NAN, ..d() }, "lost_sight_reward"),
            (BenchConfig { runner_colors: RP_COLORS[..3].to_vec(), ..d() }, "runner_colors"),
            (BenchConfig { runner_shapes: vec![ObjectShape::Sphere { radius: 0.0 }; 4], ..d() }, "runner_shapes"),
            (BenchConfig { runner_shapes: RP_SHAPES[..2].to_vec(), ..d() }, "runner_shapes"),
            (BenchConfig { leave_reward: 1000.0, ..d() }, "leave_reward"),
            (BenchConfig { timeout_steps: 0, ..d() }, "timeout_steps"),
            (BenchConfig { timeout_reward: f32::INFINITY, ..d() }, "timeout_reward"),
            (BenchConfig { catch_box: -0.1, ..d() }, "catch_box"),
        ];
        for (cfg, name) in cases {
            let e = cfg.check().unwrap_err();
            assert!(matches!(e, BenchError::InvalidParam { name: n, .. } if n == name), "{name}: {e}");
            assert!(e.to_string().contains("must"), "{e}");
        }
        // 0 switches the turn limit off, a catch box of 0 is physics contact
        assert!(BenchConfig { max_turn_rate: 0.0, catch_box: 0.21, ..d() }.check().is_ok());
        // the sun per benchmark; shapes read as YAML/JSON writes them, unknown fields are errors
        assert_eq!(d().resolved(BenchmarkId::Lf).light_direction, Some(SUN_LF));
        assert_eq!(d().resolved(BenchmarkId::Rp).light_direction, Some(SUN_PO_RP));
        let c: BenchConfig = serde_json::from_str(
            r#"{"runner_shapes": [{"cube": {"size": 0.1}}, {"capsule": {"radius": 0.04, "half_height": 0.03}}, {"sphere": {"radius": 0.05}}, {"cylinder": {"radius": 0.045, "half_height": 0.05}}]}"#,
        )
        .unwrap();
        assert_eq!(c.runner_shapes[1], ObjectShape::Capsule { radius: 0.04, half_height: 0.03 });
        assert!(serde_json::from_str::<BenchConfig>(r#"{"runner_shapes": [{"cube": {"side": 0.1}}]}"#).is_err());
        assert!(serde_json::from_str::<BenchConfig>(r#"{"runner_shapes": [{"cone": {"radius": 0.1}}]}"#).is_err());
    }

    #[test]
    fn every_parameter_belongs_to_a_benchmark_and_others_are_errors() {
        let all = serde_json::to_value(BenchConfig::default()).unwrap();
        for name in all.as_object().unwrap().keys() {
            assert!(BenchmarkId::ALL.iter().any(|&id| BenchConfig::owned_by(id).contains(&name.as_str())), "{name} belongs to no benchmark");
        }
        let mut p = serde_json::Map::new();
        p.insert("track_radius".into(), serde_json::json!(1.0));
        assert!(BenchConfig::from_params(BenchmarkId::Lf, &p).is_ok());
        let e = BenchConfig::from_params(BenchmarkId::Po, &p).unwrap_err().to_string();
        assert!(e.contains("`track_radius`") && e.contains("po") && e.contains("cube_size"), "{e}");
        let mut p = serde_json::Map::new();
        p.insert("cube_size".into(), serde_json::json!(-1.0));
        assert!(BenchConfig::from_params(BenchmarkId::Po, &p).unwrap_err().to_string().contains("cube_size"));
    }
}
