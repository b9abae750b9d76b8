import os
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def arlpipe_bin():
    """The release `arlpipe` binary the Rust tests built (ARLPIPE_BIN, else
    $CARGO_TARGET_DIR/release/arlpipe, else target/release/arlpipe, else on PATH)."""
    candidates = [os.environ.get("ARLPIPE_BIN")]
    if os.environ.get("CARGO_TARGET_DIR"):
        candidates.append(os.path.join(os.environ["CARGO_TARGET_DIR"], "release", "arlpipe"))
    candidates += [str(ROOT / "target" / "release" / "arlpipe"), shutil.which("arlpipe")]
    for c in candidates:
        if c and os.path.isfile(c) and os.access(c, os.X_OK):
            return c
    pytest.fail("no arlpipe binary: build it (cargo build --release) or set ARLPIPE_BIN")
