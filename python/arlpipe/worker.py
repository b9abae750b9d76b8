"""The worker that hosts one Python agent for a stage the Rust engine computes.

The engine (src/learn/python/) starts ``python -m arlpipe.worker`` for each stage of a
``kind: python`` method, steps the benchmark itself and asks this process for the agent's
actions over the pipes: the protocol is private to the two and versioned by ``PROTOCOL``.
``--probe ROOT ENTRY`` instead checks an entry at plan time and prints, as one JSON line,
what keys its stages (see ``arlpipe.agent``).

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

_HEADER = struct.Struct("<BI")
_OBSERVE_HEAD = struct.Struct("<IfB3x")  # 12 bytes: the observations start aligned
_EPSILON = struct.Struct("<f")
_ACTION = struct.Struct("<I")
_MEMORY = struct.Struct("<Q")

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


def load_entry(root: str, entry: str):
    """The callable ``entry`` names and the folder whose modules are the agent's own code
    (the file's folder, or the top-level package's parent) and the base its paths are
    written against (the pipeline's folder, or that parent)."""
    where, name = split_entry(entry)
    if is_file_entry(where):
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
        own, base = folder, os.path.normpath(root)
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
    by_top = importlib.metadata.packages_distributions()
    distributions = {}
    for top in sorted(tops - set(sys.stdlib_module_names) - own_names):
        for dist in by_top.get(top, []):
            try:
                distributions[dist] = importlib.metadata.version(dist)
            except importlib.metadata.PackageNotFoundError:
                pass
    # the worker's own package keys every Python stage: its frames and calls are what runs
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
        "deterministic": bool(getattr(target, "deterministic", False)),
    }


class Worker:
    def __init__(self, inp, out):
        self.inp = inp
        self.out = out
        self.agent = None
        self.obs_size = 0
        self.n_actions = 0

    def reply(self, payload: bytes = b"", status: int = 0) -> None:
        self.out.write(_HEADER.pack(status, len(payload)) + payload)
        self.out.flush()

    def read_exact(self, n: int) -> bytes:
        data = self.inp.read(n)
        if data is None or len(data) < n:
            raise EOFError
        return data

    def serve(self) -> None:
        import numpy as np

        f32 = np.dtype("<f4")
        while True:
            try:
                op, n = _HEADER.unpack(self.read_exact(_HEADER.size))
                payload = self.read_exact(n) if n else b""
            except EOFError:
                return
            try:
                if op == OP_ACT:
                    (eps,) = _EPSILON.unpack_from(payload)
                    obs = np.frombuffer(payload, f32, self.obs_size, _EPSILON.size)
                    self.reply(_ACTION.pack(self.action(self.agent.act(obs, eps))))
                elif op == OP_OBSERVE:
                    action, reward, terminal = _OBSERVE_HEAD.unpack_from(payload)
                    o = _OBSERVE_HEAD.size
                    obs = np.frombuffer(payload, f32, self.obs_size, o)
                    next_obs = np.frombuffer(payload, f32, self.obs_size, o + 4 * self.obs_size)
                    stats = self.agent.observe(obs, action, reward, next_obs, bool(terminal)) or {}
                    loss, td = stats.get("loss"), stats.get("td_abs")
                    flags = (loss is not None) | ((td is not None) << 1)
                    # as f32 (a diverged loss is inf, not an error of the bridge)
                    f32s = np.array([math.nan if loss is None else loss, math.nan if td is None else td], "<f4")
                    self.reply(bytes([flags]) + f32s.tobytes())
                elif op == OP_INIT:
                    msg = json.loads(payload)
                    cls, _, _ = load_entry(msg["root"], msg["entry"])
                    self.obs_size, self.n_actions = msg["obs_size"], msg["n_actions"]
                    self.agent = cls(self.obs_size, self.n_actions, msg["params"], msg["seed"])
                    deterministic = bool(getattr(self.agent, "deterministic", False))
                    self.reply(json.dumps({"deterministic": deterministic}).encode())
                elif op == OP_LOAD:
                    self.agent.load(payload.decode())
                    self.reply()
                elif op == OP_TASK:
                    hook = getattr(self.agent, "on_task_start", None)
                    if hook is not None:
                        hook(_ACTION.unpack(payload)[0])
                    self.reply()
                elif op == OP_SAVE:
                    self.agent.save(payload.decode())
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
    if len(argv) == 3 and argv[0] == "--probe":
        try:
            report = probe(argv[1], argv[2])
        except EntryError as e:
            report = {"error": {"kind": e.kind, "message": str(e)}}
        sys.stdout.write(json.dumps(report) + "\n")
        return 0
    if argv:
        sys.stderr.write("usage: python -m arlpipe.worker [--probe ROOT ENTRY]\n")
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
    sys.exit(main(sys.argv[1:]))
