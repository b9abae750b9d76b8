//! The worker process that hosts a Python agent or a Gymnasium task sequence (`python -m
//! arlpipe.worker`) and the frames exchanged with it over its stdin and stdout
//! (python/arlpipe/worker.py is the other half).
//!
//! A request is `op: u8, length: u32 LE, payload`; a reply `status: u8 (0 ok, 1 the agent
//! raised), length: u32 LE, payload`. Observations travel as raw little-endian f32, so a
//! step costs two small writes and two reads on each side. The worker's stderr (the agent's
//! prints, Python's warnings) is drained by a thread into a bounded tail that every error
//! message carries.

use super::runtime::PythonRuntime;
use std::collections::VecDeque;
use std::io::{BufRead, BufReader, BufWriter, Read, Write};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::{Arc, Mutex};

/// The version of the frames and calls (python/arlpipe/worker.py `PROTOCOL`); the probe
/// refuses a worker of another.
pub const PROTOCOL: u32 = 1;

/// The operations of protocol 1 (python/arlpipe/worker.py `OP_*`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Op {
    /// Construct the agent: JSON {root, entry, obs_size, n_actions, params, seed}.
    Init = 1,
    /// Restore the agent from a folder (UTF-8 path).
    Load = 2,
    /// ε (f32) and an observation → the action (u32).
    Act = 3,
    /// action (u32), reward (f32), terminal (u8, 3 bytes padding), obs, next_obs → flags (u8: bit 0 a loss, bit 1
    /// a |TD|, 3 bytes padding), loss, |TD| (f32).
    Observe = 4,
    /// A task onset (u32, 1-based).
    Task = 5,
    /// Save the agent into a folder (UTF-8 path).
    Save = 6,
    /// The agent's memory in bytes (u64).
    Memory = 7,
    /// End the worker.
    Close = 8,
    /// Make a Gymnasium task sequence: JSON {root, tasks} → JSON {obs_size, n_actions}.
    EnvMake = 9,
    /// Switch to a task (u32, 0-based).
    EnvTask = 10,
    /// Reset with a seed (u64) → the observation (f32).
    EnvReset = 11,
    /// An action (u32) → flags (u8: bit 0 terminated, bit 1 truncated, 3 bytes padding),
    /// reward (f32), the observation (f32).
    EnvStep = 12,
    /// An `Observe` whose header also carries the next step's ε (16 bytes), then an `Act` on
    /// its `next_obs` → flags (u8, 3 bytes padding), loss, |TD| (f32), the action (u32).
    ObserveAct = 13,
}

/// What went wrong with a worker: its agent or env raised (the message holds the traceback),
/// or the process could not start or died (with its exit status and the tail of its stderr).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct BridgeError {
    /// What the worker hosts (an agent's entry, a benchmark's name), for messages.
    pub what: String,
    /// What happened.
    pub message: String,
}

/// A stage and its worker take turns (the stage steps the env, the worker acts), so they
/// share one CPU: a pipe's wake-up on the same CPU costs a few µs, across two CPUs of this
/// VM about 28 (a ping-pong of one byte: 8.6 µs a round trip on one CPU, 56 on two).
/// `ARLPIPE_PYTHON_PIN=0` leaves both where the scheduler puts them (for an agent that
/// runs threads of its own, such as PyTorch's). No byte depends on it.
///
/// A stage may hold several workers at once (a curve stage: its agent and two envs). The
/// first pins the thread and keeps its affinity from before; the others pin only their
/// process, to the same CPU; the last one dropped gives the thread its affinity back, in
/// whatever order they go.
struct CpuPin {
    thread: libc::pid_t,
}

thread_local! {
    /// The pins this thread holds and its affinity before the first.
    static PINS: std::cell::RefCell<(usize, Option<libc::cpu_set_t>)> = const { std::cell::RefCell::new((0, None)) };
}

impl CpuPin {
    /// Pins process `child`, and the calling thread unless it is pinned already, to the CPU
    /// the thread runs on now.
    fn share_current_cpu(child: u32) -> Option<CpuPin> {
        if std::env::var("ARLPIPE_PYTHON_PIN").is_ok_and(|v| v == "0") {
            return None;
        }
        let size = std::mem::size_of::<libc::cpu_set_t>();
        PINS.with(|pins| {
            let mut pins = pins.borrow_mut();
            // SAFETY: sched_getcpu and gettid take no arguments; cpu_set_t is plain data,
            // valid zeroed, and sched_{get,set}affinity read or write exactly `size` bytes.
            unsafe {
                let cpu = libc::sched_getcpu();
                if cpu < 0 {
                    return None;
                }
                let mut one: libc::cpu_set_t = std::mem::zeroed();
                libc::CPU_SET(cpu as usize, &mut one);
                if pins.0 == 0 {
                    let mut before: libc::cpu_set_t = std::mem::zeroed();
                    if libc::sched_getaffinity(0, size, &mut before) != 0 || libc::sched_setaffinity(0, size, &one) != 0 {
                        return None;
                    }
                    pins.1 = Some(before);
                }
                if libc::sched_setaffinity(child as libc::pid_t, size, &one) != 0 && pins.0 == 0 {
                    if let Some(before) = pins.1.take() {
                        libc::sched_setaffinity(0, size, &before);
                    }
                    return None;
                }
                pins.0 += 1;
                Some(CpuPin { thread: libc::gettid() })
            }
        })
    }
}

impl Drop for CpuPin {
    fn drop(&mut self) {
        // SAFETY: as above. A pin dropped on another thread (never, in the stages) leaves
        // that thread's affinity alone.
        unsafe {
            if libc::gettid() != self.thread {
                return;
            }
        }
        PINS.with(|pins| {
            let mut pins = pins.borrow_mut();
            pins.0 = pins.0.saturating_sub(1);
            if pins.0 == 0
                && let Some(before) = pins.1.take()
            {
                // SAFETY: as above.
                unsafe {
                    libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &before);
                }
            }
        });
    }
}

/// Lines of the worker's stderr kept for error messages.
const STDERR_TAIL_LINES: usize = 60;

/// A running worker and its pipes.
pub struct Worker {
    child: Child,
    input: BufWriter<ChildStdin>,
    output: BufReader<ChildStdout>,
    stderr_tail: Arc<Mutex<VecDeque<String>>>,
    request: Vec<u8>,
    reply: Vec<u8>,
    /// What it hosts, for messages.
    what: String,
    /// The CPU it shares with the stage's thread (dropped after the child is gone).
    _pin: Option<CpuPin>,
}

impl std::fmt::Debug for Worker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Worker").field("pid", &self.child.id()).field("hosts", &self.what).finish()
    }
}

fn bridge_err(what: &str, message: impl std::fmt::Display) -> BridgeError {
    BridgeError { what: what.to_string(), message: message.to_string() }
}

impl Worker {
    /// Starts `python -m arlpipe.worker` under `rt`'s interpreter, to host `what` (an agent's
    /// entry, a benchmark's name: for messages).
    pub fn start(rt: &PythonRuntime, what: &str) -> Result<Worker, BridgeError> {
        let mut command = Command::new(&rt.interpreter);
        match &rt.worker {
            Some(script) => command.arg("-u").arg(script),
            None => command.args(["-u", "-m", "arlpipe.worker"]),
        };
        let mut child = command
            .current_dir(&rt.root)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| bridge_err(what, format!("cannot start {} -m arlpipe.worker: {e}", rt.interpreter.display())))?;
        let (Some(stdin), Some(stdout), Some(stderr)) = (child.stdin.take(), child.stdout.take(), child.stderr.take()) else {
            return Err(bridge_err(what, "the worker's pipes were not opened"));
        };
        let stderr_tail = Arc::new(Mutex::new(VecDeque::new()));
        let tail = Arc::clone(&stderr_tail);
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines() {
                let Ok(line) = line else { break };
                let mut t = tail.lock().unwrap_or_else(|p| p.into_inner());
                if t.len() == STDERR_TAIL_LINES {
                    t.pop_front();
                }
                t.push_back(line);
            }
        });
        let pin = CpuPin::share_current_cpu(child.id());
        Ok(Worker {
            _pin: pin,
            child,
            input: BufWriter::with_capacity(1 << 16, stdin),
            output: BufReader::with_capacity(1 << 16, stdout),
            stderr_tail,
            request: Vec::new(),
            reply: Vec::new(),
            what: what.to_string(),
        })
    }

    /// The worker's stderr so far (its last lines), for an error message.
    fn stderr_text(&self) -> String {
        // the drain thread may still be reading the lines of a worker that just died
        std::thread::sleep(std::time::Duration::from_millis(50));
        let t = self.stderr_tail.lock().unwrap_or_else(|p| p.into_inner());
        t.iter().cloned().collect::<Vec<_>>().join("\n")
    }

    fn died(&mut self, doing: &str, e: std::io::Error) -> BridgeError {
        let status = self.child.try_wait().ok().flatten().map(|s| format!(" ({s})")).unwrap_or_default();
        let tail = self.stderr_text();
        let tail = if tail.is_empty() { String::new() } else { format!("\nits stderr:\n{tail}") };
        bridge_err(&self.what, format!("the worker died{status} while {doing}: {e}{tail}"))
    }

    /// Sends `op` with the payload `fill` writes, and returns the reply's payload (valid until
    /// the next call). A reply with status 1 (the agent raised) is an error with its traceback.
    pub fn call(&mut self, op: Op, fill: impl FnOnce(&mut Vec<u8>)) -> Result<&[u8], BridgeError> {
        self.request.clear();
        self.request.extend_from_slice(&[op as u8, 0, 0, 0, 0]);
        fill(&mut self.request);
        let n = u32::try_from(self.request.len() - 5).map_err(|_| bridge_err(&self.what, "a request over 4 GiB"))?;
        self.request[1..5].copy_from_slice(&n.to_le_bytes());
        let sent = self.input.write_all(&self.request).and_then(|_| self.input.flush());
        if let Err(e) = sent {
            return Err(self.died(&format!("taking request {op:?}"), e));
        }
        let mut head = [0u8; 5];
        if let Err(e) = self.output.read_exact(&mut head) {
            return Err(self.died(&format!("answering request {op:?}"), e));
        }
        let len = u32::from_le_bytes([head[1], head[2], head[3], head[4]]) as usize;
        self.reply.resize(len, 0);
        if let Err(e) = self.output.read_exact(&mut self.reply) {
            return Err(self.died(&format!("answering request {op:?}"), e));
        }
        if head[0] != 0 {
            let text = String::from_utf8_lossy(&self.reply).into_owned();
            let tail = self.stderr_text();
            let tail = if tail.is_empty() { String::new() } else { format!("\nits stderr:\n{tail}") };
            return Err(bridge_err(&self.what, format!("{op:?} raised:\n{}{tail}", text.trim_end())));
        }
        Ok(&self.reply)
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        // A polite close, then a kill for a worker that hangs in its agent's code.
        let _ = self.input.write_all(&[Op::Close as u8, 0, 0, 0, 0]).and_then(|_| self.input.flush());
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(5);
        while std::time::Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn affinity() -> Vec<usize> {
        // SAFETY: as in `CpuPin`: plain data of the size the calls take.
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            assert_eq!(libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set), 0);
            (0..libc::CPU_SETSIZE as usize).filter(|&c| libc::CPU_ISSET(c, &set)).collect()
        }
    }

    #[test]
    fn nested_pins_share_one_cpu_and_the_last_dropped_restores_the_thread_in_any_order() {
        std::thread::spawn(|| {
            let before = affinity();
            let mut a = Command::new("sleep").arg("5").spawn().unwrap();
            let mut b = Command::new("sleep").arg("5").spawn().unwrap();
            let first = CpuPin::share_current_cpu(a.id()).expect("a pin");
            let pinned = affinity();
            assert_eq!(pinned.len(), 1, "the thread shares one CPU with its worker");
            let second = CpuPin::share_current_cpu(b.id()).expect("a second pin");
            assert_eq!(affinity(), pinned, "a second worker joins the same CPU");
            drop(first);
            assert_eq!(affinity(), pinned, "the thread stays pinned while a worker is left");
            drop(second);
            assert_eq!(affinity(), before, "the last pin dropped gives the thread its affinity back");
            for c in [&mut a, &mut b] {
                let _ = c.kill();
                let _ = c.wait();
            }
        })
        .join()
        .unwrap();
    }
}
