"""What the pipeline tests share: `arlpipe` run with this interpreter for its Python parts,
and the manifests of a cache by run id."""

import json
import os
import subprocess
import sys
from pathlib import Path


def arlpipe(binary, cache: Path, *args, python=sys.executable):
    """`arlpipe --cache CACHE --reports CACHE/../reports ARGS`, with ARLPIPE_PYTHON=`python`
    (None: unset) and no active venv, so the interpreter is the one named."""
    env = dict(os.environ)
    env.pop("VIRTUAL_ENV", None)
    if python is None:
        env.pop("ARLPIPE_PYTHON", None)
    else:
        env["ARLPIPE_PYTHON"] = python
    return subprocess.run([binary, "--cache", str(cache), "--reports", str(cache.parent / "reports"), *args],
                          capture_output=True, text=True, env=env, timeout=600)


def manifests(cache: Path) -> dict:
    """run id (without its @hash) → the manifest of every published stage."""
    out = {}
    for m in (cache / "objects").glob("*/*/manifest.json"):
        manifest = json.loads(m.read_text())
        out[manifest["run_id"].split("@")[0]] = manifest
    return out
