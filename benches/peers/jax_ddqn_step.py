"""The double-DQN training step of `cargo bench --bench learn` (`ddqn_step/*`), in JAX.

The same step as arlpipe's `DqnAgent::observe` once its buffer is warm: store the transition
in a uniform replay of u8 observations (M = 1000), draw a minibatch of 32, decode it to f32,
and take one Adam step (lr 1e-3) on the squared TD error of a 3 x 256 ReLU Q-network, the
target r + 0.8 * Q_target(s', argmax_a Q_online(s', a)), the target net synced every 200
steps. Two times per benchmark size, each the best of 5 rounds of on-CPU time (process CPU
seconds, every thread counted) per step:

- `full`: the whole step as a user writes it (numpy replay and sampling on the host, the
  batch handed to a `jax.jit` update with optax);
- `compiled`: the jitted update alone, on a batch already on the device.

Run it pinned to one core, beside arlpipe's bench (`benches/peers/compare.sh` does both):

    taskset -c 0 python benches/peers/jax_ddqn_step.py

Optional, not part of CI: needs `pip install jax optax` (tested with jax 0.10.2, optax 0.2.9).
"""

import os

# One thread for XLA's CPU backend, so the step is compared with arlpipe's single thread.
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")

import time  # noqa: E402

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import optax  # noqa: E402

HIDDEN = (256, 256, 256)
BATCH, CAPACITY, GAMMA, LR, SYNC = 32, 1000, 0.8, 1e-3, 200
SIZES = {"po_20x20x3": (1200, 4), "lf_12x100x3": (3600, 5)}


def init_mlp(key, sizes):
    params = []
    for fan_in, fan_out in zip(sizes[:-1], sizes[1:]):
        key, k = jax.random.split(key)
        bound = (6.0 / fan_in) ** 0.5
        params.append((jax.random.uniform(k, (fan_in, fan_out), jnp.float32, -bound, bound), jnp.zeros((fan_out,), jnp.float32)))
    return params


def forward(params, x):
    for w, b in params[:-1]:
        x = jax.nn.relu(x @ w + b)
    w, b = params[-1]
    return x @ w + b


def make_update(opt):
    def loss(params, target, s, a, r, s2, done):
        q = jnp.take_along_axis(forward(params, s), a[:, None], axis=1)[:, 0]
        a2 = jnp.argmax(forward(params, s2), axis=1)
        q2 = jnp.take_along_axis(forward(target, s2), a2[:, None], axis=1)[:, 0]
        y = jax.lax.stop_gradient(r + GAMMA * (1.0 - done) * q2)
        return jnp.mean((q - y) ** 2)

    @jax.jit
    def update(params, target, opt_state, s, a, r, s2, done):
        value, grads = jax.value_and_grad(loss)(params, target, s, a, r, s2, done)
        updates, opt_state = opt.update(grads, opt_state, params)
        return optax.apply_updates(params, updates), opt_state, value

    return update


def best_cpu_time(step, n, rounds=5):
    best = float("inf")
    for _ in range(rounds):
        spent, done = 0.0, 0
        while done < max(1, n // rounds) or spent < 0.1:
            t0 = time.process_time()
            step()
            spent += time.process_time() - t0
            done += 1
        best = min(best, spent / done)
    return best


def bench(name, obs_len, n_actions):
    rng = np.random.default_rng(1)
    opt = optax.adam(LR)
    params = init_mlp(jax.random.PRNGKey(1), (obs_len, *HIDDEN, n_actions))
    target = params
    opt_state = opt.init(params)
    update = make_update(opt)
    pool = rng.integers(0, 256, size=(64, obs_len), dtype=np.uint8)
    buf_s = np.zeros((CAPACITY, obs_len), np.uint8)
    buf_s2 = np.zeros((CAPACITY, obs_len), np.uint8)
    buf_a = np.zeros(CAPACITY, np.int32)
    buf_r = np.zeros(CAPACITY, np.float32)
    buf_d = np.zeros(CAPACITY, np.float32)
    state = {"i": 0, "params": params, "target": target, "opt": opt_state}

    def full_step():
        i = state["i"]
        slot = i % CAPACITY
        buf_s[slot], buf_s2[slot] = pool[i % 64], pool[(i + 3) % 64]
        buf_a[slot], buf_r[slot], buf_d[slot] = i % n_actions, 0.1, 0.0
        idx = rng.integers(0, min(i + 1, CAPACITY), size=BATCH)
        s = buf_s[idx].astype(np.float32) / 255.0
        s2 = buf_s2[idx].astype(np.float32) / 255.0
        p, o, value = update(state["params"], state["target"], state["opt"], s, buf_a[idx], buf_r[idx], s2, buf_d[idx])
        value.block_until_ready()
        state["params"], state["opt"] = p, o
        if i % SYNC == 0:
            state["target"] = p
        state["i"] = i + 1

    for _ in range(1000):  # warm the buffer, compile
        full_step()
    full = best_cpu_time(full_step, 100)

    idx = rng.integers(0, CAPACITY, size=BATCH)
    batch = [jnp.asarray(x) for x in (buf_s[idx] / np.float32(255.0), buf_a[idx], buf_r[idx], buf_s2[idx] / np.float32(255.0), buf_d[idx])]
    batch[0], batch[3] = batch[0].astype(jnp.float32), batch[3].astype(jnp.float32)

    def compiled_step():
        p, o, value = update(state["params"], state["target"], state["opt"], *batch)
        value.block_until_ready()
        state["params"], state["opt"] = p, o

    compiled_step()
    compiled = best_cpu_time(compiled_step, 100)
    print(f"jax ddqn_step/{name}: full {full * 1e3:.3f} ms, compiled {compiled * 1e3:.3f} ms on-CPU per step (jax {jax.__version__}, optax {optax.__version__})", flush=True)


if __name__ == "__main__":
    for name, (obs_len, n_actions) in SIZES.items():
        bench(name, obs_len, n_actions)
