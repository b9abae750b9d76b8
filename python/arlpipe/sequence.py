"""The continual task sequence of the paper's protocol and its measures P[m][n], P and F."""

import gymnasium
import numpy as np

from . import _arlpipe
from .envs import ArlEnv, params_json, seed_of


def evaluate(policy, benchmark, task, episodes=10, seed=0, **params):
    """The mean return of ``policy`` (a callable observation → action) over ``episodes``
    greedy episodes of ``task``, each capped like an ``eval`` stage (LF and PO 30 steps,
    RP 80): one cell P[m][n], by the library's own evaluation. The spawns come from
    ``seed``, so two calls with one seed score a policy on the same episodes."""
    env = ArlEnv(benchmark, task, **params)  # checks the parameters and gives the shape
    shape = env.observation_space.shape

    def act(obs_bytes):
        return policy(np.frombuffer(obs_bytes, np.float32).reshape(shape))

    return _arlpipe.evaluate(env.benchmark, int(task), int(episodes), seed_of(seed), params_json(params), act)


def measures(P):
    """``{"P": final performance, "F": forgetting}`` of the matrix ``P`` (N × N,
    ``P[m][n]`` the return on task m after training task n, None or NaN where missing),
    computed by the library's measures (``protocol::PerformanceMatrix``); a measure that
    needs a missing cell is None."""
    rows = [[None if v is None or v != v else float(v) for v in row] for row in P]
    p, f = _arlpipe.measures(rows)
    return {"P": p, "F": f}


class SequenceEnv(gymnasium.Env):
    """One environment whose task switches at fixed step counts, as the protocol trains:
    ``steps_per_task`` steps of ``tasks[0]``, then of ``tasks[1]``, … The agent is not told:
    the boundary's step ends the episode as truncated (the protocol starts each task with a
    reset) and only ``info["task"]`` says which task is on. After the last task's steps the
    env stays on the last task and ``info["sequence_done"]`` is True.

    ``evaluate_all(policy)`` scores a policy on every task of the sequence and records the
    column of P for the tasks finished so far; ``measures()`` gives P and F of it.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 15}

    def __init__(self, benchmark, tasks=(1, 2, 3, 4), steps_per_task=5000, seed=None, eval_episodes=10, eval_seed=0,
                 render_mode=None, **params):
        tasks = [int(t) for t in tasks]
        if not tasks:
            raise ValueError("tasks must name at least one task")
        if int(steps_per_task) < 1:
            raise ValueError(f"steps_per_task must be at least 1, got {steps_per_task}")
        self._env = ArlEnv(benchmark, tasks[0], seed=seed, render_mode=render_mode, **params)
        for t in tasks:  # every task checked now, not at its boundary
            self._env.set_task(t)
        self._env.set_task(tasks[0])
        self.tasks, self.steps_per_task = tasks, int(steps_per_task)
        self.benchmark, self.params = self._env.benchmark, dict(params)
        self.eval_episodes, self.eval_seed = int(eval_episodes), eval_seed
        self.observation_space, self.action_space = self._env.observation_space, self._env.action_space
        self.render_mode = render_mode
        self.total_steps = 0
        n = len(tasks)
        self.P = [[None] * n for _ in range(n)]

    @property
    def task_index(self):
        """Index into ``tasks`` of the task on now (0-based)."""
        return min(self.total_steps // self.steps_per_task, len(self.tasks) - 1)

    @property
    def task(self):
        """The task on now (1-based benchmark task)."""
        return self.tasks[self.task_index]

    @property
    def done(self):
        """Every task has had its steps."""
        return self.total_steps >= self.steps_per_task * len(self.tasks)

    def _info(self):
        return {"task": self.task, "sequence_done": self.done}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._env.set_task(self.task)
        obs, _ = self._env.reset(seed=seed)
        return obs, self._info()

    def step(self, action):
        obs, reward, terminated, truncated, info = self._env.step(action)
        self.total_steps += 1
        # the last step of a task (the sequence's last one included) cuts the episode
        boundary = self.total_steps % self.steps_per_task == 0 and self.total_steps <= self.steps_per_task * len(self.tasks)
        info.update(self._info())
        return obs, reward, terminated, truncated or (boundary and not terminated), info

    def render(self):
        return self._env.render()

    def finished_tasks(self):
        """How many tasks of the sequence have had all their steps."""
        return min(self.total_steps // self.steps_per_task, len(self.tasks))

    def evaluate_all(self, policy):
        """Scores ``policy`` greedily on every task of the sequence and stores the column
        P[·][n] for n = the last finished task (returns that column; cells m > n stay as
        measured but are not part of the protocol's triangle)."""
        n = self.finished_tasks() - 1
        if n < 0:
            raise ValueError("no task of the sequence has finished yet")
        col = [evaluate(policy, self.benchmark, t, self.eval_episodes, self.eval_seed, **self.params) for t in self.tasks]
        for m, v in enumerate(col):
            if m <= n:
                self.P[m][n] = v
        return col

    def measures(self):
        """P and F of the matrix recorded so far (see :func:`measures`)."""
        return measures(self.P)


def make_sequence(benchmark, tasks=(1, 2, 3, 4), steps_per_task=5000, seed=None, **kwargs):
    """``SequenceEnv(benchmark, tasks, steps_per_task, seed, **kwargs)``."""
    return SequenceEnv(benchmark, tasks, steps_per_task, seed=seed, **kwargs)
