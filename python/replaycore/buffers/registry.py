"""The table of buffers: one row per sampler, which every layer reads.

``BUFFERS`` maps each short name (``make_buffer``'s, the command line's, the results folders')
to its class; each class names its core sampler (``replaycore._core.SAMPLERS``, from the C++
table ``kSamplers`` in cpp/replaycore/samplers.cpp). The SB3 buffers
(``replaycore.sb3.SB3_BUFFERS``), the summary tables' order (``experiments.summary``) and the
README's table (tests/test_registry.py) follow this table's rows, in this order.
"""

from __future__ import annotations

from typing import Any

from replaycore.buffers.base import ReplayBuffer
from replaycore.buffers.prioritized import PrioritizedReplay
from replaycore.buffers.prioritized_state import PrioritizedStateReplay
from replaycore.buffers.priorities import PriorityMembers
from replaycore.buffers.topological import TopologicalReplay
from replaycore.buffers.uniform import UniformReplay
from replaycore.buffers.uniform_state import UniformStateReplay
from replaycore.buffers.uniform_state_action import UniformStateActionReplay

BUFFERS: dict[str, type[ReplayBuffer]] = {
    cls.name: cls
    for cls in (
        UniformReplay,
        PrioritizedReplay,
        TopologicalReplay,
        UniformStateReplay,
        UniformStateActionReplay,
        PrioritizedStateReplay,
    )
}


def make_buffer(name: str, **kwargs: Any) -> ReplayBuffer:
    """Builds the buffer called ``name`` (``uer``, ``per``, ``ter``, ``usr``, ``usar`` or ``psr``).

    Keyword arguments go to the buffer's constructor; an option the buffer does not take
    raises TypeError.
    """
    if not isinstance(name, str):
        raise TypeError(f"name: expected a string, got {type(name).__name__}")
    try:
        cls = BUFFERS[name.lower()]
    except KeyError:
        raise ValueError(f"unknown buffer {name!r}; expected one of {', '.join(BUFFERS)}") from None
    return cls(**kwargs)


def keeps_priorities(name: str) -> bool:
    """Whether the buffer called ``name`` takes PER's options (``alpha``, ``beta``, ``eps``,
    ``weight_normalization``): PER, PSR, and TER for its mixed part."""
    return issubclass(BUFFERS[name.lower()], PriorityMembers)
