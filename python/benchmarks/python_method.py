"""What a train stage of a Python method costs per step beside the env's own stepping: the
cheapest agent (trivial_agent.py: action 0, learns nothing) trained on one task of
`steps` steps by `arlpipe run`, its stage's wall time from the cache's manifest, against the
same task stepped by a Rust loop in this process (`_arlpipe.native_seconds`), measured before
and after. The difference per step is the bridge's and the protocol's share (logs, the
checkpoint, the worker's start).

    python python/benchmarks/python_method.py [benchmark] [steps] [arlpipe binary]
"""

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from arlpipe import _arlpipe

benchmark = sys.argv[1] if len(sys.argv) > 1 else "po"
steps = int(sys.argv[2]) if len(sys.argv) > 2 else 5000
binary = sys.argv[3] if len(sys.argv) > 3 else shutil.which("arlpipe") or "target/release/arlpipe"
here = Path(__file__).resolve().parent

PIPELINE = f"""name: bridge-cost
benchmarks: [{benchmark}]
seeds: [1]
defaults: {{tasks: 1, task_steps: {steps}, eval_episodes: 1}}
methods:
  trivial: {{kind: python, entry: trivial_agent.py:Agent}}
"""


def native_us():
    return 1e6 * _arlpipe.native_seconds(benchmark, 1, steps, 0, "{}") / steps


with tempfile.TemporaryDirectory() as tmp:
    tmp = Path(tmp)
    shutil.copy(here / "trivial_agent.py", tmp / "trivial_agent.py")
    (tmp / "pipeline.yaml").write_text(PIPELINE)
    before = native_us()
    env = dict(os.environ, ARLPIPE_PYTHON=sys.executable)
    start = time.perf_counter()
    subprocess.run([binary, "--cache", str(tmp / "cache"), "--reports", str(tmp / "reports"), "run", str(tmp / "pipeline.yaml"), "-j", "1"],
                   check=True, capture_output=True, env=env)
    wall = time.perf_counter() - start
    after = native_us()
    train = [json.loads(m.read_text()) for m in (tmp / "cache" / "objects").glob("*/*/manifest.json")]
    train = next(m for m in train if m["record"]["kind"] == "train")
    stage_us = 1e6 * train["timing"]["seconds"] / steps
    native = (before + after) / 2
    print(f"{benchmark}, {steps} steps: train stage {stage_us:.1f} µs/step ({train['timing']['seconds']:.2f} s), "
          f"native env {before:.1f} / {after:.1f} µs/step, difference {stage_us - native:.1f} µs/step; whole run {wall:.2f} s")
