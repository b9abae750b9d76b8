"""The continual task sequence and the protocol's measures from Python."""

import numpy as np
import pytest

import arlpipe


def test_the_sequence_switches_task_at_the_boundaries_and_cuts_the_episode_there():
    seq = arlpipe.make_sequence("rp", tasks=[2, 4], steps_per_task=25, seed=3)
    obs, info = seq.reset(seed=3)
    assert info["task"] == 2
    seen, cuts = [], []
    for step in range(1, 51):
        obs, r, term, trunc, info = seq.step(3)
        seen.append(info["task"])
        if trunc:
            cuts.append(step)
        if term or trunc:
            obs, info = seq.reset()
    assert seen[:24] == [2] * 24 and seen[25:49] == [4] * 24
    assert 25 in cuts and 50 in cuts and info["sequence_done"]
    # the env after the boundary is task 4's: the same as a fresh task-4 env's first episode
    # is not required (the stream continues), but its observation shows task 4's runner
    assert seq.task == 4 and seq._env.task == 4


def test_evaluate_scores_a_policy_by_the_protocols_evaluation():
    # RP's evaluation episodes are capped at 80 steps; "stop" (0) never catches and the
    # runner leaves sight or the clock runs out: the returns are deterministic per seed
    a = arlpipe.evaluate(lambda obs: 0, "rp", 1, episodes=3, seed=9)
    b = arlpipe.evaluate(lambda obs: 0, "rp", 1, episodes=3, seed=9)
    c = arlpipe.evaluate(lambda obs: 3, "rp", 1, episodes=3, seed=9)
    assert a == b and a != c
    shapes = []
    arlpipe.evaluate(lambda obs: shapes.append(obs.shape) or 0, "lf", 2, episodes=1, max_episode_steps=50)
    assert set(shapes) == {(12, 100, 3)} and len(shapes) <= 30  # LF's evaluation cap: 30 steps


def test_a_policys_exception_is_raised_from_evaluate():
    def broken(obs):
        raise KeyError("policy failed")

    with pytest.raises(KeyError, match="policy failed"):
        arlpipe.evaluate(broken, "po", 1, episodes=2)
    with pytest.raises(ValueError, match="episodes"):
        arlpipe.evaluate(lambda o: 0, "po", 1, episodes=0)


def test_measures_are_the_libraries_P_and_F():
    P = [[1.0, 0.5, 0.25], [None, 2.0, 1.0], [None, None, 3.0]]
    m = arlpipe.measures(P)
    assert m["P"] == pytest.approx((0.25 + 1.0 + 3.0) / 3)
    assert m["F"] == pytest.approx(((1.0 - 0.25) + (2.0 - 1.0)) / 2)
    assert arlpipe.measures([[1.0, None], [None, 2.0]]) == {"P": None, "F": None}


def test_evaluate_all_fills_the_column_of_the_finished_tasks():
    seq = arlpipe.make_sequence("po", tasks=[1, 2], steps_per_task=5, eval_episodes=2)
    seq.reset(seed=0)
    with pytest.raises(ValueError, match="no task"):
        seq.evaluate_all(lambda o: 0)
    for _ in range(5):
        seq.step(0)
    col = seq.evaluate_all(lambda o: 3)
    assert seq.P[0][0] == col[0] and seq.P[1][0] is None
    for _ in range(5):
        seq.step(0)
    seq.evaluate_all(lambda o: 3)
    m = seq.measures()
    assert m["P"] == pytest.approx((seq.P[0][1] + seq.P[1][1]) / 2)
    assert m["F"] == pytest.approx(seq.P[0][0] - seq.P[0][1])
