"""A Gymnasium task sequence as a benchmark (`kind: gymnasium`): two FrozenLake maps, learned
by arlpipe's DDQN and by a Python method through the same protocol, cached, reported, and
refused at plan time (with the place in the file) where a space does not fit."""

from pathlib import Path

import pytest

from helpers import arlpipe, manifests

ROOT = Path(__file__).resolve().parents[2]

TASKS = """      - {id: FrozenLake-v1, kwargs: {is_slippery: false}}
      - {id: FrozenLake-v1, kwargs: {is_slippery: false, desc: [SFFF, FHFH, FFFF, HFFG]}}
      - {id: FrozenLake-v1, kwargs: {is_slippery: false, desc: [SFFF, FFFF, FFHF, HFFG]}}
      - {id: FrozenLake-v1, kwargs: {is_slippery: false, desc: [SHFF, FFFF, FHFF, FFFG]}}
"""

PIPELINE = """name: frozen
benchmarks: [frozen]
seeds: [1]
defaults: {{tasks: 2, task_steps: 400, eval_episodes: 2}}
bench:
  frozen:
    kind: gymnasium
    tasks:
{tasks}methods:
  ddqn-er:
    kind: ddqn
    params: {{replay: er, M: 400, hidden: [32]}}
  linear-q:
    kind: python
    entry: agents/linear_q.py:Agent
    params: {{lr: 0.5}}
reports:
  - {{kind: summary_table, metrics: [P, F]}}
"""


def write(folder: Path, tasks=TASKS) -> Path:
    (folder / "agents").mkdir(parents=True, exist_ok=True)
    (folder / "agents" / "linear_q.py").write_text((ROOT / "examples" / "python-method" / "agents" / "linear_q.py").read_text())
    path = folder / "pipeline.yaml"
    path.write_text(PIPELINE.format(tasks=tasks))
    return path


def test_native_and_python_learners_run_a_gymnasium_sequence_and_a_rerun_computes_nothing(arlpipe_bin, tmp_path):
    pipeline = write(tmp_path)
    cache = tmp_path / "cache"
    r = arlpipe(arlpipe_bin, cache, "run", str(pipeline))
    assert r.returncode == 0, r.stdout + r.stderr
    runs = manifests(cache)
    for method in ("ddqn-er", "linear-q"):
        for stage in ("init", "train1", "train2", "train2/eval1", "train2/eval2"):
            assert any(k.startswith(f"frozen/seed1/{method}") and k.endswith(stage) for k in runs), (method, stage, sorted(runs))
    train = next(m for k, m in runs.items() if "ddqn-er" in k and k.endswith("train1"))
    bench = train["record"]["params"]["bench"]
    assert bench["kind"] == "gymnasium" and bench["obs_size"] == 16 and bench["n_actions"] == 4, bench
    assert bench["eval_max_steps"] == 100, "FrozenLake's own TimeLimit caps the evaluation"
    assert "gymnasium" in bench["python"]["distributions"], bench["python"]
    table = (tmp_path / "reports" / "frozen" / "summary.csv").read_text()
    assert "ddqn-er" in table and "linear-q" in table, table
    again = arlpipe(arlpipe_bin, cache, "run", str(pipeline))
    assert again.returncode == 0 and "0 to run" in again.stdout + again.stderr, again.stdout + again.stderr


def test_the_same_gymnasium_stage_gives_the_same_bytes_twice(arlpipe_bin, tmp_path):
    pipeline = write(tmp_path)
    a, b = tmp_path / "a", tmp_path / "b"
    for cache in (a, b):
        r = arlpipe(arlpipe_bin, cache, "run", str(pipeline), "--only", "frozen/seed1/ddqn-er*")
        assert r.returncode == 0, r.stderr
    x, y = manifests(a), manifests(b)
    assert x.keys() == y.keys() and len(x) == 6, sorted(x)
    for k in x:
        assert x[k]["outputs"] == y[k]["outputs"], f"{k}: seeded resets give the same episodes"


@pytest.mark.parametrize("task,message", [
    ("      - {id: CartPole-v1}\n", "cannot be stored exactly"),
    ("      - {id: MountainCarContinuous-v0}\n", "is not Discrete"),
    ("      - {id: NoSuchEnv-v0}\n", "gymnasium.make raised"),
    ("      - {id: FrozenLake-v1}\n      - {id: FrozenLake-v1, kwargs: {map_name: 8x8}}\n", "every task of a sequence must share them"),
])
def test_a_task_that_does_not_fit_is_an_error_at_its_benchmark(arlpipe_bin, tmp_path, task, message):
    pipeline = write(tmp_path, tasks=task)
    r = arlpipe(arlpipe_bin, tmp_path / "cache", "plan", str(pipeline))
    assert r.returncode != 0
    assert f"{pipeline}:7:5: benchmark `frozen`" in r.stderr and message in r.stderr, r.stderr
