"""A Python method (``kind: python``) in a pipeline, run by the release binary with this
interpreter (the test venv, which has the arlpipe package): cached like a native method,
re-run where its source changes, failing with its traceback, refused at plan time with the
place in the file where its entry or interpreter is wrong."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import arlpipe, manifests

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "python-method"

PIPELINE = """name: py-method
benchmarks: [po]
seeds: [1]
defaults: {{tasks: 2, task_steps: 150, eval_episodes: 2}}
methods:
  linear-q:
    kind: python
    entry: {entry}
    params: {{gamma: 0.8}}
    grid: {{lr: [0.1, 0.5]}}
  ddqn-er:
    kind: ddqn
    params: {{replay: er, M: 500, hidden: [16]}}
reports:
  - {{kind: summary_table, metrics: [P, F]}}
"""


def write_pipeline(folder: Path, entry="agents/linear_q.py:Agent", agent_source=None) -> Path:
    (folder / "agents").mkdir(parents=True, exist_ok=True)
    source = agent_source if agent_source is not None else (EXAMPLE / "agents" / "linear_q.py").read_text()
    (folder / "agents" / "linear_q.py").write_text(source)
    path = folder / "pipeline.yaml"
    path.write_text(PIPELINE.format(entry=entry))
    return path


@pytest.fixture(scope="module")
def first_run(arlpipe_bin, tmp_path_factory):
    folder = tmp_path_factory.mktemp("pymethod")
    pipeline = write_pipeline(folder)
    cache = folder / "cache"
    r = arlpipe(arlpipe_bin, cache, "run", str(pipeline))
    assert r.returncode == 0, r.stdout + r.stderr
    return folder, pipeline, cache, r


def test_a_python_method_runs_beside_a_native_one_and_reports_its_p_and_f(first_run):
    folder, _, cache, _ = first_run
    runs = manifests(cache)
    for lr in ("0.1", "0.5"):
        for stage in ("init", "train1", "train2", "train1/eval1", "train2/eval1", "train2/eval2"):
            assert any(k.startswith(f"po/seed1/linear-q[lr={lr}]") and k.endswith(stage) for k in runs), (lr, stage, sorted(runs))
    assert any(k.startswith("po/seed1/ddqn-er") for k in runs)
    table = next((folder / "reports" / "py-method").glob("summary*.csv")).read_text()
    assert "linear-q" in table and "ddqn-er" in table, table
    # the agent's checkpoint is its own folder, digested with the stage's other outputs
    train = next(m for k, m in runs.items() if k.startswith("po/seed1/linear-q[lr=0.5]") and k.endswith("train2"))
    files = {o["path"] for o in train["outputs"]}
    assert {"agent/agent.json", "agent/python/w.npy", "agent/python/rng.json", "train_log.parquet"} <= files, files


def test_the_second_run_computes_nothing(arlpipe_bin, first_run):
    _, pipeline, cache, _ = first_run
    r = arlpipe(arlpipe_bin, cache, "run", str(pipeline))
    assert r.returncode == 0, r.stderr
    assert re.search(r"\b0 to run\b", r.stdout + r.stderr), r.stdout + r.stderr


def test_the_same_key_gives_the_same_bytes_in_a_fresh_cache(arlpipe_bin, first_run, tmp_path):
    folder, pipeline, cache, _ = first_run
    other = tmp_path / "cache"
    r = arlpipe(arlpipe_bin, other, "run", str(pipeline), "--only", "po/seed1/linear-q*")
    assert r.returncode == 0, r.stderr
    a, b = manifests(cache), manifests(other)
    py = [k for k in b if "linear-q" in k]
    assert len(py) == 12, py
    for k in py:
        assert a[k]["key"] == b[k]["key"], k
        assert a[k]["outputs"] == b[k]["outputs"], f"{k}: a deterministic agent's stage gives the same bytes twice"


def test_editing_the_agent_reruns_only_its_stages(arlpipe_bin, first_run, tmp_path):
    folder, _, cache, _ = first_run
    copy = tmp_path / "edited"
    shutil.copytree(folder, copy, ignore=shutil.ignore_patterns("cache", "reports"))
    pipeline = copy / "pipeline.yaml"
    agent = copy / "agents" / "linear_q.py"
    agent.write_text(agent.read_text().replace("self.lr * td", "self.lr * 0.5 * td"))
    r = arlpipe(arlpipe_bin, cache, "plan", str(pipeline))
    assert r.returncode == 0, r.stderr
    lines = [l for l in r.stdout.splitlines() if "po/seed1/" in l]
    rerun = [l for l in lines if re.search(r"\b(run|to run)\b", l) and "cached" not in l]
    assert rerun and all("linear-q" in l for l in rerun), "\n".join(rerun)
    assert any("ddqn-er" in l and "cached" in l for l in lines), r.stdout
    why = arlpipe(arlpipe_bin, cache, "why", str(pipeline), "po/seed1/linear-q[lr=0.5]*/init")
    assert why.returncode == 0, why.stderr
    assert "linear_q.py" in why.stdout, why.stdout


RAISES = '''
import numpy as np

class Agent:
    def __init__(self, obs_size, n_actions, params, seed):
        self.n = 0
    def act(self, obs, epsilon):
        self.n += 1
        if self.n == 7:
            raise ZeroDivisionError("the seventh action")
        return 0
    def observe(self, *transition):
        return None
    def save(self, folder):
        pass
    def load(self, folder):
        pass
'''


def test_an_exception_in_act_fails_the_stage_with_its_traceback_and_caches_nothing(arlpipe_bin, tmp_path):
    pipeline = write_pipeline(tmp_path, agent_source=RAISES)
    cache = tmp_path / "cache"
    r = arlpipe(arlpipe_bin, cache, "run", str(pipeline), "--only", "po/seed1/linear-q*")
    assert r.returncode != 0
    out = r.stdout + r.stderr
    assert "ZeroDivisionError: the seventh action" in out and "line 10, in act" in out, out
    published = manifests(cache)
    assert not any("train" in k and "linear-q" in k for k in published), sorted(published)
    assert not list((cache / "tmp").glob("*")), "nothing half-written is left"


@pytest.mark.parametrize("entry,message", [
    ("agents/missing.py:Agent", "no file `agents/missing.py` beside the pipeline"),
    ("agents/linear_q.py:Missing", "`agents/linear_q.py` defines no `Missing`"),
    ("agents/linear_q.py:np", "is a module, not a class or function"),
    ("agents/linear_q.py", "is not `FILE.py:Name`"),
])
def test_a_wrong_entry_is_an_error_at_its_place_in_the_file(arlpipe_bin, tmp_path, entry, message):
    pipeline = write_pipeline(tmp_path, entry=entry)
    r = arlpipe(arlpipe_bin, tmp_path / "cache", "plan", str(pipeline))
    assert r.returncode != 0
    assert f"{pipeline}:8:12" in r.stderr and message in r.stderr, r.stderr


def test_a_python_method_without_an_interpreter_with_arlpipe_says_how_to_point_at_one(arlpipe_bin, tmp_path):
    pipeline = write_pipeline(tmp_path)
    r = arlpipe(arlpipe_bin, tmp_path / "cache", "plan", str(pipeline), python="/nonexistent/python3")
    assert r.returncode != 0
    assert "no Python interpreter with the arlpipe package" in r.stderr and "ARLPIPE_PYTHON" in r.stderr, r.stderr
    # an interpreter without the package (the system's, with -I: no user site, no venv)
    bare = tmp_path / "bare-python"
    bare.write_text(f"#!/bin/sh\nexec {shutil.which('python3') or '/usr/bin/python3'} -I -S \"$@\"\n")
    bare.chmod(0o755)
    r = arlpipe(arlpipe_bin, tmp_path / "cache", "plan", str(pipeline), python=str(bare))
    assert r.returncode != 0
    assert "has no module `arlpipe`" in r.stderr and "pip install ./python" in r.stderr, r.stderr


def slurm_up() -> bool:
    try:
        ok = subprocess.run(["sinfo", "-h"], capture_output=True, timeout=20).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        ok = False
    if not ok and os.environ.get("ARLPIPE_REQUIRE_SLURM"):
        pytest.fail("ARLPIPE_REQUIRE_SLURM is set but no Slurm controller answers `sinfo`")
    return ok


def test_a_python_stage_on_slurm_gives_the_bytes_of_a_local_one(arlpipe_bin, first_run, tmp_path):
    if not slurm_up():
        pytest.skip("no Slurm cluster (scripts/slurm-test-cluster.sh starts one; .ci/run does)")
    folder, pipeline, cache, _ = first_run
    cluster = tmp_path / "cluster-cache"
    r = arlpipe(arlpipe_bin, cluster, "run", str(pipeline), "--only", "po/seed1/linear-q[lr=0.1]*",
                "--executor", "slurm", "--poll-max", "2")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "slurm: submitted" in r.stderr, r.stderr
    a, b = manifests(cache), manifests(cluster)
    py = [k for k in b if "linear-q[lr=0.1]" in k]
    assert len(py) == 6, sorted(b)
    for k in py:
        assert a[k]["outputs"] == b[k]["outputs"], f"{k}: the cluster's bytes are the local run's"


def test_an_agent_that_does_not_claim_determinism_is_marked_in_manifests_and_reports(arlpipe_bin, tmp_path):
    source = (EXAMPLE / "agents" / "linear_q.py").read_text().replace("    deterministic = True\n", "")
    assert "deterministic" not in source.split("class Agent")[1].split("def __init__")[0]
    pipeline = write_pipeline(tmp_path, agent_source=source)
    cache = tmp_path / "cache"
    r = arlpipe(arlpipe_bin, cache, "run", str(pipeline), "--only", "po/seed1/linear-q[lr=0.1]*")
    assert r.returncode == 0, r.stderr
    runs = manifests(cache)
    py = {k: m for k, m in runs.items() if "linear-q" in k}
    assert len(py) == 6 and all(m.get("nondeterministic") is True for m in py.values()), {k: m.get("nondeterministic") for k, m in py.items()}
    assert all(m["record"]["params"].get("method", {}).get("python", {}).get("deterministic") is False
               for m in py.values() if "method" in m["record"]["params"])
    summary = (tmp_path / "reports" / "py-method" / "summary.md").read_text()
    assert "linear-q (non-deterministic)" in summary, summary


def test_accept_carries_a_pure_refactor_of_a_deterministic_agent_after_rerunning_a_sample(arlpipe_bin, first_run, tmp_path):
    folder, _, cache, _ = first_run
    copy = tmp_path / "refactored"
    shutil.copytree(folder, copy, ignore=shutil.ignore_patterns("cache", "reports"))
    shutil.copytree(cache, tmp_path / "cache")
    cache = tmp_path / "cache"
    agent = copy / "agents" / "linear_q.py"
    agent.write_text(agent.read_text().replace("    def q(self, obs):\n", "    def q(self, obs):\n        # Q of every action (a refactor: a comment)\n"))
    pipeline = copy / "pipeline.yaml"
    r = arlpipe(arlpipe_bin, cache, "accept", str(pipeline))
    assert r.returncode == 0, r.stdout + r.stderr
    assert re.search(r"accepted 12 stages", r.stdout), r.stdout
    r = arlpipe(arlpipe_bin, cache, "run", str(pipeline))
    assert r.returncode == 0 and re.search(r"\b0 to run\b", r.stdout + r.stderr), r.stdout + r.stderr


def test_arlpipe_run_from_python_runs_a_python_method_with_this_interpreter(first_run, tmp_path, monkeypatch):
    import arlpipe

    _, pipeline, _, _ = first_run
    monkeypatch.delenv("ARLPIPE_PYTHON", raising=False)
    monkeypatch.delenv("VIRTUAL_ENV", raising=False)
    out = arlpipe.run(pipeline, cache=tmp_path / "cache", reports=tmp_path / "reports", only=["po/seed1/linear-q[lr=0.1]*"], jobs=1)
    assert out["computed"] == 6, out
