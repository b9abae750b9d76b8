"""One benchmark task as a ``gymnasium.Env``."""

import json

import gymnasium
import numpy as np

from . import _arlpipe

BENCHMARKS = ("lf", "po", "rp")


def params_json(params):
    """Benchmark parameters (``arlpipe list``'s names) as the JSON object the library checks
    like a pipeline file's ``bench: {id: {...}}``."""
    try:
        return json.dumps(params)
    except TypeError as e:
        raise ValueError(f"benchmark parameters must be numbers, booleans, strings or lists of them: {e}") from None


def spaces_of(core):
    """(observation space, action space) of a compiled env: a float32 ``Box`` in [0, 1] of
    the observation's (height, width, channels) and ``Discrete(n_actions)``."""
    obs = gymnasium.spaces.Box(0.0, 1.0, shape=core.obs_shape, dtype=np.float32)
    return obs, gymnasium.spaces.Discrete(core.n_actions)


def seed_of(seed):
    """A 64-bit seed for the library's stream (Gymnasium allows any non-negative int)."""
    if seed is None:
        return None
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed) % (1 << 64)


class ArlEnv(gymnasium.Env):
    """Task ``task`` (1-based) of benchmark ``benchmark`` (``lf``, ``po``, ``rp``).

    Observations are float32 height × width × 3 images in [0, 1] (multiples of 1/255);
    actions are ``Discrete``. ``info`` holds ``task`` (1-based) and, after a step,
    ``reward`` (the paper's r_t, the step's reward). Episodes end by the benchmark's own
    rules: ``terminated`` for its terminal rules (including PO's 30 and RP's 80 step
    limits, which the paper counts as terminal), ``truncated`` only for LF's
    ``max_episode_steps``. ``reset()`` without a seed continues the stream the last seed
    started, like ``arlpipe sim --seed``'s consecutive episodes.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 15}

    def __init__(self, benchmark, task=1, seed=None, render_mode=None, **params):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self._core = _arlpipe.Env(str(benchmark).lower(), int(task), seed_of(seed) or 0, params_json(params))
        self.render_mode = render_mode
        self.observation_space, self.action_space = spaces_of(self._core)
        self.benchmark = self._core.benchmark
        self.params = dict(params)

    @property
    def task(self):
        """The current task, 1-based."""
        return self._core.task

    def set_task(self, task):
        """Switches to ``task`` (1-based) from the next reset on."""
        self._core.set_task(int(task))

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        obs = np.empty(self.observation_space.shape, np.float32)
        self._core.reset(seed_of(seed), obs)
        return obs, {"task": self._core.task}

    def step(self, action):
        obs = np.empty(self.observation_space.shape, np.float32)
        reward, terminated, truncated = self._core.step(int(action), obs)
        return obs, float(reward), terminated, truncated, {"task": self._core.task, "reward": float(reward)}

    def render(self):
        """The full camera image of the current state (uint8, height × width × 3)."""
        if self.render_mode != "rgb_array":
            return None
        h, w, data = self._core.camera()
        return np.frombuffer(data, np.uint8).reshape(h, w, 3).copy()


def make(benchmark, task=1, seed=None, render_mode=None, **params):
    """``ArlEnv(benchmark, task, seed, **params)``: every parameter of ``arlpipe list``
    is a keyword (``supersample=5``, ``speed_scale=0.3``); a wrong name or value raises
    ``ValueError`` naming it."""
    return ArlEnv(benchmark, task, seed=seed, render_mode=render_mode, **params)
