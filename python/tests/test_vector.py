"""make_vec: Gymnasium's VectorEnv with next-step autoreset, stepped in Rust."""

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import arlpipe


def run_single(seed, actions):
    """Env seeded `seed` under next-step autoreset by hand: what env i of a vector env does."""
    env = arlpipe.make("po", 3)
    obs, _ = env.reset(seed=seed)
    out, done = [obs], False
    for a in actions:
        if done:
            obs, _ = env.reset()
            r, term, trunc = 0.0, False, False
        else:
            obs, r, term, trunc, _ = env.step(a)
        done = term or trunc
        out.append((obs, np.float32(r), term, trunc))
    return out


@pytest.mark.parametrize("threads", [1, 2])
def test_vector_env_equals_single_envs_seeded_seed_plus_i_with_next_step_autoreset(threads):
    n, steps = 3, 70  # PO's episodes last at most 30 steps: every env resets at least twice
    venv = arlpipe.make_vec("po", 3, n, threads=threads)
    assert isinstance(venv, gymnasium.vector.VectorEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.observation_space.shape == (n, 20, 20, 3) and venv.single_action_space.n == 4
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 4, size=(steps, n))
    obs, info = venv.reset(seed=40)
    singles = [run_single(40 + i, actions[:, i]) for i in range(n)]
    for i in range(n):
        assert obs[i].tobytes() == singles[i][0].tobytes()
    assert list(info["task"]) == [3] * n
    resets = 0
    for t in range(steps):
        obs, rew, term, trunc, _ = venv.step(actions[t])
        for i in range(n):
            o, r, te, tr = singles[i][t + 1]
            assert obs[i].tobytes() == o.tobytes() and rew[i] == r and term[i] == te and trunc[i] == tr
        resets += int(term.sum())
    assert resets >= 2 * n


def test_gymnasium_make_vec_uses_the_rust_vector_env():
    venv = gymnasium.make_vec("arlpipe/RP-v0", num_envs=2, vectorization_mode="vector_entry_point", task=4)
    assert isinstance(venv, arlpipe.ArlVectorEnv) and venv.num_envs == 2 and venv.task == 4


def test_vector_env_errors_name_the_problem():
    venv = arlpipe.make_vec("lf", 1, 2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="action 9 out of range: lf has actions 0..5"):
        venv.step(np.array([0, 9]))
    with pytest.raises(ValueError, match="num_envs"):
        arlpipe.make_vec("lf", 1, 0)
    with pytest.raises(ValueError, match="supersample"):
        arlpipe.make_vec("po", 1, 2, supersample=99)
