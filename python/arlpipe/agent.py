"""The protocol a Python method's agent follows, so that an arlpipe pipeline can run it.

A pipeline names the agent with ``kind: python`` and ``entry: FILE.py:Name`` (a file beside
the pipeline) or ``entry: package.module:Name`` (an installed package)::

    methods:
      my-q:
        kind: python
        entry: agents/linear_q.py:Agent
        params: {lr: 0.01}
        grid: {lr: [0.01, 0.03]}

The engine steps the benchmark in Rust, as for its native learners, and calls the agent over a
pipe (``python -m arlpipe.worker``, one process per stage): the same random streams, logs,
checkpoints, P[m][n] cells and reports as DDQN or ARL.

The stages and their calls::

    init    Agent(obs_size, n_actions, params, seed);  agent.save(folder)
    train   Agent(...);  agent.load(folder);  [on_task_start(task)];
            act(obs, epsilon) / observe(...) for each of the task's T steps;  save(folder)
    eval    Agent(...);  agent.load(folder);  act(obs, 0.0) for each step of the episodes

``params`` are the method's parameters without the engine's own (``eps_first``,
``eps_later``, ``eps_end``: the ε schedule). ``seed`` is drawn from the stage's random stream (what the stage means: pipeline seed, task,
parameters), so it is the same on every run of that stage; eval stages pass 0 (they act
greedily). An agent that saves its own random state in ``save`` continues it exactly.

Set ``deterministic = True`` on the class only where the same seed gives the same actions
and the same saved bytes (numpy's seeded generators do; threads that race, a GPU's atomics
or unseeded randomness do not). arlpipe records the claim with every stage; a stage of an
agent that does not claim it is marked non-deterministic in the cache's manifest and in the
reports, rather than silently treated as exact.

What keys the agent's stages (``arlpipe plan`` / ``why`` show it): the entry, its
parameters, the digests of the source files of every module the entry's import loaded from
the entry's folder (or package), the interpreter's version and the versions of the
distributions those modules imported. A module imported only later (inside ``act``) is not
seen: import at the top of the file.
"""

from __future__ import annotations

from typing import Any, Mapping, Optional, Protocol

import numpy as np


class Agent(Protocol):
    """What ``kind: python`` calls. Only ``on_task_start`` and ``memory_bytes`` are optional."""

    #: True only where the same seed gives the same actions and bytes (default: not claimed).
    deterministic: bool

    def __init__(self, obs_size: int, n_actions: int, params: Mapping[str, Any], seed: int) -> None:
        """A fresh agent for observations of ``obs_size`` float32 values and actions
        ``0 .. n_actions - 1``; ``params`` are the method's parameters as the pipeline
        wrote them (after its grid), ``seed`` a 64-bit seed from the stage's stream."""

    def act(self, obs: np.ndarray, epsilon: float) -> int:
        """The action for ``obs`` (float32, shape ``(obs_size,)``, read-only): exploring
        with the protocol's ε (the baselines' schedule of paper 2.2, linear over each task
        from ``eps_first`` = 1.0 on the first task or ``eps_later`` = 0.5 on later ones to
        ``eps_end`` = 0.2, parameters of the method), greedy when ``epsilon`` is 0 (eval
        stages)."""

    def observe(self, obs: np.ndarray, action: int, reward: float, next_obs: np.ndarray, terminal: bool) -> Optional[Mapping[str, float]]:
        """Learns from one transition; ``terminal`` means no bootstrap from ``next_obs``
        (a step cap that is not terminal comes as False, see ``defaults.truncation``).
        May return ``{"loss": …, "td_abs": …}`` for the training log, or None. The arrays
        are views valid only during the call: copy what you keep."""

    def save(self, folder: str) -> None:
        """Writes everything needed to continue into ``folder`` (an existing, empty folder)."""

    def load(self, folder: str) -> None:
        """Restores what ``save`` wrote (called on a freshly constructed agent)."""

    def on_task_start(self, task: int) -> None:  # optional
        """Told at each task onset (1-based), as the native baselines are."""

    def memory_bytes(self) -> int:  # optional
        """Bytes the agent holds, for the reports' cost tables (0 when absent)."""
