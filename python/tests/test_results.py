"""arlpipe.run and arlpipe.load: a tiny pipeline run from Python, read back as data frames."""

import numpy as np
import polars as pl
import pytest

import arlpipe

TINY = """\
name: tiny-py
benchmarks: [po]
seeds: [3]
defaults: {tasks: 2, task_steps: 60, eval_episodes: 2}
methods:
  ddqn-er:
    kind: ddqn
    params: {replay: er, M: 100}
reports:
  - {kind: summary_table, metrics: [P, F]}
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    d = tmp_path_factory.mktemp("tiny")
    (d / "tiny.yaml").write_text(TINY)
    before = arlpipe.load(d / "cache", d / "tiny.yaml")
    summary = arlpipe.run(d / "tiny.yaml", jobs=2, cache=d / "cache", reports=d / "reports")
    again = arlpipe.run(d / "tiny.yaml", jobs=2, cache=d / "cache", reports=d / "reports")
    return d, before, summary, again


def test_run_computes_the_stages_once_and_writes_reports(tiny):
    d, before, summary, again = tiny
    assert not before.stages["cached"].any() and before.cells.height == 0
    assert summary["computed"] == before.stages.height and again["computed"] == 0
    assert again["cached"] == before.stages.height
    assert (d / "reports" / "tiny-py").is_dir()


def test_load_gives_stages_cells_logs_and_checkpoints(tiny):
    d, _, _, _ = tiny
    r = arlpipe.load(d / "cache", d / "tiny.yaml")
    assert r.stages["cached"].all() and set(r.stages["kind"]) == {"init", "train", "eval"}
    assert r.cells.height == 3  # P[1][1], P[1][2], P[2][2]
    P = r.matrix("po", "ddqn-er", 3)
    assert P[1][0] is None and all(isinstance(P[m][n], float) for m, n in [(0, 0), (0, 1), (1, 1)])
    assert r.train_logs.height == 2 * 60 and sorted(set(r.train_logs["task"])) == [1, 2] and {"task", "step", "reward", "run_id", "method"} <= set(r.train_logs.columns)
    train1 = r.stages.filter(pl.col("kind") == "train")["run_id"][0]
    ck = r.checkpoint(train1)
    arrays = [a for f in ck.values() for a in f.values()]
    assert arrays and all(isinstance(a, np.ndarray) for a in arrays)
    with pytest.raises(KeyError):
        r.checkpoint("nope")


def test_a_bad_pipeline_file_raises_with_the_libraries_message(tmp_path):
    (tmp_path / "bad.yaml").write_text("name: bad\nbenchmarks: [po]\nseeds: [1]\nmethods: {x: {kind: nope}}\n")
    with pytest.raises(ValueError, match="bad.yaml"):
        arlpipe.load(tmp_path / "cache", tmp_path / "bad.yaml")


def test_run_takes_the_command_lines_overrides(tiny):
    d, _, _, _ = tiny
    # the same pipeline with one more evaluation episode: new eval stages, the rest cached
    more = arlpipe.run(d / "tiny.yaml", "defaults.eval_episodes=3", jobs=2, cache=d / "cache", reports=d / "reports2")
    assert more["computed"] == 3 and more["cached"] > 0
    with pytest.raises(ValueError, match="override 1 'defaults.nope=1'"):
        arlpipe.run(d / "tiny.yaml", "defaults.nope=1", jobs=2, cache=d / "cache", reports=d / "reports2")
