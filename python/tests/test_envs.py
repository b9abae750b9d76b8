"""The twelve tasks as Gymnasium environments: spaces, checker, parameters, errors."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import arlpipe
from arlpipe import _arlpipe

TASKS = [(b, t) for b in ("lf", "po", "rp") for t in (1, 2, 3, 4)]


@pytest.mark.parametrize("benchmark,task", TASKS)
def test_every_task_passes_gymnasiums_env_checker(benchmark, task):
    # through gymnasium.make, so that the checker has a spec and tries the render modes too
    env = gymnasium.make(f"arlpipe/{benchmark.upper()}-v0", task=task, render_mode="rgb_array").unwrapped
    check_env(env, skip_render_check=False)
    obs, info = env.reset(seed=1)
    assert obs.dtype == np.float32 and obs.shape == env.observation_space.shape
    assert info["task"] == task
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (100, 100, 3) and frame.std() > 0


def test_registered_ids_make_the_papers_spaces():
    po = gymnasium.make("arlpipe/PO-v0", task=2)
    assert po.observation_space == gymnasium.spaces.Box(0.0, 1.0, (20, 20, 3), np.float32)
    assert po.action_space == gymnasium.spaces.Discrete(4)
    assert po.unwrapped.task == 2
    lf = gymnasium.make("arlpipe/LF-v0", task=3)
    assert lf.observation_space.shape == (12, 100, 3) and lf.action_space.n == 5
    rp = gymnasium.make("arlpipe/RP-v0")
    assert rp.observation_space.shape == (20, 20, 3) and rp.unwrapped.task == 1
    po.reset(seed=0)
    obs, reward, terminated, truncated, info = po.step(3)
    assert info["task"] == 2 and info["reward"] == reward


def test_same_seed_same_episode_and_unseeded_resets_continue_the_stream():
    a, b = arlpipe.make("rp", 2), arlpipe.make("rp", 2)
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    assert oa.tobytes() == ob.tobytes()
    for _ in range(10):
        sa, sb = a.step(3), b.step(3)
        assert sa[0].tobytes() == sb[0].tobytes() and sa[1:4] == sb[1:4]
    assert a.reset()[0].tobytes() == b.reset()[0].tobytes()
    # Another seed, another episode: RP's start is fixed, its runner's moves are drawn.
    c, d = arlpipe.make("rp", 2), arlpipe.make("rp", 2)
    c.reset(seed=6)
    d.reset(seed=5)
    assert any(c.step(3)[0].tobytes() != d.step(3)[0].tobytes() for _ in range(10))


def test_benchmark_parameters_are_keywords_checked_like_a_pipeline_file():
    env = arlpipe.make("po", 1, obs_size=12, supersample=3)
    assert env.observation_space.shape == (12, 12, 3)
    with pytest.raises(ValueError, match="supersample"):
        arlpipe.make("po", 1, supersample=0)
    with pytest.raises(ValueError, match="no_such_param"):
        arlpipe.make("po", 1, no_such_param=1)
    with pytest.raises(ValueError, match="cube_size.*does not belong to benchmark lf"):
        arlpipe.make("lf", 1, cube_size=0.1)
    with pytest.raises(ValueError, match="speed_scale"):
        gymnasium.make("arlpipe/RP-v0", speed_scale=-1.0)
    with pytest.raises(ValueError, match="task 5 out of range: po has tasks 1..=4"):
        arlpipe.make("po", 5)
    with pytest.raises(ValueError, match="unknown benchmark `xx`"):
        arlpipe.make("xx", 1)


def test_library_errors_and_panics_reach_python_as_exceptions():
    env = arlpipe.make("po", 1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action 7 out of range: po has actions 0..4"):
        env.step(7)
    with pytest.raises(BaseException) as e:
        _arlpipe._panic("boom from Rust")
    assert type(e.value).__name__ == "PanicException" and "boom from Rust" in str(e.value)
    # the interpreter and the env survive both
    assert env.step(0)[0].shape == (20, 20, 3)


def test_version_is_the_crates():
    import tomllib
    from pathlib import Path

    cargo = tomllib.loads((Path(__file__).resolve().parents[2] / "Cargo.toml").read_text())
    import importlib.metadata

    assert arlpipe.__version__ == cargo["workspace"]["package"]["version"]
    assert importlib.metadata.version("arlpipe") == arlpipe.__version__
