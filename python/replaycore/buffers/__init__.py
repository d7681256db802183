"""The replay buffers, their table (``SAMPLERS``) and make_buffer."""

from replaycore.buffers.base import ReplayBuffer
from replaycore.buffers.checkpoint import from_bytes, load
from replaycore.buffers.prioritized import PrioritizedReplay
from replaycore.buffers.prioritized_state import PrioritizedStateReplay
from replaycore.buffers.priorities import BetaSchedule, Priorities
from replaycore.buffers.registry import BUFFERS, SAMPLERS, make_buffer
from replaycore.buffers.topological import TopologicalReplay
from replaycore.buffers.uniform import UniformReplay
from replaycore.buffers.uniform_state import UniformStateReplay
from replaycore.buffers.uniform_state_action import UniformStateActionReplay

__all__ = [
    "BUFFERS",
    "SAMPLERS",
    "BetaSchedule",
    "Priorities",
    "PrioritizedReplay",
    "PrioritizedStateReplay",
    "ReplayBuffer",
    "TopologicalReplay",
    "UniformReplay",
    "UniformStateActionReplay",
    "UniformStateReplay",
    "from_bytes",
    "load",
    "make_buffer",
]
