//! `arlpipe._arlpipe`: the compiled half of the Python package (the Gymnasium classes around
//! it are `python/arlpipe/`). Thin on purpose: every step, check and measure is a call of the
//! arlpipe library ([`arlpipe::gym`], [`arlpipe::protocol`], [`arlpipe::pipeline`]); this file
//! only moves values across the boundary.
//!
//! Observations are written into caller-owned `float32` buffers (numpy arrays, through the
//! buffer protocol of the stable ABI ≥ 3.11), so a step allocates no Python object per env.
//! Library errors become `ValueError` (bad input) or `RuntimeError` (a failed run) with the
//! library's message; a panic becomes pyo3's `PanicException`, never an abort.

use arlpipe::bench::{BenchError, BenchmarkId, ValidBench};
use arlpipe::gym::{SeededEnv, StepOutcome, config_from_json, evaluate_policy};
use arlpipe::protocol::PerformanceMatrix;
use pyo3::buffer::{Element, PyBuffer};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use rayon::prelude::*;
use std::sync::Mutex;

mod results;


fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn checked_config(benchmark: &str, params_json: &str) -> PyResult<ValidBench> {
    let id: BenchmarkId = benchmark.parse().map_err(|e: BenchError| value_error(e))?;
    config_from_json(id, params_json).map_err(value_error)
}

/// The writable, C-contiguous buffer `obj` of exactly `len` items of `T`, as a slice.
///
/// # Safety
/// The slice aliases the exporter's memory (a numpy array): the caller keeps `buf` alive
/// while it uses the slice, and nothing else may write the array meanwhile (the Python
/// classes own their arrays and hand out copies).
unsafe fn writable<'a, T: Element>(buf: &'a PyBuffer<T>, len: usize, what: &str) -> PyResult<&'a mut [T]> {
    if buf.readonly() || !buf.is_c_contiguous() || buf.item_count() != len {
        return Err(value_error(format!("{what}: expected a writable C-contiguous buffer of {len} items")));
    }
    // SAFETY: checked above: `len` items of T, writable, contiguous; lifetime tied to `buf`.
    Ok(unsafe { std::slice::from_raw_parts_mut(buf.buf_ptr() as *mut T, len) })
}

/// Locks `m`; a panic inside a step cannot leave an env half-updated in a way later calls
/// could see as anything but the state the step reached, so a poisoned lock is taken over.
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// `m`'s value through an exclusive borrow (no locking: `&mut self` already excludes others).
fn owned<T>(m: &mut Mutex<T>) -> &mut T {
    m.get_mut().unwrap_or_else(|e| e.into_inner())
}

/// One environment of a benchmark task (`arlpipe.make` wraps it as a `gymnasium.Env`).
/// (The mutex makes the class `Sync`, as pyo3 requires; `&mut self` methods bypass it.)
#[pyclass(module = "arlpipe._arlpipe")]
struct Env {
    env: Mutex<SeededEnv>,
}

#[pymethods]
impl Env {
    /// `Env(benchmark, task, seed, params_json)`: task 1-based, parameters as a JSON object.
    #[new]
    fn new(benchmark: &str, task: usize, seed: u64, params_json: &str) -> PyResult<Self> {
        let cfg = checked_config(benchmark, params_json)?;
        Ok(Env { env: Mutex::new(SeededEnv::new(&cfg, task, seed).map_err(value_error)?) })
    }

    /// (height, width, channels) of an observation.
    #[getter]
    fn obs_shape(&self) -> (usize, usize, usize) {
        let s = lock(&self.env).obs_shape();
        (s.height, s.width, s.channels)
    }

    #[getter]
    fn n_actions(&self) -> usize {
        lock(&self.env).n_actions()
    }

    #[getter]
    fn n_tasks(&self) -> usize {
        lock(&self.env).n_tasks()
    }

    #[getter]
    fn task(&self) -> usize {
        lock(&self.env).task()
    }

    #[getter]
    fn benchmark(&self) -> &'static str {
        lock(&self.env).benchmark().name()
    }

    fn set_task(&mut self, task: usize) -> PyResult<()> {
        owned(&mut self.env).set_task(task).map_err(value_error)
    }

    /// Starts an episode (reseeding first when `seed` is given) and writes its first
    /// observation into `obs`.
    #[pyo3(signature = (seed, obs))]
    fn reset(&mut self, py: Python<'_>, seed: Option<u64>, obs: &Bound<'_, PyAny>) -> PyResult<()> {
        let env = owned(&mut self.env);
        let buf = PyBuffer::<f32>::get(obs)?;
        // SAFETY: `buf` lives to the end of this call, which alone writes the array (the
        // Python class owns it and hands out copies).
        let out = unsafe { writable(&buf, env.obs_shape().len(), "obs")? };
        py.detach(|| env.reset(seed, out));
        Ok(())
    }

    /// Applies `action`, writes the next observation into `obs`; returns (reward, terminal,
    /// truncated).
    fn step(&mut self, py: Python<'_>, action: i64, obs: &Bound<'_, PyAny>) -> PyResult<(f32, bool, bool)> {
        let action = usize::try_from(action).map_err(|_| value_error(format!("action {action} is negative")))?;
        let env = owned(&mut self.env);
        let buf = PyBuffer::<f32>::get(obs)?;
        // SAFETY: `buf` lives to the end of this call, which alone writes the array (the
        // Python class owns it and hands out copies).
        let out = unsafe { writable(&buf, env.obs_shape().len(), "obs")? };
        let s = py.detach(|| env.step(action, out)).map_err(value_error)?;
        Ok((s.reward, s.terminal, s.truncated))
    }

    /// The full camera image as (height, width, RGB bytes), or None.
    fn camera<'py>(&self, py: Python<'py>) -> Option<(usize, usize, Bound<'py, PyBytes>)> {
        lock(&self.env).camera_rgb().map(|(h, w, bytes)| (h, w, PyBytes::new(py, &bytes)))
    }
}

/// `num_envs` environments of one task stepped together on a thread pool with the GIL
/// released, with Gymnasium's next-step autoreset: the step after an episode's last one
/// resets that env (its action is ignored; reward 0, neither terminated nor truncated).
#[pyclass(module = "arlpipe._arlpipe")]
struct VecEnv {
    envs: Mutex<Vec<SeededEnv>>,
    /// Env i ended its episode at the last step: its next step resets it.
    needs_reset: Vec<bool>,
    pool: rayon::ThreadPool,
}

#[pymethods]
impl VecEnv {
    /// `VecEnv(benchmark, task, num_envs, seed, params_json, threads)`: env i is seeded
    /// with `seed + i` (as Gymnasium seeds a vector env); `threads` 0 means one per core.
    #[new]
    fn new(benchmark: &str, task: usize, num_envs: usize, seed: u64, params_json: &str, threads: usize) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(value_error("num_envs must be at least 1"));
        }
        let cfg = checked_config(benchmark, params_json)?;
        let envs = (0..num_envs as u64)
            .map(|i| SeededEnv::new(&cfg, task, seed.wrapping_add(i)))
            .collect::<Result<Vec<_>, _>>()
            .map_err(value_error)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| PyRuntimeError::new_err(format!("cannot start the thread pool: {e}")))?;
        Ok(VecEnv { needs_reset: vec![false; num_envs], envs: Mutex::new(envs), pool })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        lock(&self.envs).len()
    }

    #[getter]
    fn obs_shape(&self) -> (usize, usize, usize) {
        let s = lock(&self.envs)[0].obs_shape();
        (s.height, s.width, s.channels)
    }

    #[getter]
    fn n_actions(&self) -> usize {
        lock(&self.envs)[0].n_actions()
    }

    #[getter]
    fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// Resets every env (env i reseeded with `seeds[i]` where given) into `obs`
    /// (num_envs × obs values).
    #[pyo3(signature = (seeds, obs))]
    fn reset(&mut self, py: Python<'_>, seeds: Option<Vec<u64>>, obs: &Bound<'_, PyAny>) -> PyResult<()> {
        let envs = owned(&mut self.envs);
        let n = envs.len();
        if seeds.as_ref().is_some_and(|s| s.len() != n) {
            return Err(value_error(format!("expected {n} seeds")));
        }
        let len = envs[0].obs_shape().len();
        let buf = PyBuffer::<f32>::get(obs)?;
        // SAFETY: `buf` lives to the end of this call, which alone writes the array (the
        // Python class owns it and hands out copies).
        let out = unsafe { writable(&buf, n * len, "obs")? };
        let pool = &self.pool;
        py.detach(|| {
            pool.install(|| {
                envs.par_iter_mut().zip(out.par_chunks_mut(len)).enumerate().for_each(|(i, (env, o))| {
                    env.reset(seeds.as_ref().map(|s| s[i]), o);
                })
            })
        });
        self.needs_reset.fill(false);
        Ok(())
    }

    /// Steps every env with `actions` (int64, num_envs), writing observations, rewards
    /// (float32), terminations and truncations (bool) into the given arrays.
    fn step(
        &mut self,
        py: Python<'_>,
        actions: &Bound<'_, PyAny>,
        obs: &Bound<'_, PyAny>,
        rewards: &Bound<'_, PyAny>,
        terminated: &Bound<'_, PyAny>,
        truncated: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let envs = owned(&mut self.envs);
        let n = envs.len();
        let len = envs[0].obs_shape().len();
        let actions: Vec<i64> = PyBuffer::<i64>::get(actions)?.to_vec(py)?;
        if actions.len() != n {
            return Err(value_error(format!("expected {n} actions, got {}", actions.len())));
        }
        let (ob, rb, tb, ub) =
            (PyBuffer::<f32>::get(obs)?, PyBuffer::<f32>::get(rewards)?, PyBuffer::<u8>::get(terminated)?, PyBuffer::<u8>::get(truncated)?);
        // SAFETY: the four buffers live to the end of this call, which alone writes their
        // arrays (the Python class owns them and hands out copies).
        let (o, r, t, u) = unsafe {
            (writable(&ob, n * len, "obs")?, writable(&rb, n, "rewards")?, writable(&tb, n, "terminated")?, writable(&ub, n, "truncated")?)
        };
        // One work item per env: the calling thread starts on them at once and the pool's
        // threads claim the next unclaimed one when they wake (`compute::on_helpers`),
        // so a step never waits for a sleeping worker (a handoff to the pool cost about 60 µs
        // a step, more than a PO step itself), and a helper that wakes after the last env
        // was claimed holds nothing up. Each env's result depends on that env alone, so who computes it changes no
        // byte.
        type Item<'a> = (&'a mut SeededEnv, &'a mut bool, &'a mut [f32], &'a mut f32, &'a mut u8, &'a mut u8, i64);
        let items: Vec<Mutex<Option<Item<'_>>>> = envs
            .iter_mut()
            .zip(self.needs_reset.iter_mut())
            .zip(o.chunks_mut(len))
            .zip(r.iter_mut().zip(t.iter_mut().zip(u.iter_mut())))
            .zip(actions.iter())
            .map(|((((env, reset), o), (r, (t, u))), &a)| Mutex::new(Some((env, reset, o, r, t, u, a))))
            .collect();
        let failure: Mutex<Option<BenchError>> = Mutex::new(None);
        let work = |i: usize| {
            let Some((env, reset, o, r, t, u, a)) = lock(&items[i]).take() else { return };
            let s = if *reset {
                env.reset(None, o);
                StepOutcome { reward: 0.0, terminal: false, truncated: false }
            } else {
                match env.step(usize::try_from(a).unwrap_or(usize::MAX), o) {
                    Ok(s) => s,
                    Err(e) => {
                        lock(&failure).get_or_insert(e);
                        return;
                    }
                }
            };
            *reset = s.terminal || s.truncated;
            (*r, *t, *u) = (s.reward, s.terminal as u8, s.truncated as u8);
        };
        let helpers = self.pool.current_num_threads().saturating_sub(1);
        let pool = &self.pool;
        py.detach(|| arlpipe::compute::on_helpers(pool, helpers, n, &work));
        let result = match failure.into_inner().unwrap_or_else(|e| e.into_inner()) {
            Some(e) => Err(e),
            None => Ok(()),
        };
        result.map_err(value_error)
    }
}

/// The mean return of `policy` (a callable taking an observation's float32 bytes, returning
/// an action) over `episodes` greedy episodes of `task`, capped like an `eval` stage: one
/// cell P[m][n], by the protocol's own evaluation.
#[pyfunction]
fn evaluate(benchmark: &str, task: usize, episodes: usize, seed: u64, params_json: &str, policy: Py<PyAny>) -> PyResult<f64> {
    if episodes == 0 {
        return Err(value_error("episodes must be at least 1"));
    }
    let cfg = checked_config(benchmark, params_json)?;
    let mut failure: Option<PyErr> = None;
    let act = |obs: &[f32]| -> usize {
        if failure.is_some() {
            return 0; // the episode plays out with a fixed action; the error is raised after
        }
        Python::attach(|py| {
            let bytes: Vec<u8> = obs.iter().flat_map(|v| v.to_le_bytes()).collect();
            let a = policy.bind(py).call1((PyBytes::new(py, &bytes),)).and_then(|a| a.extract::<usize>());
            a.unwrap_or_else(|e| {
                failure = Some(e);
                0
            })
        })
    };
    let mean = evaluate_policy(&cfg, task, episodes, seed, act);
    if let Some(e) = failure {
        return Err(e);
    }
    Ok(mean.map_err(value_error)?.expect("at least one episode was evaluated"))
}

/// (P, F): final performance and forgetting of the matrix `rows` (P[m][n], None where
/// missing), by the protocol's measures; each None when a cell it needs is missing.
#[pyfunction]
fn measures(rows: Vec<Vec<Option<f64>>>) -> PyResult<(Option<f64>, Option<f64>)> {
    if rows.iter().any(|r| r.len() != rows.len()) {
        return Err(value_error("P must be a square matrix (N rows of N cells)"));
    }
    let p = PerformanceMatrix::from_rows(&rows);
    Ok((p.final_performance(), p.forgetting()))
}

/// Seconds to step one env `steps` times natively (no Python in the loop; action
/// `t mod n_actions` at step t, a reset after each episode's end), for the benchmark script's
/// baseline of the same task in the same process.
#[pyfunction]
fn native_seconds(py: Python<'_>, benchmark: &str, task: usize, steps: usize, seed: u64, params_json: &str) -> PyResult<f64> {
    let cfg = checked_config(benchmark, params_json)?;
    let mut env = SeededEnv::new(&cfg, task, seed).map_err(value_error)?;
    let mut obs = vec![0.0; env.obs_shape().len()];
    let n = env.n_actions();
    py.detach(|| {
        let start = std::time::Instant::now();
        env.reset(None, &mut obs);
        for t in 0..steps {
            let s = env.step(t % n, &mut obs)?;
            if s.terminal || s.truncated {
                env.reset(None, &mut obs);
            }
        }
        Ok(start.elapsed().as_secs_f64())
    })
    .map_err(|e: BenchError| value_error(e))
}

/// Panics with `message`: the tests' proof that a Rust panic reaches Python as an exception.
#[pyfunction]
fn _panic(message: &str) {
    panic!("{message}");
}

#[pymodule]
fn _arlpipe(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Env>()?;
    m.add_class::<VecEnv>()?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(measures, m)?)?;
    m.add_function(wrap_pyfunction!(native_seconds, m)?)?;
    m.add_function(wrap_pyfunction!(_panic, m)?)?;
    results::register(m)?;
    Ok(())
}
