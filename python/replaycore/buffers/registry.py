"""The table of samplers: one row per sampler, which every layer reads.

``SAMPLERS`` holds one :class:`Sampler` row per sampler, in the order tables and figures show
them: its short name (``make_buffer``'s, the command line's, the results folders'), its class,
its core sampler (``replaycore._core.SAMPLERS``, from the C++ table ``kSamplers`` in
cpp/replaycore/samplers.cpp) and a one-line summary. ``BUFFERS`` maps short names to classes.
The SB3 buffers (``replaycore.sb3.SB3_BUFFERS``), the command line's choices and help, the
summary tables' order, the plots' colours, the benchmarks' kinds and the soak follow these rows;
tests/buffers/test_registry.py checks the exports, the README's table and the reference pages against them.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "BUFFERS",
    "NAMES",
    "SAMPLERS",
    "Sampler",
    "check_options",
    "core_sampler",
    "keeps_priorities",
    "make_buffer",
    "options_of",
    "refuse_option",
    "sampler_row",
    "short_name",
]

from replaycore.buffers.base import ReplayBuffer, core_sampler, options_of, refuse_option, short_name
from replaycore.buffers.options import OPTIONS
from replaycore.buffers.prioritized import PrioritizedReplay
from replaycore.buffers.prioritized_state import PrioritizedStateReplay
from replaycore.buffers.topological import TopologicalReplay
from replaycore.buffers.uniform import UniformReplay
from replaycore.buffers.uniform_state import UniformStateReplay
from replaycore.buffers.uniform_state_action import UniformStateActionReplay


@dataclass(frozen=True)
class Sampler:
    """One sampler: its buffer class and what users read about it. ``name`` (the short name,
    ``uer``), ``core`` (the core sampler, ``uniform``), ``label`` (``UER``, as figures print it)
    and ``prioritized`` (whether it takes PER's options: PER, PSR, and TER for its mixed part)
    follow from the class."""

    cls: type[ReplayBuffer]
    summary: str  # one line of plain text, for help texts
    draws: str  # what it draws, one line of Markdown, for the tables of the README and the docs
    name: str = field(init=False)
    core: str = field(init=False)
    label: str = field(init=False)
    prioritized: bool = field(init=False)

    def __post_init__(self) -> None:
        derived = {
            "name": self.cls.name,
            "core": self.cls.sampler,
            "label": self.cls.name.upper(),
            "prioritized": self.cls.sampler in OPTIONS["beta"].samplers,
        }
        for key, value in derived.items():
            object.__setattr__(self, key, value)  # a frozen row's fields, set once


SAMPLERS: tuple[Sampler, ...] = (
    Sampler(
        UniformReplay,
        "uniform over transitions",
        "every live transition equally (Lin 1992; Mnih et al. 2015)",
    ),
    Sampler(
        PrioritizedReplay,
        "transitions by TD error (Schaul et al., 2016)",
        r"transition *i* with probability ∝ (\|δᵢ\| + ε)^α, with importance weights (Schaul et al. 2016)",
    ),
    Sampler(
        TopologicalReplay,
        "backward sweeps from terminal states, mixed with PER (Hong et al., 2021)",
        "backwards from terminal states along a reverse graph of states, mixed with PER (Hong et al. 2021)",
    ),
    Sampler(
        UniformStateReplay,
        "uniform over states, then over a state's transitions",
        "every live **state** equally, then one of its transitions (thesis Def. 4.4)",
    ),
    Sampler(
        UniformStateActionReplay,
        "uniform over (state, action) pairs, then over their transitions",
        "every live **(state, action)** pair equally (thesis §5.2)",
    ),
    Sampler(
        PrioritizedStateReplay,
        "states by their transitions' mean TD error, then uniform",
        r"a live **state** with probability ∝ (its mean \|δ\| + ε)^α, then one of its transitions, with importance"
        " weights toward USR (thesis §6.2)",
    ),
)

BUFFERS: dict[str, type[ReplayBuffer]] = {row.name: row.cls for row in SAMPLERS}
NAMES: tuple[str, ...] = tuple(BUFFERS)  # the short names, in the table's order


def sampler_row(name: str) -> Sampler:
    """The row of the short name ``name``; ValueError naming the known ones otherwise."""
    if not isinstance(name, str):
        raise TypeError(f"name: expected a string, got {type(name).__name__}")
    for row in SAMPLERS:
        if row.name == name.lower():
            return row
    raise ValueError(f"unknown buffer {name!r}; expected one of {', '.join(NAMES)}")


def check_options(cls: type[ReplayBuffer], names: Any) -> None:
    """TypeError naming the first of ``names`` that ``cls`` does not take, and the buffers that take it."""
    for name in sorted(set(names) - options_of(cls)):
        refuse_option(cls, name)


def make_buffer(name: str, **kwargs: Any) -> ReplayBuffer:
    """Builds the buffer called ``name`` (a short name of ``SAMPLERS``: ``uer``, ``per``, ...).

    Keyword arguments go to the buffer's constructor; an option the buffer does not take
    raises TypeError naming the buffers that take it.
    """
    cls = sampler_row(name).cls
    check_options(cls, kwargs)
    return cls(**kwargs)


def keeps_priorities(name: str) -> bool:
    """Deprecated: it goes by class, so it says True for TER mixed with UER. Ask the buffer
    (``buffer.priorities is not None``) or its options (``"alpha" in cls.option_names()``)."""
    warnings.warn(
        "keeps_priorities(name) is deprecated; ask the buffer (buffer.priorities is not None) "
        "or its class's options (cls.option_names())",
        DeprecationWarning,
        stacklevel=2,
    )
    return sampler_row(name).prioritized
