"""replaycore: fast replay buffers with a C++ core, and the sampling strategies of
"Designing Experience Replay Algorithms for Off-Policy RL by Studying their Sampling
Distributions" (one row each in ``replaycore.SAMPLERS``).
"""

from importlib.metadata import PackageNotFoundError, version

from replaycore import _moved
from replaycore.batch import Batch, SequenceBatch, Transitions
from replaycore.buffers import BUFFERS, SAMPLERS, BetaSchedule, Priorities, ReplayBuffer, load, make_buffer

# BEGIN GENERATED: imports (scripts/generate.py, one class per row of SAMPLERS)
from replaycore.buffers import (
    UniformReplay,
    PrioritizedReplay,
    TopologicalReplay,
    UniformStateReplay,
    UniformStateActionReplay,
    PrioritizedStateReplay,
)

# END GENERATED
from replaycore.encoders import ExactHash, RandomProjection, StateEncoder
from replaycore.hindsight import HindsightSampler
from replaycore.vector_env import VectorEnvAdder

_moved.install()  # the study's old import paths, for one release

try:
    __version__ = version("replaycore")
except PackageNotFoundError:  # pragma: no cover
    __version__ = "0+unknown"

__all__ = [
    "BUFFERS",
    "SAMPLERS",
    "BetaSchedule",
    "Priorities",
    "Batch",
    "ExactHash",
    "HindsightSampler",
    "RandomProjection",
    "ReplayBuffer",
    "SequenceBatch",
    "StateEncoder",
    "Transitions",
    "VectorEnvAdder",
    "make_buffer",
    "load",
    "__version__",
    # BEGIN GENERATED: names (scripts/generate.py)
    "UniformReplay",
    "PrioritizedReplay",
    "TopologicalReplay",
    "UniformStateReplay",
    "UniformStateActionReplay",
    "PrioritizedStateReplay",
    # END GENERATED
]
