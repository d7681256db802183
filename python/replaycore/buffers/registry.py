"""The table of buffers: one row per sampler, which every layer reads.

``BUFFERS`` maps each short name (``make_buffer``'s, the command line's, the results folders')
to its class; each class names its core sampler (``replaycore._core.SAMPLERS``, from the C++
table ``kSamplers`` in cpp/replaycore/samplers.cpp). The SB3 buffers
(``replaycore.sb3.SB3_BUFFERS``), the summary tables' order (``experiments.summary``) and the
README's table (tests/test_registry.py) follow this table's rows, in this order.
"""

from __future__ import annotations

import inspect
from typing import Any, Iterable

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


def options_of(cls: type[ReplayBuffer]) -> frozenset[str]:
    """The keyword arguments ``cls`` takes: its own options and those every buffer takes."""
    names: set[str] = set()
    for function in (cls.__init__, ReplayBuffer.__init__):
        for parameter in inspect.signature(function).parameters.values():
            if parameter.kind not in (parameter.VAR_KEYWORD, parameter.VAR_POSITIONAL) and parameter.name != "self":
                names.add(parameter.name)
    return frozenset(name for name in names if not name.startswith("_"))


def check_options(cls: type[ReplayBuffer], names: Iterable[str]) -> None:
    """TypeError naming the first of ``names`` that ``cls`` does not take, and the buffers that take it."""
    accepted = options_of(cls)
    for name in sorted(set(names) - accepted):
        takers = [short for short, other in BUFFERS.items() if name in options_of(other)]
        where = (
            f"{name} is an option of {', '.join(takers)}"
            if takers
            else f"expected some of {', '.join(sorted(accepted))}"
        )
        raise TypeError(f"{name}: {cls.name} ({cls.__name__}) takes no option {name!r}; {where}")


def make_buffer(name: str, **kwargs: Any) -> ReplayBuffer:
    """Builds the buffer called ``name`` (``uer``, ``per``, ``ter``, ``usr``, ``usar`` or ``psr``).

    Keyword arguments go to the buffer's constructor; an option the buffer does not take
    raises TypeError naming the buffers that take it.
    """
    if not isinstance(name, str):
        raise TypeError(f"name: expected a string, got {type(name).__name__}")
    try:
        cls = BUFFERS[name.lower()]
    except KeyError:
        raise ValueError(f"unknown buffer {name!r}; expected one of {', '.join(BUFFERS)}") from None
    check_options(cls, kwargs)
    return cls(**kwargs)


def keeps_priorities(name: str) -> bool:
    """Whether the buffer called ``name`` takes PER's options (``alpha``, ``beta``, ``eps``,
    ``weight_normalization``): PER, PSR, and TER for its mixed part."""
    return issubclass(BUFFERS[name.lower()], PriorityMembers)
