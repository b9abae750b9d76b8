"""arlpipe from Python: the twelve benchmark tasks (LF, PO, RP × 4) as Gymnasium
environments, single and vectorised, the continual task sequence with the protocol's
measures, and pipeline results as data frames.

Everything is computed by the Rust library (``arlpipe._arlpipe``); this package only gives it
the Gymnasium API.

    >>> import arlpipe, gymnasium
    >>> env = gymnasium.make("arlpipe/PO-v0", task=2)
    >>> obs, info = env.reset(seed=0)
"""

from ._arlpipe import __version__
from .envs import ArlEnv, make, BENCHMARKS
from .vector import ArlVectorEnv, make_vec
from .sequence import SequenceEnv, make_sequence, evaluate, measures
from .results import load, run

__all__ = [
    "__version__",
    "ArlEnv",
    "ArlVectorEnv",
    "SequenceEnv",
    "BENCHMARKS",
    "make",
    "make_vec",
    "make_sequence",
    "evaluate",
    "measures",
    "load",
    "run",
]


def _register():
    import gymnasium

    for b in BENCHMARKS:
        env_id = f"arlpipe/{b.upper()}-v0"
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point="arlpipe.envs:ArlEnv",
                kwargs={"benchmark": b},
                vector_entry_point="arlpipe.vector:ArlVectorEnv",
            )


_register()
