"""Env steps per second from Python beside the Rust-native speed of the same task, measured
in one process one after the other (so a busy machine depresses both alike: the ratios are
what to compare), and Gymnasium's CartPole-v1 as a reference point.

    python python/benchmarks/steps_per_second.py [benchmark] [task] [steps]

Rows: native (one env stepped by a Rust loop, one core); arlpipe.make (one env, a Python
loop); make_vec with 1, 2 and 8 envs on a pool of `threads` workers (default: the cores);
CartPole-v1. The actions are `t mod n_actions` everywhere (they decide episode lengths and
so how often envs reset). "per core" divides by the workers the row can use.
"""

import os
import sys
import time

import gymnasium
import numpy as np

import arlpipe
from arlpipe import _arlpipe

benchmark = sys.argv[1] if len(sys.argv) > 1 else "po"
task = int(sys.argv[2]) if len(sys.argv) > 2 else 1
steps = int(sys.argv[3]) if len(sys.argv) > 3 else 4000
cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()

rows = []


def native():
    return steps / _arlpipe.native_seconds(benchmark, task, steps, 0, "{}")


def single():
    env = arlpipe.make(benchmark, task)
    n = env.action_space.n
    env.reset(seed=0)
    start = time.perf_counter()
    for t in range(steps):
        _, _, term, trunc, _ = env.step(t % n)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - start)


def vector(num_envs):
    venv = arlpipe.make_vec(benchmark, task, num_envs, copy=False)
    n = venv.single_action_space.n
    venv.reset(seed=0)
    iters = max(1, steps // num_envs)
    start = time.perf_counter()
    for t in range(iters):
        venv.step(np.full(num_envs, t % n))
    return iters * num_envs / (time.perf_counter() - start), venv.threads


def cartpole():
    env = gymnasium.make("CartPole-v1")
    env.reset(seed=0)
    start = time.perf_counter()
    for t in range(steps * 10):
        _, _, term, trunc, _ = env.step(t % 2)
        if term or trunc:
            env.reset()
    return steps * 10 / (time.perf_counter() - start)


nat = native()
rows.append(("native (Rust loop, 1 env)", nat, 1))
sgl = single()
rows.append(("arlpipe.make, 1 env", sgl, 1))
for k in (1, 2, 8):
    sps, threads = vector(k)
    rows.append((f"make_vec, {k} envs", sps, min(threads, k)))
nat2 = native()  # once more at the end: the machine's load may drift during the run
rows.append(("native again", nat2, 1))
rows.append(("CartPole-v1 (gymnasium, Python)", cartpole(), 1))

base = (nat + nat2) / 2
print(f"{benchmark.upper()}{task}, {steps} steps per row, {cores} cores usable")
print(f"{'':34} {'steps/s':>10} {'per core':>10} {'of native/core':>15}")
for name, sps, used in rows:
    print(f"{name:34} {sps:10.0f} {sps / used:10.0f} {sps / used / base:14.0%}")
overhead = 1 / sgl - 1 / base
print(f"Python overhead of one env: {overhead * 1e6:.1f} µs per step ({1 / base * 1e6:.1f} µs native)")
