"""Many environments of one task as a ``gymnasium.vector.VectorEnv``, stepped in Rust."""

import os

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _arlpipe
from .envs import params_json, seed_of, spaces_of


class ArlVectorEnv(VectorEnv):
    """``num_envs`` environments of task ``task`` of ``benchmark``, stepped together by a
    Rust thread pool (``threads`` workers, default one per core) with the GIL released,
    writing into arrays allocated once.

    Autoreset: Gymnasium's ``AutoresetMode.NEXT_STEP`` (its default, the one ``SyncVectorEnv``
    uses). When env i's episode ends at a step, the next ``step`` ignores action i, resets
    env i and returns its first observation with reward 0 and neither flag set.

    Seeds: ``reset(seed=s)`` seeds env i with ``s + i`` (as ``SyncVectorEnv`` does); a list
    gives each env its own. The arrays returned by ``step`` and ``reset`` are copies unless
    ``copy=False``, in which case they are overwritten by the next call.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, benchmark, task=1, num_envs=1, seed=None, threads=None, copy=True, **params):
        self._core = _arlpipe.VecEnv(
            str(benchmark).lower(), int(task), int(num_envs), seed_of(seed) or 0, params_json(params), int(threads or 0)
        )
        self.num_envs = self._core.num_envs
        self.single_observation_space, self.single_action_space = spaces_of(self._core)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.copy = copy
        self.task = int(task)
        n = self.num_envs
        self._obs = np.zeros((n, *self.single_observation_space.shape), np.float32)
        self._rewards = np.zeros(n, np.float32)
        self._terminated = np.zeros(n, np.bool_)
        self._truncated = np.zeros(n, np.bool_)
        self._actions = np.zeros(n, np.int64)

    @property
    def threads(self):
        """Workers of the thread pool."""
        return self._core.threads

    def _out(self, a):
        return a.copy() if self.copy else a

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is None:
            seeds = None
        elif isinstance(seed, (int, np.integer)):
            seeds = [seed_of(seed + i) for i in range(self.num_envs)]
        else:
            seeds = [seed_of(s) for s in seed]
        self._core.reset(seeds, self._obs)
        return self._out(self._obs), {"task": np.full(self.num_envs, self.task)}

    def step(self, actions):
        np.copyto(self._actions, np.asarray(actions).reshape(self.num_envs), casting="unsafe")
        self._core.step(self._actions, self._obs, self._rewards, self._terminated.view(np.uint8), self._truncated.view(np.uint8))
        info = {"task": np.full(self.num_envs, self.task)}
        return (
            self._out(self._obs),
            self._out(self._rewards),
            self._out(self._terminated),
            self._out(self._truncated),
            info,
        )


def make_vec(benchmark, task=1, num_envs=1, seed=None, threads=None, copy=True, **params):
    """``ArlVectorEnv(benchmark, task, num_envs, seed, threads, copy, **params)``."""
    return ArlVectorEnv(benchmark, task, num_envs, seed=seed, threads=threads, copy=copy, **params)
