//! Where a Python method's code runs: the interpreter and the pipeline's folder (which a
//! `FILE.py:Name` entry is written against). Neither keys a stage (the probe's record of
//! versions and source digests does), so the engine hands them to a stage beside its
//! parameters: [`with_runtime`] around the stage's run, on the thread that runs it.

use std::cell::RefCell;
use std::path::{Path, PathBuf};

/// The interpreter and the folder of the pipeline whose Python methods a stage runs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PythonRuntime {
    /// The interpreter (an absolute path, or a name on `PATH`).
    pub interpreter: PathBuf,
    /// The pipeline file's folder.
    pub root: PathBuf,
    /// The installed `arlpipe/worker.py`, as the probe found it: run as a script, it starts
    /// in 0.08 s where `-m arlpipe.worker` (which imports the whole package, gymnasium
    /// with it) takes 0.27 s. None: `-m arlpipe.worker`.
    pub worker: Option<PathBuf>,
}

/// Where an interpreter came from, for the messages that name it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum InterpreterSource {
    /// The pipeline's `python:`.
    Pipeline,
    /// The environment variable `ARLPIPE_PYTHON`.
    Environment,
    /// The active virtual environment (`$VIRTUAL_ENV/bin/python`).
    VirtualEnv,
    /// `python3` on `PATH`.
    Path,
}

impl std::fmt::Display for InterpreterSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            InterpreterSource::Pipeline => "the pipeline's `python:`",
            InterpreterSource::Environment => "ARLPIPE_PYTHON",
            InterpreterSource::VirtualEnv => "the active virtual environment",
            InterpreterSource::Path => "python3 on PATH",
        })
    }
}

/// How to point arlpipe at an interpreter, for the messages of a failed search.
pub const HOW_TO_POINT: &str = "install the package into an interpreter (`pip install ./python`) and point at it with `python: PATH` in the pipeline, ARLPIPE_PYTHON=PATH, or by activating its virtual environment";

impl PythonRuntime {
    /// The interpreter for a pipeline in folder `root`: its `python:` setting (relative to
    /// `root` where it has a `/`), else `ARLPIPE_PYTHON`, else the active virtual
    /// environment's, else `python3` on `PATH`.
    pub fn find(setting: Option<&str>, root: &Path) -> (PythonRuntime, InterpreterSource) {
        let (interpreter, source) = if let Some(s) = setting {
            let p = Path::new(s);
            let p = if p.is_relative() && s.contains('/') { root.join(p) } else { p.to_path_buf() };
            (p, InterpreterSource::Pipeline)
        } else if let Some(s) = std::env::var_os("ARLPIPE_PYTHON").filter(|s| !s.is_empty()) {
            (PathBuf::from(s), InterpreterSource::Environment)
        } else if let Some(v) = std::env::var_os("VIRTUAL_ENV").filter(|s| !s.is_empty()) {
            (PathBuf::from(v).join("bin").join("python"), InterpreterSource::VirtualEnv)
        } else {
            (PathBuf::from("python3"), InterpreterSource::Path)
        };
        (PythonRuntime { interpreter, root: root.to_path_buf(), worker: None }, source)
    }
}

thread_local! {
    static CURRENT: RefCell<Option<PythonRuntime>> = const { RefCell::new(None) };
}

/// Runs `f` with `rt` as the runtime of the Python methods it builds agents of (the engine
/// calls it around each stage of a pipeline with Python methods).
pub fn with_runtime<T>(rt: Option<&PythonRuntime>, f: impl FnOnce() -> T) -> T {
    let before = CURRENT.with(|c| c.replace(rt.cloned()));
    struct Restore(Option<PythonRuntime>);
    impl Drop for Restore {
        fn drop(&mut self) {
            let r = self.0.take();
            CURRENT.with(|c| *c.borrow_mut() = r);
        }
    }
    let _restore = Restore(before);
    f()
}

/// The runtime [`with_runtime`] set on this thread.
pub fn current_runtime() -> Option<PythonRuntime> {
    CURRENT.with(|c| c.borrow().clone())
}
