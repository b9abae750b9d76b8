"""The worker that hosts one Python agent for a stage the Rust engine computes.

The engine (src/learn/python/) starts ``python -m arlpipe.worker`` for each stage of a
``kind: python`` method, steps the benchmark itself and asks this process for the agent's
actions over the pipes: the protocol is private to the two and versioned by ``PROTOCOL``.
``--probe ROOT ENTRY`` instead checks an entry at plan time and prints, as one JSON line,
what keys its stages (see ``arlpipe.agent``); ``--probe-env ROOT TASKS`` does the same for a
Gymnasium task sequence (a benchmark of kind gymnasium), whose envs the same worker hosts
for a stage (``OP_ENV_*``).

Frames, little-endian: the engine sends ``op: u8, length: u32, payload``; the worker answers
``status: u8 (0 ok, 1 the agent raised), length: u32, payload``. A raised exception answers
with its traceback and the worker goes on reading (the engine then fails the stage).
"""

from __future__ import annotations

import importlib
import importlib.metadata
import importlib.util
import json
import math
import os
import struct
import sys
import traceback

PROTOCOL = 1

OP_INIT, OP_LOAD, OP_ACT, OP_OBSERVE, OP_TASK, OP_SAVE, OP_MEMORY, OP_CLOSE = range(1, 9)
# a Gymnasium task sequence (a benchmark of kind gymnasium)
OP_ENV_MAKE, OP_ENV_TASK, OP_ENV_RESET, OP_ENV_STEP = range(9, 13)
# observe a transition, then act on its next observation: one round trip for a step whose
# episode goes on
OP_OBSERVE_ACT = 13

_HEADER = struct.Struct("<BI")
_OBSERVE_HEAD = struct.Struct("<IfB3x")  # 12 bytes: the observations start aligned
_EPSILON = struct.Struct("<f")
_ACTION = struct.Struct("<I")
_MEMORY = struct.Struct("<Q")
_SEED = struct.Struct("<Q")
_OBSERVE_ACT_HEAD = struct.Struct("<IfB3xf")  # action, reward, flags (bit 0 terminal, bit 1 obs not resent), the next step's ε
_STATS = struct.Struct("<B3xff")  # flags (bit 0 a loss, bit 1 a |TD|), loss, |TD|
_STATS_ACTION = struct.Struct("<B3xffI")  # the same, then the next action
_STEP_HEAD = struct.Struct("<B3xf")  # flags (bit 0 terminated, bit 1 truncated), reward

REQUIRED = ("act", "observe", "save", "load")


class EntryError(Exception):
    """An entry that cannot be loaded; ``kind`` says which part is wrong."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


def split_entry(entry: str) -> tuple[str, str]:
    """``FILE.py:Name`` or ``module:Name`` into its two halves."""
    where, sep, name = entry.rpartition(":")
    if not sep or not where or not name:
        raise EntryError("syntax", f"entry `{entry}` is not `FILE.py:Name` or `module:Name`")
    return where, name


def is_file_entry(where: str) -> bool:
    return where.endswith(".py") or "/" in where or os.sep in where


def import_file(root: str, where: str):
    """The module of file ``where`` (relative to ``root``), imported under its stem with its
    folder on sys.path (so its sibling modules import), and the file's path."""
    path = os.path.normpath(os.path.join(root, where))
    if not os.path.isfile(path):
        raise EntryError("missing_file", f"no file `{where}` beside the pipeline (looked for {path})")
    folder = os.path.dirname(path)
    if folder not in sys.path:
        sys.path.insert(0, folder)
    module_name = os.path.splitext(os.path.basename(path))[0]
    spec = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    try:
        spec.loader.exec_module(module)
    except Exception:
        raise EntryError("import", f"importing `{where}` raised:\n{traceback.format_exc()}")
    return module, path


def load_entry(root: str, entry: str):
    """The callable ``entry`` names and the folder whose modules are the agent's own code
    (the file's folder, or the top-level package's parent) and the base its paths are
    written against (the pipeline's folder, or that parent)."""
    where, name = split_entry(entry)
    if is_file_entry(where):
        module, path = import_file(root, where)
        own, base = os.path.dirname(path), os.path.normpath(root)
    else:
        try:
            module = importlib.import_module(where)
        except ModuleNotFoundError as e:
            raise EntryError("missing_module", f"no module `{where}` in this interpreter ({sys.executable}): {e}")
        except Exception:
            raise EntryError("import", f"importing `{where}` raised:\n{traceback.format_exc()}")
        top = sys.modules[where.split(".")[0]]
        top_file = getattr(top, "__file__", None)
        if top_file is None:
            raise EntryError("missing_module", f"module `{where}` has no source file to key")
        own = os.path.dirname(top_file) if os.path.basename(top_file) == "__init__.py" else top_file
        base = os.path.dirname(own) if os.path.basename(top_file) == "__init__.py" else os.path.dirname(top_file)
    if not hasattr(module, name):
        raise EntryError("missing_attr", f"`{where}` defines no `{name}`")
    target = getattr(module, name)
    if not callable(target):
        raise EntryError("not_callable", f"`{where}:{name}` is a {type(target).__name__}, not a class or function")
    missing = [m for m in REQUIRED if not callable(getattr(target, m, None))]
    if missing:
        raise EntryError("protocol", f"`{where}:{name}` lacks {', '.join(missing)} (arlpipe.agent.Agent lists the methods)")
    return target, own, base


def _under(path: str, folder: str) -> bool:
    try:
        return os.path.commonpath([os.path.realpath(path), os.path.realpath(folder)]) == os.path.realpath(folder)
    except ValueError:
        return False


def imported_tops(path: str) -> set[str]:
    """The top-level names of the absolute imports in the source file ``path``."""
    import ast

    with open(path, "rb") as f:
        tree = ast.parse(f.read(), path)
    tops = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            tops.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            tops.add(node.module.split(".")[0])
    return tops


def probe(root: str, entry: str) -> dict:
    """What keys ``entry``'s stages: its own source files (relative to the pipeline's folder
    or the package's parent), the interpreter, and the distributions its own modules import
    (read from their import statements)."""
    target, own, base = load_entry(root, entry)
    sources, own_names, tops = set(), set(), set()
    for name, module in list(sys.modules.items()):
        f = getattr(module, "__file__", None)
        if f is not None and _under(f, own) and f.endswith(".py"):
            sources.add(os.path.relpath(os.path.realpath(f), os.path.realpath(base)).replace(os.sep, "/"))
            own_names.add(name.split(".")[0])
            tops |= imported_tops(f)
    return record(sources, base, tops - own_names, bool(getattr(target, "deterministic", False)))


def record(sources: set, base: str, tops: set, deterministic: bool) -> dict:
    """What a probe reports: the user's source files (relative to ``base``), the
    distributions of the top-level modules ``tops`` (the standard library left out, and
    arlpipe's own always in: the worker's frames and calls are what runs), the interpreter
    and the worker."""
    by_top = importlib.metadata.packages_distributions()
    distributions = {}
    for top in sorted(tops - set(sys.stdlib_module_names)):
        for dist in by_top.get(top, []):
            try:
                distributions[dist] = importlib.metadata.version(dist)
            except importlib.metadata.PackageNotFoundError:
                pass
    distributions["arlpipe"] = importlib.metadata.version("arlpipe")
    return {
        "protocol": PROTOCOL,
        "python": "{}.{}.{}".format(*sys.version_info[:3]),
        "implementation": sys.implementation.name,
        "executable": sys.executable,
        "worker": os.path.realpath(__file__),
        "sources": sorted(sources),
        "base": os.path.realpath(base),
        "distributions": distributions,
        "deterministic": deterministic,
    }


def load_callable(root: str, entry: str):
    """A wrapper class (or any callable) named like an agent's entry, without the protocol
    check."""
    where, name = split_entry(entry)
    module = import_file(root, where)[0] if is_file_entry(where) else importlib.import_module(where)
    target = getattr(module, name, None)
    if not callable(target):
        raise EntryError("missing_attr", f"`{entry}` names no class or function")
    return target


def observation_codec(space):
    """How an observation of ``space`` becomes the f32 vector arlpipe's learners take: values
    that are multiples of 1/255 in [0, 1], which their byte buffers hold exactly. A uint8
    Box: value / 255; Discrete(n): one-hot; MultiBinary: 0/1. Anything else is refused, with
    what to do."""
    import numpy as np
    from gymnasium import spaces

    if isinstance(space, spaces.Box) and space.dtype == np.uint8:
        size = int(np.prod(space.shape))
        return size, lambda o: np.asarray(o, np.float32).reshape(-1) / np.float32(255)
    if isinstance(space, spaces.Discrete):
        n, start = int(space.n), int(space.start)

        def one_hot(o):
            v = np.zeros(n, np.float32)
            v[int(o) - start] = 1
            return v

        return n, one_hot
    if isinstance(space, spaces.MultiBinary):
        size = int(np.prod(space.shape))
        return size, lambda o: np.asarray(o, np.float32).reshape(-1)
    raise EntryError(
        "space",
        f"observation space {space} cannot be stored exactly: arlpipe's learners keep observations as bytes "
        "(multiples of 1/255 in [0, 1]); a uint8 Box, Discrete or MultiBinary space fits (wrap the env, e.g. with a "
        "wrapper of yours in `wrappers:` that quantises to uint8)",
    )


class TaskSequence:
    """The tasks of a benchmark of kind gymnasium: one env per task, made when first used."""

    def __init__(self, root: str, tasks: list):
        import gymnasium

        self.gymnasium = gymnasium
        self.root, self.tasks = root, tasks
        self.envs = {}
        self.current = None
        self.obs_size = None
        self.n_actions = None

    def make(self, i: int):
        from gymnasium import spaces

        if i in self.envs:
            return self.envs[i]
        t = self.tasks[i]
        where = f"task {i + 1} (`{t['id']}`)"
        try:
            env = self.gymnasium.make(t["id"], **t.get("kwargs", {}))
        except Exception as e:
            raise EntryError("env", f"{where}: gymnasium.make raised {type(e).__name__}: {e}")
        for w in t.get("wrappers", []):
            env = load_callable(self.root, w)(env)
        if not isinstance(env.action_space, spaces.Discrete):
            raise EntryError("space", f"{where}: action space {env.action_space} is not Discrete (arlpipe's protocol takes discrete actions)")
        size, codec = observation_codec(env.observation_space)
        n = int(env.action_space.n)
        if self.obs_size is None:
            self.obs_size, self.n_actions = size, n
        elif (size, n) != (self.obs_size, self.n_actions):
            raise EntryError("space", f"{where}: {size} observation values and {n} actions, task 1 has {self.obs_size} and {self.n_actions}: every task of a sequence must share them")
        self.envs[i] = (env, codec, int(env.action_space.start))
        return self.envs[i]

    def cap(self, i: int) -> int:
        """The task's own episode cap: its spec's max_episode_steps, else the env's
        ``max_steps`` (MiniGrid's), else 0 (none known)."""
        env = self.envs[i][0]
        spec = env.spec
        if spec is not None and spec.max_episode_steps:
            return int(spec.max_episode_steps)
        return int(getattr(env.unwrapped, "max_steps", 0) or 0)


def probe_env(root: str, tasks: list) -> dict:
    """Every task made once: the shared observation size and actions, each task's episode
    cap, and what keys the sequence (wrapper sources, the distributions of the envs'
    modules, gymnasium's version)."""
    import gymnasium

    seq = TaskSequence(root, tasks)
    caps = []
    for i in range(len(tasks)):
        seq.make(i)
        caps.append(seq.cap(i))
    tops, sources = {"gymnasium"}, set()
    for t in tasks:
        env_id = t["id"]
        if ":" in env_id:
            tops.add(env_id.split(":")[0].split(".")[0])
        spec = gymnasium.spec(env_id.split(":")[-1])
        entry = spec.entry_point if isinstance(spec.entry_point, str) else getattr(spec.entry_point, "__module__", "")
        if entry:
            tops.add(entry.split(":")[0].split(".")[0])
        for w in t.get("wrappers", []):
            where, _ = split_entry(w)
            if is_file_entry(where):
                path = os.path.normpath(os.path.join(root, where))
                sources.add(os.path.relpath(os.path.realpath(path), os.path.realpath(root)).replace(os.sep, "/"))
                tops |= imported_tops(path)
            else:
                tops.add(where.split(".")[0])
    report = record(sources, root, tops, True)
    report.update(obs_size=seq.obs_size, n_actions=seq.n_actions, caps=caps)
    return report


def _stats(stats) -> tuple[int, float, float]:
    """What `observe` returned (a dict with `loss` and `td_abs`, either absent, or None) as the
    answer's flags (bit 0 a loss, bit 1 a |TD|), loss and |TD|, both rounded to f32 (a diverged
    loss is inf, not an error of the bridge)."""
    import numpy as np

    stats = stats or {}
    loss, td = stats.get("loss"), stats.get("td_abs")
    flags = int(loss is not None) | (int(td is not None) << 1)
    f32s = np.array([math.nan if loss is None else loss, math.nan if td is None else td], "<f4")
    return flags, float(f32s[0]), float(f32s[1])


class Worker:
    def __init__(self, inp, out):
        self.inp = inp
        self.out = out
        self.agent = None
        self.obs_size = 0
        self.n_actions = 0
        self.sequence = None
        self.env = None
        self.buffers = [bytearray(1 << 16), bytearray(1 << 16)]
        self.turn = 0
        # the next observation of the last ObserveAct, a view into its payload's buffer
        self.last_next_obs = None

    def reply(self, payload: bytes = b"", status: int = 0) -> None:
        self.out.write(_HEADER.pack(status, len(payload)) + payload)
        self.out.flush()

    def read_exact(self, n: int) -> bytes:
        data = self.inp.read(n)
        if data is None or len(data) < n:
            raise EOFError
        return data

    def read_payload(self, n: int) -> memoryview:
        """The next payload, read into one of two buffers taken in turn: the previous
        payload stays intact while this one is served (an ObserveAct that does not resend
        its observation reads it there)."""
        buf = self.buffers[self.turn]
        if len(buf) < n:
            buf = self.buffers[self.turn] = bytearray(max(n, 2 * len(buf)))
        self.turn ^= 1
        view = memoryview(buf)[:n]
        got = 0
        while got < n:
            k = self.inp.readinto(view[got:])
            if not k:
                raise EOFError
            got += k
        return view

    def serve(self) -> None:
        import numpy as np

        f32 = np.dtype("<f4")
        while True:
            try:
                op, n = _HEADER.unpack(self.read_exact(_HEADER.size))
                payload = self.read_payload(n) if n else b""
            except EOFError:
                return
            try:
                if op != OP_OBSERVE_ACT:
                    # its buffer is about to be reused: only the next ObserveAct may read it
                    self.last_next_obs = None
                if op == OP_OBSERVE_ACT:
                    action, reward, flags_in, eps = _OBSERVE_ACT_HEAD.unpack_from(payload)
                    o = _OBSERVE_ACT_HEAD.size
                    if flags_in & 2:
                        # the observation is the last ObserveAct's next one, not sent again
                        if self.last_next_obs is None:
                            raise RuntimeError("ObserveAct without its observation, and none kept (protocol error)")
                        obs = self.last_next_obs
                        next_obs = np.frombuffer(payload, f32, self.obs_size, o)
                    else:
                        obs = np.frombuffer(payload, f32, self.obs_size, o)
                        next_obs = np.frombuffer(payload, f32, self.obs_size, o + 4 * self.obs_size)
                    self.last_next_obs = next_obs
                    stats = _stats(self.agent.observe(obs, action, reward, next_obs, bool(flags_in & 1)))
                    self.reply(_STATS_ACTION.pack(*stats, self.action(self.agent.act(next_obs, eps))))
                elif op == OP_ACT:
                    (eps,) = _EPSILON.unpack_from(payload)
                    obs = np.frombuffer(payload, f32, self.obs_size, _EPSILON.size)
                    self.reply(_ACTION.pack(self.action(self.agent.act(obs, eps))))
                elif op == OP_OBSERVE:
                    action, reward, terminal = _OBSERVE_HEAD.unpack_from(payload)
                    o = _OBSERVE_HEAD.size
                    obs = np.frombuffer(payload, f32, self.obs_size, o)
                    next_obs = np.frombuffer(payload, f32, self.obs_size, o + 4 * self.obs_size)
                    self.reply(_STATS.pack(*_stats(self.agent.observe(obs, action, reward, next_obs, bool(terminal)))))
                elif op == OP_ENV_STEP:
                    env, codec, start = self.env
                    obs, reward, terminated, truncated, _ = env.step(_ACTION.unpack(payload)[0] + start)
                    flags = bool(terminated) | (bool(truncated) << 1)
                    self.reply(_STEP_HEAD.pack(flags, float(reward)) + codec(obs).astype("<f4").tobytes())
                elif op == OP_ENV_RESET:
                    env, codec, _ = self.env
                    obs, _ = env.reset(seed=_SEED.unpack(payload)[0])
                    self.reply(codec(obs).astype("<f4").tobytes())
                elif op == OP_ENV_TASK:
                    self.env = self.sequence.make(_ACTION.unpack(payload)[0])
                    self.reply()
                elif op == OP_ENV_MAKE:
                    msg = json.loads(bytes(payload))
                    self.sequence = TaskSequence(msg["root"], msg["tasks"])
                    self.env = self.sequence.make(0)
                    self.reply(json.dumps({"obs_size": self.sequence.obs_size, "n_actions": self.sequence.n_actions}).encode())
                elif op == OP_INIT:
                    msg = json.loads(bytes(payload))
                    cls, _, _ = load_entry(msg["root"], msg["entry"])
                    self.obs_size, self.n_actions = msg["obs_size"], msg["n_actions"]
                    self.agent = cls(self.obs_size, self.n_actions, msg["params"], msg["seed"])
                    deterministic = bool(getattr(self.agent, "deterministic", False))
                    self.reply(json.dumps({"deterministic": deterministic}).encode())
                elif op == OP_LOAD:
                    self.agent.load(bytes(payload).decode())
                    self.reply()
                elif op == OP_TASK:
                    hook = getattr(self.agent, "on_task_start", None)
                    if hook is not None:
                        hook(_ACTION.unpack(payload)[0])
                    self.reply()
                elif op == OP_SAVE:
                    self.agent.save(bytes(payload).decode())
                    self.reply()
                elif op == OP_MEMORY:
                    size = getattr(self.agent, "memory_bytes", None)
                    self.reply(_MEMORY.pack(int(size()) if size is not None else 0))
                elif op == OP_CLOSE:
                    self.reply()
                    return
                else:
                    self.reply(f"unknown operation {op} (protocol {PROTOCOL})".encode(), 1)
            except Exception as e:
                text = e.args[0] if isinstance(e, EntryError) else traceback.format_exc()
                self.reply(text.encode(errors="replace"), 1)

    def action(self, a) -> int:
        try:
            i = int(a)
        except (TypeError, ValueError):
            raise TypeError(f"act returned {a!r}, not an action (an int in 0..{self.n_actions - 1})")
        if not 0 <= i < self.n_actions or i != a:
            raise ValueError(f"act returned {a!r}, not an action (an int in 0..{self.n_actions - 1})")
        return i


def main(argv: list[str]) -> int:
    if len(argv) == 3 and argv[0] == "--probe-env":
        try:
            report = probe_env(argv[1], json.loads(argv[2]))
        except EntryError as e:
            report = {"error": {"kind": e.kind, "message": str(e)}}
        except Exception:
            report = {"error": {"kind": "env", "message": traceback.format_exc()}}
        sys.stdout.write(json.dumps(report) + "\n")
        return 0
    if len(argv) == 3 and argv[0] == "--probe":
        try:
            report = probe(argv[1], argv[2])
        except EntryError as e:
            report = {"error": {"kind": e.kind, "message": str(e)}}
        sys.stdout.write(json.dumps(report) + "\n")
        return 0
    if argv:
        sys.stderr.write("usage: python -m arlpipe.worker [--probe ROOT ENTRY | --probe-env ROOT TASKS_JSON]\n")
        return 2
    # The frames own the real stdin and stdout; the agent's prints go to stderr (the
    # engine keeps its tail for error messages) and a read of stdin sees nothing.
    inp = os.fdopen(os.dup(0), "rb")
    out = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    sys.stdout = sys.stderr
    Worker(inp, out).serve()
    return 0


if __name__ == "__main__":
    # run as a script (the engine's way: no import of the whole package), its own folder is
    # sys.path[0], where arlpipe's modules would shadow an agent's `import agent`
    if sys.path and os.path.realpath(sys.path[0] or ".") == os.path.dirname(os.path.realpath(__file__)):
        del sys.path[0]
    sys.exit(main(sys.argv[1:]))
