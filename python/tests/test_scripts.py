"""The analysis scripts in scripts/ on a tiny ARL run: they find its stages through the
pipeline file and read its checkpoints as the learner writes them."""

import pathlib
import re
import subprocess
import sys

import arlpipe

ROOT = pathlib.Path(__file__).resolve().parents[2]

TINY_ARL = """\
name: tiny-arl
benchmarks: [po]
seeds: [1]
defaults: {tasks: 3, task_steps: 80, eval_episodes: 1}
methods:
  arl:
    kind: arl
    params: {K: 16, C: 40, batch: 8, babble_steps: 60, babble_max_steps: 60, sleep_max_steps: 20}
reports: []
"""


def test_arl_components_and_diagnose_read_a_cached_arl_run(tmp_path):
    (tmp_path / "tiny.yaml").write_text(TINY_ARL)
    arlpipe.run(tmp_path / "tiny.yaml", jobs=2, cache=tmp_path / "cache", reports=tmp_path / "reports")
    # the run id names the parameters that differ from ARL's defaults (`arl~<hash>`)
    run = next(r for r in arlpipe.load(tmp_path / "cache", tmp_path / "tiny.yaml")._dirs if "/train1@" in r).split("/train1@")[0]

    def script(name, *args):
        out = subprocess.run([sys.executable, str(ROOT / "scripts" / name), str(tmp_path / "cache"), str(tmp_path / "tiny.yaml"), run, *args],
                             capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        return out.stdout

    comp = script("arl-components.py")
    assert "K = 16, D = 1200" in comp
    rows = [line for line in comp.splitlines() if re.match(r"task \d \| [-\d]", line)]
    # the inputs table (init, L_1..L_3) then the greedy table, one row per task each
    assert len(rows) == 6, comp
    for line in rows[:3]:
        cells = [c.split(" / ") for c in line.split(" | ")[1:]]
        assert len(cells) == 4 and all(0 <= float(g) <= 100 and 0 <= int(w) <= 16 for g, w, _ in cells), line
    # every task keeps its own greedy actions under its own model
    assert [line.split(" | ")[i + 1] for i, line in enumerate(rows[3:])] == ["100 %"] * 3, comp
    assert "task 2 under L_1" in comp and "task 3 under L_2" in comp

    diag = script("arl-diagnose.py", "40")
    assert [l.split(":")[0] for l in diag.splitlines() if not l.startswith(" ")] == [f"{run}/train{n}" for n in (1, 2, 3)], diag
    assert "this task's gated queries" in diag
