//! `arlpipe sim`: run episodes of one benchmark task and write what the robot sees.
//!
//! For each episode `e` (1-based) it writes under `--out`:
//! `ep{e}/camera_{t}.png` (the full camera image at step t; t = 0 is after reset),
//! `ep{e}/obs_{t}.png` (the observation the agent gets, upscaled by whole pixels),
//! `ep{e}.gif` (the camera frames, animated at 15 frames/s), `ep{e}_map.png` (top-down map
//! with the trajectory), and one `rewards.csv` for all episodes (with `--raw-obs` also
//! `ep{e}/obs.f32`, the observations as the agent gets them); `--no-images` writes the CSV
//! alone. It ends with a table of the episodes: length, return and how each ended (catch,
//! timeout, runner lost, left the arena, …), the outcome table of docs/fidelity.md.
//!
//! The policy is the scripted controller, the random policy, or `agent:DIR`: the greedy
//! policy of a checkpoint (a cached init or train stage's output folder, `arlpipe show`).
//! `--profile as-run` lays a profile's parameters of this benchmark under the `--param`s.

use super::global::{Failure, Global};
use anyhow::Context as _;
use arlpipe::bench::{make_env, rollout, top_down_map, BenchConfig, BenchError, BenchmarkId, Ending, Env, Episode, Policy, RandomPolicy, ScriptedPolicy};
use arlpipe::learn::Agent;
use arlpipe::rng::rng_from_seed;
use std::fs;
use std::io::{BufWriter, Write as _};
use std::path::Path;

/// Arguments of `arlpipe sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// Benchmark: lf, po or rp.
    #[arg(long)]
    pub benchmark: String,
    /// Task, 1-based (1..=4).
    #[arg(long, default_value_t = 1)]
    pub task: usize,
    /// Policy: scripted (the hand-written controller), random, or agent:DIR (the greedy
    /// policy of the checkpoint in DIR: a cached init or train stage's output folder).
    #[arg(long, default_value = "scripted")]
    pub policy: String,
    /// A profile (`as-run`, or a path ending in .yaml) whose parameters of this benchmark are
    /// laid under the `--param`s.
    #[arg(long)]
    pub profile: Option<String>,
    /// Write no images, GIFs or maps: the CSV and the outcome table only.
    #[arg(long)]
    pub no_images: bool,
    /// Make every K-th action the stop action (0), whatever the policy says: a slower
    /// pursuit, to see what a late catch earns (every step pays A, a catch only 10).
    #[arg(long, value_name = "K")]
    pub stop_every: Option<usize>,
    /// Number of episodes.
    #[arg(long, default_value_t = 1)]
    pub episodes: usize,
    /// Seed of the episodes' random numbers (spawns, runner turns, random actions).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Step cap per episode (default: the benchmark's evaluation cap, 30 or 80).
    #[arg(long)]
    pub max_steps: Option<usize>,
    /// A benchmark parameter, `NAME=VALUE` (e.g. `supersample=5`, `speed_scale=0.3`);
    /// repeatable. Names and ranges: `arlpipe list`.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// Output directory (created).
    #[arg(long, default_value = "sim-out")]
    pub out: std::path::PathBuf,
    /// Side of the top-down map in pixels.
    #[arg(long, default_value_t = 400)]
    pub map_size: usize,
    /// Also write `ep{e}/obs.f32`: every observation of the episode (after the reset, then
    /// after each step) as little-endian f32, exactly as the agent gets it (the Python
    /// package's tests compare its environments against it byte for byte).
    #[arg(long)]
    pub raw_obs: bool,
}

/// The config of `--param NAME=VALUE` pairs: each value is read as JSON (numbers, booleans)
/// or else as a string, and unknown names or bad values are errors.
fn config_of(id: BenchmarkId, profile: Option<&str>, params: &[String]) -> anyhow::Result<BenchConfig> {
    let mut map = serde_json::Map::new();
    if let Some(name) = profile {
        let at = arlpipe::pipeline::Loc { line: 0, column: 0 };
        let profile = arlpipe::pipeline::Profile::find("--profile", at, name).map_err(|e| anyhow::anyhow!("{e}"))?;
        if let Some(p) = profile.bench.get(id.name()) {
            map.extend(arlpipe::protocol::to_json(p));
        }
    }
    for p in params {
        let (k, v) = p.split_once('=').with_context(|| format!("--param `{p}` is not NAME=VALUE"))?;
        let value = serde_json::from_str(v).unwrap_or_else(|_| serde_json::Value::String(v.to_string()));
        map.insert(k.trim().to_string(), value);
    }
    serde_json::from_value(serde_json::Value::Object(map)).context("invalid --param")
}

fn write_png(path: &Path, width: usize, height: usize, rgb: &[u8]) -> anyhow::Result<()> {
    let file = fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut enc = png::Encoder::new(BufWriter::new(file), width as u32, height as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header()?;
    w.write_image_data(rgb)?;
    Ok(())
}

/// An observation (values multiples of 1/255) as bytes, each pixel repeated `k`×`k`.
fn to_bytes(img: &[f32], width: usize, height: usize, k: usize) -> Vec<u8> {
    let mut out = Vec::with_capacity(width * height * k * k * 3);
    for i in 0..height * k {
        for j in 0..width * k {
            let p = ((i / k) * width + j / k) * 3;
            out.extend(img[p..p + 3].iter().map(|v| (v * 255.0).round() as u8));
        }
    }
    out
}

/// The greedy policy of a learned agent.
struct GreedyAgent(Box<dyn Agent>);

impl Policy for GreedyAgent {
    fn act(&mut self, _env: &dyn Env, obs: &[f32], _rng: &mut arlpipe::rng::StageRng) -> usize {
        // a native agent's greedy cannot fail; a Python agent cannot load here (no pipeline
        // gives it an interpreter), so `policy_of` has refused it already
        self.0.greedy(obs).unwrap_or(0)
    }
}

fn policy_of(name: &str, id: BenchmarkId, env: &dyn Env) -> anyhow::Result<Box<dyn Policy>> {
    if let Some(dir) = name.strip_prefix("agent:") {
        let agent = arlpipe::learn::load_agent(Path::new(dir)).with_context(|| format!("--policy {name}"))?;
        let (want_obs, want_actions) = (env.obs_shape().len(), env.n_actions());
        if let Some((obs_len, n_actions)) = agent.shape().filter(|s| *s != (want_obs, want_actions)) {
            anyhow::bail!(
                "--policy {name}: the agent takes {obs_len} inputs and {n_actions} actions, this benchmark gives {want_obs} and {want_actions} (pass the --param values it was trained with)"
            );
        }
        return Ok(Box::new(GreedyAgent(agent)));
    }
    match name {
        "scripted" => Ok(Box::new(ScriptedPolicy::new(id))),
        "random" => Ok(Box::new(RandomPolicy::new(env.n_actions()))),
        _ => anyhow::bail!("unknown policy `{name}` (valid: scripted, random, agent:DIR)"),
    }
}

/// A policy whose every `k`-th action (counted over the run) is the stop action.
struct StopEvery {
    inner: Box<dyn Policy>,
    k: usize,
    t: usize,
}

impl Policy for StopEvery {
    fn act(&mut self, env: &dyn Env, obs: &[f32], rng: &mut arlpipe::rng::StageRng) -> usize {
        let a = self.inner.act(env, obs, rng);
        self.t += 1;
        if self.t.is_multiple_of(self.k) { 0 } else { a }
    }
}

/// The outcome table of `episodes`: how many ended each way, with their mean length and
/// return, then all of them.
fn outcome_table(episodes: &[Episode]) -> String {
    let mean = |v: &[f64]| if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 };
    let row = |name: &str, eps: Vec<&Episode>| {
        let lengths: Vec<f64> = eps.iter().map(|e| e.rewards.len() as f64).collect();
        let returns: Vec<f64> = eps.iter().map(|e| e.total() as f64).collect();
        format!("| {name} | {} | {:.1} | {:.2} |\n", eps.len(), mean(&lengths), mean(&returns))
    };
    let mut out = String::from("| ending | episodes | mean length | mean return |\n|---|--:|--:|--:|\n");
    for ending in Ending::ALL {
        let eps: Vec<&Episode> = episodes.iter().filter(|e| e.ending == Some(ending)).collect();
        if !eps.is_empty() {
            out += &row(ending.name(), eps);
        }
    }
    let cut: Vec<&Episode> = episodes.iter().filter(|e| e.ending.is_none()).collect();
    if !cut.is_empty() {
        out += &row("--max-steps", cut);
    }
    out += &row("all", episodes.iter().collect());
    out
}

/// Runs `arlpipe sim`.
pub fn sim(_global: &Global, args: SimArgs) -> Result<(), Failure> {
    let id: BenchmarkId = args.benchmark.parse().map_err(Failure::usage)?;
    let cfg = config_of(id, args.profile.as_deref(), &args.params).map_err(Failure::usage)?;
    let mut env = make_env(id, &cfg).map_err(Failure::usage)?;
    let n_tasks = env.n_tasks();
    if args.task == 0 || args.task > n_tasks {
        return Err(Failure::usage(BenchError::TaskOutOfRange { benchmark: id.name(), task: args.task, n_tasks }));
    }
    env.set_task(args.task - 1).map_err(Failure::usage)?;
    let mut policy = policy_of(&args.policy, id, env.as_ref()).map_err(Failure::usage)?;
    if let Some(k) = args.stop_every {
        if k < 2 {
            return Err(Failure::usage(anyhow::anyhow!("--stop-every {k}: must be at least 2 (every action a stop never moves)")));
        }
        policy = Box::new(StopEvery { inner: policy, k, t: 0 });
    }
    if args.episodes == 0 {
        return Err(Failure::usage(anyhow::anyhow!("--episodes must be at least 1")));
    }
    run(env.as_mut(), policy.as_mut(), id, &args).map_err(Failure::run)
}

fn run(env: &mut dyn Env, policy: &mut dyn Policy, id: BenchmarkId, args: &SimArgs) -> anyhow::Result<()> {
    let out = &args.out;
    fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut csv = BufWriter::new(fs::File::create(out.join("rewards.csv"))?);
    writeln!(csv, "episode,step,action,reward,return,terminal,x,y,yaw")?;
    let shape = env.obs_shape();
    let k = 96usize.div_ceil(shape.height).max(1);
    let mut rng = rng_from_seed(args.seed);
    let max_steps = args.max_steps.unwrap_or(id.eval_max_steps());
    let images = !args.no_images;
    let mut episodes = Vec::with_capacity(args.episodes);
    for e in 1..=args.episodes {
        let dir = out.join(format!("ep{e}"));
        if images || args.raw_obs {
            fs::create_dir_all(&dir)?;
        }
        let mut frames: Vec<(usize, usize, Vec<u8>)> = Vec::new();
        let mut t = 0usize;
        let mut io: anyhow::Result<()> = Ok(());
        let mut raw: Vec<u8> = Vec::new();
        let ep = rollout(env, policy, &mut rng, max_steps, |env, obs, _| {
            if args.raw_obs {
                raw.extend(obs.iter().flat_map(|v| v.to_le_bytes()));
            }
            if io.is_err() || !images {
                return;
            }
            if let Some((w, h, img)) = env.camera_image() {
                let bytes = to_bytes(&img, w, h, 1);
                io = write_png(&dir.join(format!("camera_{t:03}.png")), w, h, &bytes);
                frames.push((w, h, bytes));
            }
            if io.is_ok() {
                io = write_png(&dir.join(format!("obs_{t:03}.png")), shape.width * k, shape.height * k, &to_bytes(obs, shape.width, shape.height, k));
            }
            t += 1;
        })?;
        io?;
        if args.raw_obs {
            fs::write(dir.join("obs.f32"), &raw).with_context(|| format!("cannot write {}", dir.join("obs.f32").display()))?;
        }
        let mut total = 0.0;
        for (s, (a, r)) in ep.actions.iter().zip(&ep.rewards).enumerate() {
            total += r;
            let p = ep.poses.get(s + 1).copied().unwrap_or_default();
            let last = s + 1 == ep.rewards.len() && ep.terminal;
            writeln!(csv, "{e},{},{a},{r},{total},{},{:.4},{:.4},{:.4}", s + 1, last as u8, p.x, p.y, p.yaw)?;
        }
        if let Some((w, h, _)) = frames.first().filter(|_| images) {
            let file = fs::File::create(out.join(format!("ep{e}.gif")))?;
            let mut enc = gif::Encoder::new(BufWriter::new(file), *w as u16, *h as u16, &[])?;
            enc.set_repeat(gif::Repeat::Infinite)?;
            for (w, h, bytes) in &frames {
                let mut frame = gif::Frame::from_rgb_speed(*w as u16, *h as u16, bytes, 10);
                frame.delay = 7; // hundredths of a second: 15 frames/s
                enc.write_frame(&frame)?;
            }
        }
        if let Some(scene) = env.scene().filter(|_| images) {
            let n = args.map_size;
            write_png(&out.join(format!("ep{e}_map.png")), n, n, &top_down_map(&scene, &ep.poses, n))?;
        }
        let ending = ep.ending.map_or("--max-steps", |e| e.name());
        println!("episode {e}: {} steps, return {:.3}, {ending}", ep.rewards.len(), ep.total());
        episodes.push(ep);
    }
    csv.flush()?;
    print!("{}", outcome_table(&episodes));
    println!("wrote {}", out.display());
    Ok(())
}
