#!/usr/bin/env python3
"""Which of ARL's GMM components win on a new task's inputs, and what training the new task
does to the components of the tasks before it: read from a cache, nothing computed again but
log-scores.

    python3 scripts/arl-components.py CACHE PIPELINE RUN [GATE]

PIPELINE is the pipeline file whose stages the cache holds (e.g. pipelines/paper-main.yaml),
RUN a run id prefix without the stage (`lf/seed1/arl`, as `arlpipe plan` lists them), GATE
the novelty gate (default 1e-6, ARL's `query_gate`). Needs the Python package with its
`results` extra (numpy, polars, safetensors).

The inputs of task m are the observations in train m's wake buffer as the stage saved it (the
last C real transitions of task m, stored as bytes, decoded as ARL decodes them: b / 255).
L_n is the acting learner's GMM (`S.*`) at the end of train n, after task n's sleeps: the
model that the next sleep copies to the frozen L, so the one that selective replay queries
for task n + 1's inputs (the checkpoint's `L.*` is the copy made at task n's last sleep). A component's log-score is ARL's,
log pi_j + sum_d log p_jd - 1/2 sum_d p_jd^2 (x_d - mu_jd)^2 (p the square roots of the
precisions), computed here in float64, so a tie between two components may fall the other way
than in the f32 code; the shares below do not depend on single rows.

For every task n >= 2 it prints, under L_{n-1} (before task n is trained):
- `gated`: the share of task n's inputs whose best log-score is at most GATE, i.e. that
  selective replay would send to a uniformly random component;
- `winners`: how many distinct components win task n's other inputs, and the share of the
  five that win most;
- `shared with m`: for each earlier task m, the share of task n's non-gated inputs whose
  winning component also wins some of task m's inputs under L_{n-1} (the components whose
  replay would defend task m while task n is trained, and which task n's training pulls), and
  in brackets the same share of all of task n's inputs, gated ones included: the components
  whose readout rows the wake phase trains on task n's returns before task n's first sleep
  gives it components of its own (the responsibilities are a softmax, so a gated input too
  is read out through its best component);
a table of the share of task m's inputs whose greedy action under L_n is the one L_m chose;
and under L_n (after task n):
- `m taken`: for each earlier task m, the share of task m's inputs whose winning component
  under L_n also wins some of task n's inputs (a component now claimed by both tasks);
- `m explained`: task m's median best log-score under L_{n-1} and under L_n (a fall says the
  representation of task m moved away from its inputs).
"""
import sys

import numpy as np

import arlpipe


def gmm(ckpt):
    w = ckpt["weights"]
    logits = w["S.logits"].astype(np.float64)
    mu = w["S.mu"].astype(np.float64)
    p = w["S.prec"].astype(np.float64)
    log_pi = logits - (logits.max() + np.log(np.exp(logits - logits.max()).sum()))
    p2 = p * p
    cst = log_pi + np.log(p).sum(axis=1) - 0.5 * (mu * mu * p2).sum(axis=1)
    return mu * p2, -0.5 * p2, cst, w["S.W"].astype(np.float64), w["S.b"].astype(np.float64)


def scores(model, x):
    """[rows, K] log-scores of the rows of x under model."""
    lin, quad, cst = model[:3]
    return x @ lin.T + (x * x) @ quad.T + cst


def greedy(model, x):
    """The readout's greedy action for each row of x: argmax of softmax(scores) W + b."""
    s = scores(model, x)
    r = np.exp(s - s.max(axis=1, keepdims=True))
    r /= r.sum(axis=1, keepdims=True)
    return (r @ model[3] + model[4]).argmax(axis=1)


def inputs(ckpt):
    return ckpt["buffer"]["obs"].astype(np.float64) / 255.0


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    cache, pipeline, run = sys.argv[1], sys.argv[2], sys.argv[3].rstrip("/")
    gate = float(sys.argv[4]) if len(sys.argv) > 4 else 1e-6
    res = arlpipe.load(cache, pipeline)
    ids = {r.split("@")[0]: r for r in res._dirs}
    ckpts = []
    n = 1
    while f"{run}/train{n}" in ids:
        ckpts.append(res.checkpoint(ids[f"{run}/train{n}"]))
        n += 1
    init = res.checkpoint(ids[f"{run}/init"]) if f"{run}/init" in ids else None
    if len(ckpts) < 2:
        sys.exit(f"fewer than two cached train stages of {run} in {cache} for {pipeline}")
    models = [gmm(c) for c in ckpts]
    xs = [inputs(c) for c in ckpts]
    print(f"{run}: K = {models[0][2].shape[0]}, D = {xs[0].shape[1]}, inputs per task {', '.join(str(len(x)) for x in xs)}, gate {gate:g}")
    # Every task's inputs under every model: gated share, winning components, median best.
    cols = ([("init", gmm(init))] if init is not None else []) + [(f"L_{n + 1}", m) for n, m in enumerate(models)]
    print("inputs of | " + " | ".join(name for name, _ in cols) + "   (gated % / components that win / median best log-score)")
    for m, x in enumerate(xs):
        cells = []
        for _, model in cols:
            s = scores(model, x)
            best, win = s.max(axis=1), s.argmax(axis=1)
            open_rows = best > gate
            cells.append(f"{100 * (1 - open_rows.mean()):.0f} / {len(set(win[open_rows].tolist()))} / {np.median(best):.0f}")
        print(f"task {m + 1} | " + " | ".join(cells))
    # The readout: how many of task m's inputs keep the greedy action they had right after
    # task m (a fall with the components kept says the readout forgot, not the representation).
    print("greedy action kept | " + " | ".join(f"L_{n + 1}" for n in range(len(models))))
    for m, x in enumerate(xs):
        own = greedy(models[m], x)
        cells = ["-" if n < m else f"{100 * (greedy(models[n], x) == own).mean():.0f} %" for n in range(len(models))]
        print(f"task {m + 1} | " + " | ".join(cells))
    for n in range(1, len(ckpts)):
        before, after = models[n - 1], models[n]
        s_new = scores(before, xs[n])
        best = s_new.max(axis=1)
        win = s_new.argmax(axis=1)
        open_rows = best > gate
        counts = np.bincount(win[open_rows], minlength=s_new.shape[1])
        top5 = np.sort(counts)[::-1][:5].sum() / max(open_rows.sum(), 1)
        line = (f"task {n + 1} under L_{n}: gated {100 * (1 - open_rows.mean()):.1f} %, "
                f"winners {int((counts > 0).sum())} (top five {100 * top5:.0f} %)")
        for m in range(n):
            old_win = set(scores(before, xs[m]).argmax(axis=1).tolist())
            shared = np.isin(win[open_rows], list(old_win)).mean() if open_rows.any() else float("nan")
            shared_all = np.isin(win, list(old_win)).mean()
            line += f"; shared with {m + 1} {100 * shared:.0f} % ({100 * shared_all:.0f} % of all)"
        print(line)
        s_after_new = scores(after, xs[n])
        new_win = set(s_after_new.argmax(axis=1).tolist())
        line = f"       after task {n + 1} (L_{n + 1}):"
        for m in range(n):
            s_b, s_a = scores(before, xs[m]), scores(after, xs[m])
            taken = np.isin(s_a.argmax(axis=1), list(new_win)).mean()
            line += (f" {m + 1} taken {100 * taken:.0f} %, explained {np.median(s_b.max(axis=1)):.0f} -> "
                     f"{np.median(s_a.max(axis=1)):.0f};")
        print(line.rstrip(";"))


if __name__ == "__main__":
    main()
