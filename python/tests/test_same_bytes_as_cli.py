"""With the same parameters, task and seed, the Python env gives `arlpipe sim`'s bytes:
observations, rewards and terminations over whole episodes of every task."""

import csv
import subprocess

import numpy as np
import pytest

import arlpipe

# LF's episodes end by its own truncation here (max_episode_steps), PO's and RP's by their
# terminal rules (PO's 30th step, RP's 80th at the latest): whole episodes in either case
PARAMS = {"lf": {"max_episode_steps": 40}, "po": {}, "rp": {}}


@pytest.mark.parametrize("benchmark,task", [(b, t) for b in ("lf", "po", "rp") for t in (1, 2, 3, 4)])
def test_python_steps_equal_arlpipe_sim_byte_for_byte(benchmark, task, arlpipe_bin, tmp_path):
    seed, episodes = 11, 2
    params = PARAMS[benchmark]
    cmd = [arlpipe_bin, "sim", "--benchmark", benchmark, "--task", str(task), "--seed", str(seed),
           "--episodes", str(episodes), "--max-steps", "1000", "--raw-obs", "--out", str(tmp_path)]
    for k, v in params.items():
        cmd += ["--param", f"{k}={v}"]
    subprocess.run(cmd, check=True, capture_output=True)
    with open(tmp_path / "rewards.csv") as f:
        rows = list(csv.DictReader(f))
    env = arlpipe.make(benchmark, task, **params)
    size = int(np.prod(env.observation_space.shape))
    for e in range(1, episodes + 1):
        steps = [r for r in rows if int(r["episode"]) == e]
        raw = np.fromfile(tmp_path / f"ep{e}" / "obs.f32", dtype="<f4").reshape(-1, size)
        assert len(raw) == len(steps) + 1
        obs, _ = env.reset(seed=seed) if e == 1 else env.reset()
        assert obs.tobytes() == raw[0].tobytes()
        for t, r in enumerate(steps, start=1):
            obs, reward, terminated, truncated, _ = env.step(int(r["action"]))
            assert obs.tobytes() == raw[t].tobytes(), f"episode {e} step {t}: observation differs"
            assert np.float32(reward).tobytes() == np.float32(r["reward"]).tobytes(), f"episode {e} step {t}: reward"
            assert terminated == (r["terminal"] == "1"), f"episode {e} step {t}: terminated"
            assert (terminated or truncated) == (t == len(steps)), f"episode {e} step {t}: the episode's end"
