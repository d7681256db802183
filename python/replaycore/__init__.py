"""replaycore: fast replay buffers with a C++ core, and the sampling strategies of
"Designing Experience Replay Algorithms for Off-Policy RL by Studying their Sampling
Distributions" (one row each in ``replaycore.SAMPLERS``).
"""

from importlib.metadata import PackageNotFoundError, version

from replaycore import _moved
from replaycore.batch import Batch, Transitions
from replaycore.buffers import (
    BUFFERS,
    SAMPLERS,
    BetaSchedule,
    Priorities,
    PrioritizedReplay,
    PrioritizedStateReplay,
    ReplayBuffer,
    TopologicalReplay,
    UniformReplay,
    UniformStateActionReplay,
    UniformStateReplay,
    load,
    make_buffer,
)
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
    "PrioritizedReplay",
    "PrioritizedStateReplay",
    "RandomProjection",
    "ReplayBuffer",
    "StateEncoder",
    "TopologicalReplay",
    "Transitions",
    "UniformReplay",
    "UniformStateActionReplay",
    "UniformStateReplay",
    "VectorEnvAdder",
    "make_buffer",
    "load",
    "__version__",
]
