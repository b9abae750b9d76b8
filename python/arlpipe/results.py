"""A pipeline's results as polars data frames, and running a pipeline from Python."""

import json
import os
import sys
from dataclasses import dataclass, field

from . import _arlpipe


@dataclass
class Results:
    """What ``load`` found: ``stages`` (one row per stage: run_id, kind, key, params as
    JSON, inputs, cached, dir), ``cells`` (one row per cached cell P[m][n]: benchmark,
    method, params, seed, trained_task n, eval_task m, mean_return, episodes, run_id),
    ``train_logs`` (every step of every cached train stage: task, step, epsilon, action,
    reward, loss, td_abs, sigma, with the stage's run_id, benchmark, method and seed) and ``checkpoint(run_id)`` (the agent's tensors as numpy arrays)."""

    name: str
    stages: object
    cells: object
    train_logs: object
    _dirs: dict = field(repr=False, default_factory=dict)

    def matrix(self, benchmark, method, seed, **grid):
        """P[m][n] of one run as a list of lists (None where not cached), 0-based."""
        import polars as pl

        rows = self.cells.filter((pl.col("benchmark") == benchmark) & (pl.col("method") == method) & (pl.col("seed") == seed))
        if grid:
            want = json.dumps(grid, sort_keys=True)
            rows = rows.filter(pl.col("params") == want)
        n = int(rows["trained_task"].max() or 0)
        P = [[None] * n for _ in range(n)]
        for r in rows.iter_rows(named=True):
            P[r["eval_task"] - 1][r["trained_task"] - 1] = r["mean_return"]
        return P

    def checkpoint(self, run_id):
        """The tensors of a cached init or train stage's agent (``agent/*.safetensors``, the
        compressed ``*.safetensors.zst`` too) as ``{file stem: {name: numpy array}}``."""
        from safetensors.numpy import load, load_file

        d = self._dirs.get(run_id)
        if d is None:
            raise KeyError(f"no cached stage `{run_id}`")
        agent = os.path.join(d, "agent")
        if not os.path.isdir(agent):
            raise KeyError(f"stage `{run_id}` has no agent checkpoint")
        out = {}
        for f in sorted(os.listdir(agent)):
            path = os.path.join(agent, f)
            if f.endswith(".safetensors"):
                out[f[: -len(".safetensors")]] = load_file(path)
            elif f.endswith(".safetensors.zst"):
                out[f[: -len(".safetensors.zst")]] = load(_arlpipe.read_zst(path))
        return out


def load(cache, pipeline_file):
    """The stages, P[m][n] cells, training logs and checkpoints of ``pipeline_file``'s
    stages found in ``cache`` (what ``arlpipe run --cache CACHE FILE`` computed), as polars
    data frames; a stage that is not cached is listed with ``cached`` False."""
    import polars as pl

    data = json.loads(_arlpipe.load_json(os.fspath(cache), os.fspath(pipeline_file)))
    stages = pl.DataFrame(
        [{**s, "params": json.dumps(s["params"], sort_keys=True)} for s in data["stages"]],
        schema={"run_id": pl.String, "kind": pl.String, "key": pl.String, "params": pl.String,
                "inputs": pl.List(pl.String), "cached": pl.Boolean, "dir": pl.String},
    )
    cells = pl.DataFrame(
        [{**c, "params": json.dumps(c["params"], sort_keys=True)} for c in data["cells"]],
        schema={"benchmark": pl.String, "method": pl.String, "params": pl.String, "seed": pl.UInt64,
                "trained_task": pl.Int64, "eval_task": pl.Int64, "mean_return": pl.Float64,
                "episodes": pl.Int64, "run_id": pl.String},
    )
    dirs = {s["run_id"]: s["dir"] for s in data["stages"] if s["dir"]}
    logs = []
    for chain in data["chains"]:
        for run_id in chain["trains"]:
            d = dirs.get(run_id)
            path = d and os.path.join(d, "train_log.parquet")
            if path and os.path.isfile(path):
                logs.append(pl.read_parquet(path).with_columns(
                    pl.lit(run_id).alias("run_id"), pl.lit(chain["benchmark"]).alias("benchmark"),
                    pl.lit(chain["method"]).alias("method"), pl.lit(chain["seed"], pl.UInt64).alias("seed"),
                ))
    train_logs = pl.concat(logs, how="diagonal_relaxed") if logs else pl.DataFrame()
    return Results(data["name"], stages, cells, train_logs, dirs)


def run(pipeline_file, *overrides, jobs=None, cache="cache", reports="reports", force=(), only=(), keep_going=False):
    """Runs ``pipeline_file`` like ``arlpipe run`` (the same library function): stages on
    ``jobs`` local cores (default: all), outputs in ``cache``, reports in ``reports``;
    ``overrides`` are the command line's ``path.to.key=value`` (``"seeds=[1,2]"``).
    Returns ``{"computed", "cached", "seconds"}``; a failed stage raises ``RuntimeError``,
    a bad file or override ``ValueError``.

    A pipeline's Python methods and Gymnasium benchmarks run in worker processes of this
    interpreter (``sys.executable``) unless the pipeline's ``python:`` or ARLPIPE_PYTHON
    names another."""
    os.environ.setdefault("ARLPIPE_PYTHON", sys.executable)
    computed, cached, seconds = _arlpipe.run(
        os.fspath(pipeline_file), [str(o) for o in overrides], os.fspath(cache), os.fspath(reports), int(jobs or os.cpu_count() or 1),
        list(force), list(only), bool(keep_going),
    )
    return {"computed": computed, "cached": cached, "seconds": seconds}
