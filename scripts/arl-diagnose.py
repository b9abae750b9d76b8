#!/usr/bin/env python3
"""Where an ARL run's learning fails: per trained task, read from a cache.

    python3 scripts/arl-diagnose.py CACHE PIPELINE RUN [C]

PIPELINE is the pipeline file whose stages the cache holds (its keys pick the current version
of each stage where the cache also holds older ones), RUN a run id prefix without the stage,
e.g. `lf/seed1/arl` (`arlpipe plan` lists them); C is the wake length (default 2500). Needs the
Python package with its `results` extra (polars) for the training logs.
For each train stage n it prints:
- P[m][n] for m <= n (the greedy evaluations after task n), P[n][n] first;
- the training episodes' mean return in the task's first wake (steps < C) and after it;
- the mean |TD| of the readout in the same two parts (what a sleep selects from);
- the sleeps so far, the sigma each sleep ended at, and the share of selective-replay queries
  that the novelty gate sent to a random component (ARL's `agent.json`, `replay`).
Nothing is computed again: it reads the stages' outputs only.
"""
import json
import os
import sys

import polars as pl

import arlpipe


def stages(cache, pipeline):
    """{run id without its key: stage folder} of the pipeline's cached stages."""
    res = arlpipe.load(cache, pipeline)
    return {r.split("@")[0]: d for r, d in res._dirs.items()}


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    cache, pipeline, run = sys.argv[1], sys.argv[2], sys.argv[3].rstrip("/")
    c = int(sys.argv[4]) if len(sys.argv) > 4 else 2500
    st = stages(cache, pipeline)
    n, prev = 1, (0, 0)
    while f"{run}/train{n}" in st:
        d = st[f"{run}/train{n}"]
        evals = []
        for m in range(1, n + 1):
            e = st.get(f"{run}/train{n}/eval{m}")
            evals.append(json.load(open(f"{e}/returns.json"))["mean_return"] if e else float("nan"))
        log = pl.read_parquet(f"{d}/train_log.parquet")
        eps = pl.read_parquet(f"{d}/episodes.parquet") if os.path.exists(f"{d}/episodes.parquet") else None
        first, rest = log.filter(pl.col("step") < c), log.filter(pl.col("step") >= c)
        ret = lambda lo, hi: (eps.filter((pl.col("end_step") >= lo) & (pl.col("end_step") < hi))["return"].mean()
                              if eps is not None and eps.height else None)
        agent = json.load(open(f"{d}/agent/agent.json"))
        rp = agent.get("replay", {})
        # The agent's counters run over the whole chain: this task's are the difference.
        q, g = rp.get("queries", 0) - prev[0], rp.get("gated", 0) - prev[1]
        prev = (rp.get("queries", 0), rp.get("gated", 0))
        fmt = lambda v: "-" if v is None else f"{v:.2f}"
        print(f"{run}/train{n}: P[{n}][{n}] {evals[-1]:.2f}; P[m][{n}] " + " ".join(f"{v:.2f}" for v in evals))
        print(f"    train return: first wake {fmt(ret(0, c))}, after {fmt(ret(c, 10**9))}; "
              f"|TD|: first wake {first['td_abs'].mean():.3f}, after {fmt(rest['td_abs'].mean() if rest.height else None)}")
        print(f"    sleeps {agent['sleeps']}, sigma at their ends {' '.join(f'{s:.3f}' for s in rp.get('sleep_sigma_end', []))}; "
              f"this task's gated queries {g} of {q} ({100 * g / max(q, 1):.1f} %)")
        n += 1
    if n == 1:
        sys.exit(f"no train stages of {run} in {cache}")


if __name__ == "__main__":
    main()
