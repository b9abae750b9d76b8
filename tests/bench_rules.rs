//! Reward and terminal rules of LF, PO and RP on constructed states, observation shapes and
//! the 8-bit quantisation, what the cameras show, bit-exact replay, and errors for bad
//! inputs.

use arlpipe::bench::vision::{approach_term, object_pixels};
use arlpipe::bench::{
    make_env, rollout, BenchConfig, BenchError, BenchmarkId, Env, LineFollowing, Policy, PushingObjects, RandomPolicy,
    RobotPursuit, ScriptedPolicy, PO_COLORS, PURE_GROUNDS, RP_COLORS, RP_SHAPES,
};
use arlpipe::rng::rng_from_seed;
use arlpipe::sim::{ObjectShape, Pose2, quantise};
use std::f32::consts::FRAC_PI_2;

fn resolved(id: BenchmarkId, cfg: BenchConfig) -> BenchConfig {
    let c = cfg.resolved(id);
    c.check().expect("valid config");
    c
}

const FORWARD: usize = 3;
const STOP: usize = 0;

#[test]
fn observation_shapes_are_lf_12x100x3_and_po_rp_20x20x3_with_8_bit_values() {
    let mut rng = rng_from_seed(1);
    for (id, (h, w)) in [(BenchmarkId::Lf, (12, 100)), (BenchmarkId::Po, (20, 20)), (BenchmarkId::Rp, (20, 20))] {
        let mut env = make_env(id, &BenchConfig::default()).unwrap();
        let shape = env.obs_shape();
        assert_eq!((shape.height, shape.width, shape.channels), (h, w, 3), "{id}");
        assert_eq!(env.n_actions(), id.n_actions());
        let obs = env.reset(&mut rng);
        let step = env.step(1).unwrap();
        for o in [obs, step.obs] {
            assert_eq!(o.len(), shape.len(), "{id}");
            for v in o {
                assert!((0.0..=1.0).contains(&v) && ((v * 255.0).round() - v * 255.0).abs() < 1e-3, "{id}: {v}");
                assert_eq!(((v * 255.0).round() as u8) as f32 / 255.0, v, "{id}: u8 round trip of {v}");
            }
        }
    }
}

#[test]
fn lf_first_observation_repeats_the_first_slice_three_times() {
    let mut env = make_env(BenchmarkId::Lf, &BenchConfig::default()).unwrap();
    let obs = env.reset(&mut rng_from_seed(4));
    let slice = 4 * 100 * 3;
    assert_eq!(obs[..slice], obs[slice..2 * slice]);
    assert_eq!(obs[..slice], obs[2 * slice..]);
    let next = env.step(2).unwrap().obs;
    assert_eq!(next[..slice], obs[..slice], "the oldest slice moves up");
}

/// LF's input as the authors' code fed it (issue 35): 2 middle rows, every 2nd column, 3
/// frames = 6 × 50 × 3 = 900 values, each frame the camera image's own pixels; the reward is
/// the paper's either way.
#[test]
fn lf_input_of_the_authors_is_2_middle_rows_of_every_2nd_column_3_frames_900_values() {
    let cfg = BenchConfig { obs_rows: 2, obs_column_stride: 2, ..BenchConfig::default() };
    let mut env = make_env(BenchmarkId::Lf, &cfg).unwrap();
    let shape = env.obs_shape();
    assert_eq!((shape.height, shape.width, shape.channels, shape.len()), (6, 50, 3, 900));
    let obs = env.reset(&mut rng_from_seed(4));
    assert_eq!(obs.len(), 900);
    let (n, _, image) = env.camera_image().unwrap();
    let frame: Vec<f32> = (n / 2 - 1..n / 2 + 1).flat_map(|r| (0..n).step_by(2).flat_map(move |c| (0..3).map(move |ch| (r, c, ch)))).map(|(r, c, ch)| image[(r * n + c) * 3 + ch]).collect();
    assert_eq!(obs[..300], frame[..], "the first frame is rows 49-50, even columns, of the camera image");
    assert_eq!(obs[..300], obs[600..], "the first frame is repeated at the start");
    // The reward reads the middle 4 rows at full width as with the paper's input.
    let mut paper = make_env(BenchmarkId::Lf, &BenchConfig::default()).unwrap();
    paper.reset(&mut rng_from_seed(4));
    let (a, b) = (env.step(2).unwrap(), paper.step(2).unwrap());
    assert_eq!((a.reward, a.terminal), (b.reward, b.terminal));
    // Bad values are errors naming the parameter and its range.
    for (bad, name) in [
        (BenchConfig { obs_column_stride: 3, ..BenchConfig::default() }, "obs_column_stride"),
        (BenchConfig { obs_rows: 0, ..BenchConfig::default() }, "obs_rows"),
        (BenchConfig { obs_rows: 101, ..BenchConfig::default() }, "obs_rows"),
        (BenchConfig { obs_frames: 0, ..BenchConfig::default() }, "obs_frames"),
    ] {
        let e = make_env(BenchmarkId::Lf, &bad).err().expect("invalid").to_string();
        assert!(e.contains(&format!("`{name}`")), "{e}");
    }
}

#[test]
fn lf_centred_line_edge_pays_about_1_and_a_lost_line_pays_minus_1_and_ends() {
    // a nearly straight line: the robot straddles its left (inner) edge, heading along it
    let cfg = resolved(BenchmarkId::Lf, BenchConfig { track_radius: 500.0, ..BenchConfig::default() });
    let mut env = LineFollowing::new(&cfg).unwrap();
    env.reset_to(Pose2::new(500.0 - cfg.line_width * 0.5, 0.0, FRAC_PI_2));
    let step = env.step(2).unwrap();
    assert!(!step.terminal && step.reward > 0.97 && step.reward <= 1.0, "{step:?}");
    // at the centre of the circle the line is far out of view
    let cfg = resolved(BenchmarkId::Lf, BenchConfig::default());
    let mut env = LineFollowing::new(&cfg).unwrap();
    env.reset_to(Pose2::new(0.0, 0.0, 0.0));
    let step = env.step(2).unwrap();
    assert!(step.terminal && !step.truncated);
    assert_eq!(step.reward, -1.0);
}

#[test]
fn lf_episodes_are_truncated_at_max_episode_steps() {
    let cfg = resolved(BenchmarkId::Lf, BenchConfig { max_episode_steps: 3, track_radius: 500.0, ..BenchConfig::default() });
    let mut env = LineFollowing::new(&cfg).unwrap();
    env.reset_to(Pose2::new(500.0 - cfg.line_width * 0.5, 0.0, FRAC_PI_2));
    let flags: Vec<bool> = (0..3).map(|_| env.step(2).unwrap().truncated).collect();
    assert_eq!(flags, [false, false, true]);
}

/// PO: the robot at the origin facing the cube whose near face is half a forward step away.
fn po_touch(task: usize) -> (f32, bool, f32) {
    let cfg = resolved(BenchmarkId::Po, BenchConfig::default());
    let mut env = PushingObjects::new(&cfg).unwrap();
    env.set_task(task).unwrap();
    let step_len = 1.2 * cfg.speed_scale.unwrap() / 15.0;
    env.reset_to(Pose2::default(), 0.0475 + cfg.cube_size * 0.5 + 0.5 * step_len);
    let before = env.cube().pose.x;
    let step = env.step(FORWARD).unwrap();
    (step.reward, step.terminal, env.cube().pose.x - before)
}

#[test]
fn po_touching_a_light_cube_pays_10_and_moves_it_a_heavy_one_costs_10_and_stays() {
    let cfg = BenchConfig::default();
    for light in (0..4).filter(|&t| !cfg.is_heavy(t)) {
        let (r, terminal, moved) = po_touch(light);
        assert!(terminal && r > 9.0 && r <= 11.0, "PO{}: r = {r}", light + 1);
        assert!(moved > 2e-3, "PO{}: the light cube moved {moved} m", light + 1);
    }
    for heavy in (0..4).filter(|&t| cfg.is_heavy(t)) {
        let (r, terminal, moved) = po_touch(heavy);
        assert!(terminal && (-10.0..=-9.0).contains(&r), "PO{}: r = {r}", heavy + 1);
        assert!(moved.abs() < 5e-4, "PO{}: the heavy cube moved {moved} m", heavy + 1);
    }
}

#[test]
fn po_losing_sight_costs_1_stop_pays_a_tenth_of_a_and_30_actions_end_the_episode() {
    let cfg = resolved(BenchmarkId::Po, BenchConfig::default());
    let mut env = PushingObjects::new(&cfg).unwrap();
    env.reset_to(Pose2::new(0.0, 0.0, std::f32::consts::PI), 0.3);
    let step = env.step(FORWARD).unwrap();
    assert!(step.terminal);
    assert_eq!(step.reward, -1.0);
    env.reset_to(Pose2::new(0.0, 0.0, 0.05), 0.6);
    for t in 1..=30 {
        let step = env.step(STOP).unwrap();
        let (n, mu) = object_pixels(&step.obs, 20, cfg.saturation_threshold, cfg.object_column);
        assert!(n >= 5);
        assert!((step.reward - 0.1 * approach_term(n, mu, 20)).abs() < 1e-6, "stop earns 0.1 A");
        assert_eq!(step.terminal, t == 30, "step {t}");
    }
}

#[test]
fn rp_catching_pays_10_leaving_the_arena_costs_1_and_80_actions_cost_10() {
    let cfg = resolved(BenchmarkId::Rp, BenchConfig::default());
    let mut env = RobotPursuit::new(&cfg).unwrap();
    // the runner comes towards the robot, just ahead of it
    let gap = cfg.runner_shapes[0].footprint_radius() + 0.0475 + 0.05;
    env.reset_to(Pose2::new(-gap, 0.0, 0.0), Pose2::new(0.0, 0.0, std::f32::consts::PI), 1);
    let step = env.step(FORWARD).unwrap();
    assert!(step.terminal && step.reward > 9.0, "{step:?}");
    // one forward step carries the body onto the border line while the runner is in view
    let step_len = 1.2 * cfg.speed_scale.unwrap() / 15.0;
    let y = cfg.arena_half_size - cfg.border_width - 0.0475 - 0.5 * step_len;
    env.reset_to(Pose2::new(0.3, y, FRAC_PI_2), Pose2::new(0.3, y + 0.3, FRAC_PI_2), 1);
    let step = env.step(FORWARD).unwrap();
    let (n, mu) = object_pixels(&step.obs, 20, cfg.saturation_threshold, cfg.object_column);
    assert!(n >= cfg.min_object_pixels, "the runner is in sight ({n} pixels)");
    assert!(step.terminal && (step.reward - (approach_term(n, mu, 20) - 1.0)).abs() < 1e-5, "{}", step.reward);
    // a runner that stands still, watched for 80 actions
    let cfg = resolved(BenchmarkId::Rp, BenchConfig { runner_speed: 0.0, ..BenchConfig::default() });
    let mut env = RobotPursuit::new(&cfg).unwrap();
    env.reset_to(Pose2::new(-0.45, 0.0, 0.0), Pose2::default(), 1);
    for t in 1..=80 {
        let step = env.step(STOP).unwrap();
        assert_eq!(step.terminal, t == 80, "step {t}");
        if t == 80 {
            assert!((-10.0..-9.8).contains(&step.reward), "{}", step.reward);
        } else {
            assert!((0.0..=0.1).contains(&step.reward));
        }
    }
}

#[test]
fn rp_runner_moves_and_stays_inside_the_arena() {
    let cfg = resolved(BenchmarkId::Rp, BenchConfig::default());
    let mut env = RobotPursuit::new(&cfg).unwrap();
    env.reset_to(Pose2::new(-0.45, 0.0, 0.0), Pose2::new(0.0, 0.0, 0.7), 9);
    let start = env.runner().pose;
    for _ in 0..300 {
        env.step(STOP).unwrap();
        let p = env.runner().pose;
        assert!(p.x.abs() < cfg.arena_half_size && p.y.abs() < cfg.arena_half_size, "{p:?}");
    }
    let end = env.runner().pose;
    assert!((end.x - start.x).abs() + (end.y - start.y).abs() > 0.05);
}

/// Everything an episode produces, as bits.
fn trajectory(id: BenchmarkId, task: usize, seed: u64) -> (Vec<u32>, Vec<u32>, Vec<u8>) {
    let mut env = make_env(id, &BenchConfig::default()).unwrap();
    env.set_task(task).unwrap();
    let mut rng = rng_from_seed(seed);
    let policy = RandomPolicy::new(env.n_actions());
    let (mut obs_bits, mut rewards, mut flags) = (Vec::new(), Vec::new(), Vec::new());
    let mut poses = Vec::new();
    obs_bits.extend(env.reset(&mut rng).iter().map(|v| v.to_bits()));
    for _ in 0..60 {
        let step = env.step(policy.sample(&mut rng)).unwrap();
        obs_bits.extend(step.obs.iter().map(|v| v.to_bits()));
        rewards.push(step.reward.to_bits());
        flags.push(step.terminal as u8);
        let s = env.scene().unwrap();
        poses.extend([s.robot.x.to_bits(), s.robot.y.to_bits(), s.robot.yaw.to_bits()]);
        if step.terminal || step.truncated {
            obs_bits.extend(env.reset(&mut rng).iter().map(|v| v.to_bits()));
        }
    }
    rewards.extend(poses);
    (obs_bits, rewards, flags)
}

#[test]
fn same_seed_replays_bit_exactly_for_every_benchmark() {
    for id in BenchmarkId::ALL {
        let a = trajectory(id, 1, 11);
        let b = trajectory(id, 1, 11);
        assert!(a == b, "{id}: two runs with the same seed differ");
        assert!(trajectory(id, 1, 12) != a, "{id}: another seed gives another trajectory");
    }
}

#[test]
fn bad_inputs_are_errors_that_name_the_valid_choices() {
    let e = "gazebo".parse::<BenchmarkId>().unwrap_err().to_string();
    assert!(e.contains("lf, po, rp"), "{e}");
    let e = make_env(BenchmarkId::Po, &BenchConfig { speed_scale: Some(-0.5), ..BenchConfig::default() }).err().unwrap();
    assert!(matches!(e, BenchError::InvalidParam { name: "speed_scale", .. }), "{e}");
    let e = make_env(BenchmarkId::Lf, &BenchConfig { camera_size: 0, ..BenchConfig::default() }).err().unwrap();
    assert!(e.to_string().contains("camera_size"), "{e}");
    let mut env = make_env(BenchmarkId::Rp, &BenchConfig::default()).unwrap();
    let e = env.set_task(4).unwrap_err().to_string();
    assert!(e.contains("task 5") && e.contains("1..=4"), "{e}");
    let e = env.step(4).unwrap_err().to_string();
    assert!(e.contains("action 4") && e.contains("0..4"), "{e}");
    let mut lf = make_env(BenchmarkId::Lf, &BenchConfig::default()).unwrap();
    assert!(lf.step(5).is_err() && lf.step(4).is_ok());
}

#[test]
fn lf_pure_grounds_light_only_their_own_channels_and_the_line_is_black() {
    let cfg = resolved(BenchmarkId::Lf, BenchConfig::default());
    let mut env = LineFollowing::new(&cfg).unwrap();
    for (task, ground) in PURE_GROUNDS.iter().enumerate() {
        env.set_task(task).unwrap();
        let obs = env.reset_to(Pose2::new(cfg.track_radius, 0.0, FRAC_PI_2));
        let (mut lit, mut black) = (0, 0);
        for p in obs.chunks_exact(3) {
            for c in 0..3 {
                if ground[c] == 0.0 {
                    assert_eq!(p[c], 0.0, "LF{}: channel {c} leaks into the {ground:?} ground", task + 1);
                }
            }
            lit += (p.iter().sum::<f32>() > 0.0) as usize;
            black += (p.iter().all(|&v| v == 0.0)) as usize;
        }
        assert!(lit > 0 && black > 0, "LF{}: the view shows ground ({lit}) and line ({black})", task + 1);
    }
}

#[test]
fn po_every_observation_differs_until_the_cube_is_touched() {
    // the old camera showed the last 4 frames before contact identical: no policy could tell
    // when to stop before a heavy cube
    let mut env = make_env(BenchmarkId::Po, &BenchConfig::default()).unwrap();
    let cfg = BenchConfig::default();
    for task in 0..4 {
        env.set_task(task).unwrap();
        let mut frames: Vec<Vec<f32>> = Vec::new();
        let mut rng = rng_from_seed(7);
        let ep = rollout(env.as_mut(), &mut ScriptedPolicy::new(BenchmarkId::Po), &mut rng, 30, |_, obs, _| frames.push(obs.to_vec())).unwrap();
        // up to the touch (light) or the stop in front of the cube (heavy)
        let moving = ep.actions.iter().position(|&a| a == STOP).unwrap_or(ep.actions.len());
        assert!(moving >= 8, "PO{}: {moving} moving steps", task + 1);
        for t in 1..=moving {
            assert_ne!(frames[t], frames[t - 1], "PO{}: observations {} and {t} are identical", task + 1, t - 1);
        }
        // a light cube is pushed (B = +10 ends the episode), a heavy one never touched
        let last = *ep.rewards.last().unwrap();
        if cfg.is_heavy(task) {
            assert!(ep.rewards.len() == 30 && last > -5.0, "PO{}: {} steps, last reward {last}", task + 1, ep.rewards.len());
        } else {
            assert!(ep.terminal && last > 5.0, "PO{}: last reward {last}", task + 1);
        }
    }
}

/// PO's tasks are its cube colours: more colours make more tasks, each showing its own
/// colour, with heavy tasks among any of them; the resolved parameters hold the colours,
/// the default four too.
#[test]
fn po_has_one_task_per_cube_colour_and_the_resolved_parameters_hold_them() {
    let default = serde_json::to_value(BenchConfig::default().resolved(BenchmarkId::Po)).unwrap();
    assert_eq!(default["cube_colors"], serde_json::json!(PO_COLORS), "the authors' four colours are written into a record");
    assert_eq!(BenchmarkId::Po.task_name(1, &BenchConfig::default()), "blue · light");
    let purple = [0.55, 0.12, 0.85];
    let cfg = BenchConfig {
        cube_colors: vec![[0.85, 0.12, 0.10], [0.12, 0.20, 0.85], [0.12, 0.75, 0.15], [0.85, 0.80, 0.10], [0.90, 0.45, 0.08], purple],
        heavy_tasks: vec![1, 3, 6],
        ..BenchConfig::default()
    };
    assert_eq!(cfg.n_tasks(BenchmarkId::Po), 6);
    assert_eq!(cfg.n_tasks(BenchmarkId::Lf), 4);
    assert!(serde_json::to_value(cfg.resolved(BenchmarkId::Po)).unwrap().get("cube_colors").is_some());
    assert_eq!(BenchmarkId::Po.task_name(5, &cfg), "rgb(0.55, 0.12, 0.85) · heavy");
    assert_eq!(BenchmarkId::Po.task_name(1, &cfg), "blue · light");
    let mut env = make_env(BenchmarkId::Po, &cfg).unwrap();
    assert_eq!(env.n_tasks(), 6);
    env.set_task(5).unwrap();
    let obs = env.reset(&mut rng_from_seed(3));
    // the purple cube: the most saturated pixel is blue-dominant with red above green
    let px = obs.chunks_exact(3).max_by(|a, b| {
        let s = |p: &[f32]| p.iter().cloned().fold(0.0f32, f32::max) - p.iter().cloned().fold(1.0f32, f32::min);
        s(a).total_cmp(&s(b))
    });
    let px = px.unwrap();
    assert!(px[2] > px[0] && px[0] > px[1], "task 6 shows its purple cube: {px:?}");
    assert!(matches!(env.set_task(6), Err(BenchError::TaskOutOfRange { n_tasks: 6, .. })));
    // a heavy task beyond the colours, or no colour at all, is an error naming the parameter
    let bad = BenchConfig { heavy_tasks: vec![7], ..cfg.clone() };
    assert!(bad.check_for(BenchmarkId::Po).unwrap_err().to_string().contains("heavy_tasks"));
    let none = BenchConfig { cube_colors: vec![], ..cfg };
    assert!(none.check_for(BenchmarkId::Po).unwrap_err().to_string().contains("cube_colors"));
}

#[test]
fn every_turning_action_turns_at_most_1_rad_per_s_and_0_lifts_the_limit() {
    // LF's four turns (the hard and the soft ones alike) and PO/RP's two: 1 rad/s × 1/15 s
    for (id, turns) in [(BenchmarkId::Lf, vec![0, 1, 3, 4]), (BenchmarkId::Po, vec![1, 2]), (BenchmarkId::Rp, vec![1, 2])] {
        for limit in [1.0f32, 0.0] {
            let mut env = make_env(id, &BenchConfig { max_turn_rate: limit, ..BenchConfig::default() }).unwrap();
            let scene = env.scene().unwrap();
            for &a in &turns {
                env.reset(&mut rng_from_seed(2));
                let before = env.scene().unwrap().robot;
                env.step(a).unwrap();
                let after = env.scene().unwrap().robot;
                let turned = arlpipe::sim::wrap_angle(after.yaw - before.yaw).abs().to_degrees();
                let moved = (after.x - before.x).hypot(after.y - before.y);
                if limit > 0.0 {
                    assert!((turned - 3.82).abs() < 0.02, "{id} action {a}: {turned}° per step");
                } else {
                    assert!(turned > 6.0, "{id} action {a}: {turned}° per step without a limit");
                }
                // the forward speed is kept: every turning action of the paper's tables has the
                // forward action's mean wheel speed, so it moves as far (along a short arc)
                assert!((moved - scene.forward_step).abs() < 0.05 * scene.forward_step, "{id} action {a}: moved {moved} m");
                assert!((scene.action_turns[a].abs().to_degrees() - turned).abs() < 0.05, "{id}: the scene reports the turn");
            }
        }
    }
}

#[test]
fn the_authors_lights_floor_and_sky_show_in_the_images() {
    // a PO view: the bottom row is floor, the top row sky (the 10 cm cube, 0.6 m ahead,
    // fills neither)
    let cfg = resolved(BenchmarkId::Po, BenchConfig::default());
    let mut env = PushingObjects::new(&cfg).unwrap();
    let obs = env.reset_to(Pose2::default(), 0.6);
    let n = cfg.obs_size;
    let l = arlpipe::sim::towards_light(cfg.light_direction.unwrap()).unwrap();
    let floor = quantise(0.3 * (0.4 + 0.8 * l[1]));
    assert_eq!(obs[(n - 1) * n * 3..(n - 1) * n * 3 + 3], [floor; 3], "the floor: gray 0.3 under ambient 0.4 + diffuse 0.8");
    assert_eq!(obs[..3], [quantise(0.7); 3], "the sky: 0.7 gray");
    // the cube's face towards the robot faces the sun (it shines from behind the robot):
    // the red cube's brightest pixel is its albedo times more than 1
    let red = obs.chunks_exact(3).map(|p| p[0]).fold(0.0f32, f32::max);
    assert!(red > 0.8 && red <= 1.0, "{red}");
    // the earlier lighting and floor are parameters
    let before = BenchConfig {
        light_direction: Some(arlpipe::sim::SUN_BEFORE),
        light_diffuse: 0.65,
        ambient: 0.35,
        sky_color: arlpipe::bench::SKY_BEFORE,
        floor_gray: arlpipe::bench::FLOOR_GRAY_BEFORE,
        ..BenchConfig::default()
    };
    let mut env = PushingObjects::new(&resolved(BenchmarkId::Po, before)).unwrap();
    let obs = env.reset_to(Pose2::default(), 0.6);
    let up = 1.0 / (0.16f32 + 1.0 + 0.09).sqrt();
    assert_eq!(obs[(n - 1) * n * 3..(n - 1) * n * 3 + 3], [quantise(0.55 * (0.35 + 0.65 * up)); 3]);
    assert_eq!(obs[..3], [quantise(0.78), quantise(0.80), quantise(0.84)]);
}

#[test]
fn rp_runners_are_the_authors_shapes_and_colours_standing_on_the_floor() {
    let cfg = resolved(BenchmarkId::Rp, BenchConfig::default());
    let mut env = RobotPursuit::new(&cfg).unwrap();
    let tall = [0.2, 0.4, 0.2, 0.2];
    for task in 0..4 {
        env.set_task(task).unwrap();
        env.reset_to(Pose2::new(-1.2, 0.0, 0.0), Pose2::default(), 1);
        let r = env.runner();
        assert_eq!((r.shape, r.color), (RP_SHAPES[task], RP_COLORS[task]));
        assert!((r.height - 0.5 * tall[task]).abs() < 1e-4, "RP{}: centre at {} m", task + 1, r.height);
    }
    let names: Vec<String> = (0..4).map(|t| BenchmarkId::Rp.task_name(t, &cfg)).collect();
    assert_eq!(names, ["red cube", "green capsule", "blue sphere", "yellow cylinder"]);
    // names follow the colours and shapes
    let mut swapped = cfg.clone();
    swapped.runner_colors.swap(0, 2);
    swapped.runner_shapes[0] = ObjectShape::Sphere { radius: 0.05 };
    assert_eq!(BenchmarkId::Rp.task_name(0, &swapped), "blue sphere");
    assert_eq!(BenchmarkId::Rp.task_name(2, &swapped), "red sphere");
}

#[test]
fn lf_task_names_follow_the_ground_colours() {
    let paper = BenchConfig::default();
    let names = |c: &BenchConfig| (0..4).map(|t| BenchmarkId::Lf.task_name(t, c)).collect::<Vec<_>>();
    assert_eq!(names(&paper), ["red", "green", "blue", "yellow"]);
    // the authors' order: red, blue, green, yellow
    let g = PURE_GROUNDS;
    let authors = BenchConfig { ground_colors: vec![g[0], g[2], g[1], g[3]], ..BenchConfig::default() };
    assert_eq!(names(&authors), ["red", "blue", "green", "yellow"]);
    let mut env = LineFollowing::new(&authors).unwrap();
    env.set_task(1).unwrap();
    let obs = env.reset_to(Pose2::new(4.0, 0.0, FRAC_PI_2));
    assert!(obs.chunks_exact(3).all(|p| p[0] == 0.0 && p[1] == 0.0), "LF2 of the authors' order is blue");
    let odd = BenchConfig { ground_colors: vec![[0.5, 0.25, 1.0]; 4], ..BenchConfig::default() };
    assert_eq!(BenchmarkId::Lf.task_name(0, &odd), "rgb(0.5, 0.25, 1)");
}

#[test]
fn po_losing_sight_pays_lost_sight_reward() {
    let cfg = resolved(BenchmarkId::Po, BenchConfig { lost_sight_reward: 0.0, ..BenchConfig::default() });
    let mut env = PushingObjects::new(&cfg).unwrap();
    env.reset_to(Pose2::new(0.0, 0.0, std::f32::consts::PI), 0.3);
    let step = env.step(FORWARD).unwrap();
    assert!(step.terminal);
    assert_eq!(step.reward, 0.0, "the authors' PO: losing sight pays 0");
}

#[test]
fn rp_the_authors_rules_catch_box_terminal_rewards_replacing_a() {
    let authors = BenchConfig {
        leave_reward: -10.0,
        lost_sight_reward: -10.0,
        catch_box: 0.21,
        terminal_replaces_a: true,
        ..BenchConfig::default()
    };
    let cfg = resolved(BenchmarkId::Rp, authors.clone());
    let mut env = RobotPursuit::new(&cfg).unwrap();
    // a still runner, the robot's centre 0.22 m behind its centre: no catch; one forward step
    // (4 cm) brings the centres within the ±0.21 m box while the bodies do not touch (the
    // cube's face at 0.1 m, the robot's front at 0.18 − 0.0475): caught, B = 10 replaces A
    let still = resolved(BenchmarkId::Rp, BenchConfig { runner_speed: 0.0, ..authors.clone() });
    let mut env_still = RobotPursuit::new(&still).unwrap();
    env_still.reset_to(Pose2::new(-0.22, 0.0, 0.0), Pose2::default(), 1);
    let step = env_still.step(STOP).unwrap();
    assert!(!step.terminal, "{step:?}");
    let step = env_still.step(FORWARD).unwrap();
    assert!(step.terminal && step.reward == 10.0, "the catch box, B replacing A: {step:?}");
    // physics contact (the paper's rule, the default) does not catch there
    let contact = resolved(BenchmarkId::Rp, BenchConfig { runner_speed: 0.0, ..BenchConfig::default() });
    let mut env_contact = RobotPursuit::new(&contact).unwrap();
    env_contact.reset_to(Pose2::new(-0.22, 0.0, 0.0), Pose2::default(), 1);
    let step = env_contact.step(FORWARD).unwrap();
    assert!(!step.terminal && step.reward > 0.9, "{step:?}");
    // leaving the arena costs leave_reward, without A
    let step_len = 1.2 * cfg.speed_scale.unwrap() / 15.0;
    let y = cfg.arena_half_size - cfg.border_width - 0.0475 - 0.5 * step_len;
    env.reset_to(Pose2::new(0.3, y, FRAC_PI_2), Pose2::new(0.3, y + 0.5, FRAC_PI_2), 1);
    let step = env.step(FORWARD).unwrap();
    assert!(step.terminal && step.reward == -10.0, "{step:?}");
    // losing sight costs lost_sight_reward, without A
    env.reset_to(Pose2::new(-1.2, 0.0, std::f32::consts::PI), Pose2::default(), 1);
    let step = env.step(STOP).unwrap();
    assert!(step.terminal && step.reward == -10.0, "{step:?}");
    // the timeout: timeout_reward alone
    let slow = resolved(BenchmarkId::Rp, BenchConfig { runner_speed: 0.0, timeout_reward: -7.0, ..authors });
    let mut env = RobotPursuit::new(&slow).unwrap();
    env.reset_to(Pose2::new(-0.6, 0.0, 0.0), Pose2::default(), 1);
    for t in 1..=80 {
        let step = env.step(STOP).unwrap();
        assert_eq!(step.terminal, t == 80);
        if t == 80 {
            assert_eq!(step.reward, -7.0);
        }
    }
}

/// FNV-1a (64 bit) of a byte string: a digest the frames' pixels are pinned by.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

/// LF's scripted rule before the turn-rate limit (close the offset from the line's left edge
/// over 8 steps, at most ~24° off the line), which drove the README's old LF frames.
struct OldLfRule;

impl Policy for OldLfRule {
    fn act(&mut self, env: &dyn Env, _obs: &[f32], _rng: &mut arlpipe::rng::StageRng) -> usize {
        let s = env.scene().unwrap();
        let arlpipe::sim::Ground::CircleLine { radius, width, .. } = s.ground else { unreachable!() };
        let (c, sn) = s.robot.heading();
        let (cx, cy) = (s.robot.x + c * s.camera_ahead, s.robot.y + sn * s.camera_ahead);
        let e = cx.hypot(cy) - (radius - 0.5 * width);
        let psi = arlpipe::sim::wrap_angle(s.robot.yaw - (cy.atan2(cx) + FRAC_PI_2));
        let want = (e / (8.0 * s.forward_step)).clamp(-0.4, 0.4).asin();
        let t = &s.action_turns;
        (0..t.len()).min_by(|&a, &b| (psi + t[a] - want).abs().total_cmp(&(psi + t[b] - want).abs())).unwrap()
    }
}

/// The `bench:` block of docs/simulator.md's "The worlds before the second reading", read
/// as a pipeline reads it, brings the code before the authors' turn rate, lights and colours
/// back byte for byte: it renders the README's twelve frames of that code (commit 2c3a24d,
/// docs/images/sim; `arlpipe sim --benchmark B --task T --seed 1`, frames 5, 6, 25), whose
/// pixels are pinned here by their digests (LF driven by its old rule, [`OldLfRule`]; the
/// PO and RP controllers are unchanged).
#[test]
fn the_worlds_before_the_second_reading_are_the_documented_bench_block_away() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/simulator.md")).unwrap();
    let section = &doc[doc.find("**The worlds before the second reading").expect("the section")..];
    let start = section.find("```yaml\n").unwrap() + 8;
    let block = &section[start..start + section[start..].find("```").unwrap()];
    let yaml: serde_json::Value = serde_saphyr::from_str(block).unwrap();
    let old: [(BenchmarkId, usize, [u64; 4]); 3] = [
        (BenchmarkId::Lf, 5, [0xd9f45a05baa19a45, 0x5335a6f1bfa4f417, 0x12574f60873549c5, 0x2f822df876e353c5]),
        (BenchmarkId::Po, 6, [0xb88eb8288bf0085b, 0x04d5b44bde8c30c6, 0x0f8827e8900a5d55, 0x20afe4019a3a3fa0]),
        (BenchmarkId::Rp, 25, [0xc0a6db05bbc6592f, 0xd25bb7e281993647, 0x96c969b083aa2438, 0x225641c0929f0525]),
    ];
    for (id, frame, digests) in old {
        let params = yaml["bench"][id.name()].as_object().unwrap_or_else(|| panic!("{id} in the block"));
        let cfg = BenchConfig::from_params(id, params).unwrap();
        for (task, digest) in digests.iter().enumerate() {
            let mut env = arlpipe::bench::env_of(&cfg);
            env.set_task(task).unwrap();
            let mut t = 0;
            let mut pixels = Vec::new();
            let mut policy: Box<dyn Policy> = if id == BenchmarkId::Lf { Box::new(OldLfRule) } else { Box::new(ScriptedPolicy::new(id)) };
            rollout(env.as_mut(), policy.as_mut(), &mut rng_from_seed(1), id.eval_max_steps(), |env, _, _| {
                if t == frame {
                    pixels = env.camera_image().unwrap().2.iter().map(|v| (v * 255.0).round() as u8).collect();
                }
                t += 1;
            })
            .unwrap();
            assert_eq!(fnv1a(&pixels), *digest, "{id}{}: frame {frame} differs from the code before", task + 1);
        }
    }
}
