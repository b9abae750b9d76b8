//! What arlpipe runs in Python, from the Rust side: the worker process and its frames
//! (`python -m arlpipe.worker`), the interpreter and folder a stage uses, and the plan-time
//! probes whose records key the stages. A Python method's agent (`learn::python`) and a
//! Gymnasium task sequence (`bench::gymnasium`) both stand on it.

mod probe;
mod process;
mod runtime;

pub use probe::{EnvProbe, ProbeError, PythonRecord, probe, probe_env};
pub use process::{BridgeError, Op, PROTOCOL, Worker};
pub use runtime::{HOW_TO_POINT, InterpreterSource, PythonRuntime, current_runtime, with_runtime};
