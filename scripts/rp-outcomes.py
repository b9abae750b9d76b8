#!/usr/bin/env python3
"""How the final greedy policies of a pipeline's methods end their RP episodes.

For every method (grid point) and seed of PIPELINE on RP, this finds the agent after the
last task (`arlpipe show PIPELINE rp/seedS/METHOD/trainN`), runs its greedy policy for
--episodes episodes on each runner with `arlpipe sim --no-images --policy agent:DIR` (the
world of the pipeline: pass `--profile as-run` for a pipeline with that profile), and prints
one Markdown row per method: per runner, the share of episodes that ended in a catch, a
timeout, lost sight or leaving the arena, the mean length and the mean return, over all
seeds. docs/fidelity.md ("RP's return scale") shows its tables.

    python3 scripts/rp-outcomes.py pipelines/fidelity.yaml
    python3 scripts/rp-outcomes.py pipelines/fidelity-as-run.yaml --profile as-run

Standard library only; it needs the release binary (`cargo build --release`) and the cached
train stages.
"""

import argparse
import re
import subprocess
import sys
from collections import defaultdict

ENDINGS = ["catch", "timeout", "lost sight", "left arena"]
ROW = re.compile(r"^\| ([a-z -]+?) \| (\d+) \| ([\d.]+) \| (-?[\d.]+|NaN) \|$")


def run(args):
    return subprocess.run(args, capture_output=True, text=True, check=False)


def stage_dir(binary, cache, pipeline, run_id):
    out = run([binary, "--cache", cache, "show", pipeline, run_id])
    for line in out.stdout.splitlines():
        if line.startswith("dir "):
            return line.split(None, 1)[1].strip()
    sys.exit(f"{run_id}: not cached ({out.stderr.strip() or out.stdout.strip()[:200]})")


def train_stages(binary, cache, pipeline):
    """(method label, seed, last train stage run id) of every RP chain, from `plan`."""
    out = run([binary, "--cache", cache, "plan", pipeline, "benchmarks=[rp]"])
    last = {}
    for line in out.stdout.splitlines():
        m = re.search(r"\btrain\s+(rp/seed(\d+)/([^/]+)/train(\d+))@", line)
        if m:
            key = (m.group(3), int(m.group(2)))
            if int(m.group(4)) > last.get(key, (0, ""))[0]:
                last[key] = (int(m.group(4)), m.group(1))
    if not last:
        sys.exit(f"{pipeline}: no RP train stages ({out.stderr.strip()[:200]})")
    return [(method, seed, rid) for (method, seed), (_, rid) in last.items()]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("pipeline")
    ap.add_argument("--profile", help="the pipeline's profile, for the world of `arlpipe sim`")
    ap.add_argument("--episodes", type=int, default=25)
    ap.add_argument("--binary", default="target/release/arlpipe")
    ap.add_argument("--cache", default="cache")
    a = ap.parse_args()
    extra = ["--profile", a.profile] if a.profile else []
    totals = defaultdict(lambda: defaultdict(float))
    methods = []
    for method, seed, rid in train_stages(a.binary, a.cache, a.pipeline):
        if method not in methods:
            methods.append(method)
        agent = stage_dir(a.binary, a.cache, a.pipeline, rid) + "/agent"
        for task in range(1, 5):
            out = run([a.binary, "sim", "--benchmark", "rp", "--task", str(task), "--episodes", str(a.episodes), "--seed", str(seed),
                       "--no-images", "--out", "/tmp/rp-outcomes-sim", "--policy", f"agent:{agent}", *extra])
            if out.returncode != 0:
                sys.exit(f"{rid} task {task}: {out.stderr.strip()}")
            d = totals[(method, task)]
            for line in out.stdout.splitlines():
                m = ROW.match(line.strip())
                if not m:
                    continue
                name, n, length, ret = m.group(1), int(m.group(2)), float(m.group(3)), float(m.group(4))
                if name == "all":
                    d["episodes"] += n
                    d["steps"] += n * length
                    d["return"] += n * ret
                else:
                    d[name] += n
    print("| method | task 1 | task 2 | task 3 | task 4 |")
    print("|---|---|---|---|---|")
    for method in methods:
        cells = []
        for task in range(1, 5):
            d = totals[(method, task)]
            e = d["episodes"] or 1
            shares = ", ".join(f"{k} {round(100 * d[k] / e)} %" for k in ENDINGS if d.get(k))
            cells.append(f"{shares}; {d['steps'] / e:.1f} steps, {d['return'] / e:.2f}")
        print(f"| {method} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
