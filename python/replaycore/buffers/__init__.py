"""The replay buffers, their table (``SAMPLERS``) and make_buffer."""

from replaycore.buffers.base import ReplayBuffer
from replaycore.buffers.checkpoint import from_bytes, load
from replaycore.buffers.priorities import BetaSchedule, Priorities
from replaycore.buffers.registry import BUFFERS, SAMPLERS, make_buffer

# BEGIN GENERATED: imports (scripts/generate.py, one class per row of SAMPLERS)
from replaycore.buffers.prioritized import PrioritizedReplay
from replaycore.buffers.prioritized_state import PrioritizedStateReplay
from replaycore.buffers.topological import TopologicalReplay
from replaycore.buffers.uniform import UniformReplay
from replaycore.buffers.uniform_state import UniformStateReplay
from replaycore.buffers.uniform_state_action import UniformStateActionReplay
# END GENERATED

__all__ = [
    "BUFFERS",
    "SAMPLERS",
    "BetaSchedule",
    "Priorities",
    "ReplayBuffer",
    "from_bytes",
    "load",
    "make_buffer",
    # BEGIN GENERATED: names (scripts/generate.py)
    "UniformReplay",
    "PrioritizedReplay",
    "TopologicalReplay",
    "UniformStateReplay",
    "UniformStateActionReplay",
    "PrioritizedStateReplay",
    # END GENERATED
]
