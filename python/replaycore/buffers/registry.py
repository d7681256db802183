"""The table of samplers: one row per sampler, which every layer reads.

``SAMPLERS`` holds one :class:`SamplerRow` per sampler, in the order tables and figures show
them: its short name (``make_buffer``'s, the command line's, the results folders'), its class,
its core sampler (``replaycore._core.SAMPLERS``, from the C++ table ``kSamplers`` in
cpp/replaycore/samplers.cpp), a one-line summary and what it draws. ``BUFFERS`` maps short
names to classes. The SB3 buffers (``replaycore.sb3.SB3_BUFFERS``), the command line's choices
and help, the summary tables' order, the plots' colours, the benchmarks' kinds and the soak
follow these rows; scripts/generate.py writes the export lists, the SB3 classes and the tables
of the README and the docs from them.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "BUFFERS",
    "NAMES",
    "SAMPLERS",
    "SamplerRow",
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
class SamplerRow:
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


SAMPLERS: tuple[SamplerRow, ...] = (
    SamplerRow(
        UniformReplay,
        "uniform over transitions",
        "every live transition equally (Lin 1992; Mnih et al. 2015)",
    ),
    SamplerRow(
        PrioritizedReplay,
        "transitions by TD error (Schaul et al., 2016)",
        r"transition *i* with probability ∝ (\|δᵢ\| + ε)^α, with importance weights (Schaul et al. 2016)",
    ),
    SamplerRow(
        TopologicalReplay,
        "backward sweeps from terminal states, mixed with PER (Hong et al., 2021)",
        "backwards from terminal states along a reverse graph of states, mixed with PER (Hong et al. 2021)",
    ),
    SamplerRow(
        UniformStateReplay,
        "uniform over states, then over a state's transitions",
        "every live **state** equally, then one of its transitions (thesis Def. 4.4)",
    ),
    SamplerRow(
        UniformStateActionReplay,
        "uniform over (state, action) pairs, then over their transitions",
        "every live **(state, action)** pair equally (thesis §5.2)",
    ),
    SamplerRow(
        PrioritizedStateReplay,
        "states by their transitions' mean TD error, then uniform",
        r"a live **state** with probability ∝ (its mean \|δ\| + ε)^α, then one of its transitions, with importance"
        " weights toward USR (thesis §6.2)",
    ),
)

BUFFERS: dict[str, type[ReplayBuffer]] = {row.name: row.cls for row in SAMPLERS}
NAMES: tuple[str, ...] = tuple(BUFFERS)  # the short names, in the table's order


def sampler_row(buffer: str) -> SamplerRow:
    """The row of the short name ``buffer``; ValueError naming the known ones otherwise."""
    if not isinstance(buffer, str):
        raise TypeError(f"buffer: expected a string, got {type(buffer).__name__}")
    for row in SAMPLERS:
        if row.name == buffer.lower():
            return row
    raise ValueError(f"unknown buffer {buffer!r}; expected one of {', '.join(NAMES)}")


def check_options(cls: type[ReplayBuffer], names: Any) -> None:
    """TypeError naming the first of ``names`` that ``cls`` does not take, and the buffers that take it."""
    for name in sorted(set(names) - options_of(cls)):
        refuse_option(cls, name)


def make_buffer(buffer: str | None = None, **kwargs: Any) -> ReplayBuffer:
    """Builds the buffer ``buffer`` (a short name of ``SAMPLERS``: ``uer``, ``per``, ...), the
    argument that names a sampler everywhere (``ReplayServer(buffer)``, ``--buffer``).

    Keyword arguments go to the buffer's constructor; an option the buffer does not take
    raises TypeError naming the buffers that take it. ``name=`` still names the buffer, with a
    DeprecationWarning.
    """
    if "name" in kwargs:
        if buffer is not None:
            raise TypeError("make_buffer: give the buffer once, as buffer (name is its deprecated spelling)")
        warnings.warn(
            "make_buffer(name=...) is deprecated; the buffer is make_buffer's first argument, buffer",
            DeprecationWarning,
            stacklevel=2,
        )
        buffer = kwargs.pop("name")
    if buffer is None:
        raise TypeError("make_buffer: missing the buffer, a short name such as 'uer'")
    return sampler_row(buffer).cls(**kwargs)  # the core refuses an option the buffer does not take


def keeps_priorities(buffer: str) -> bool:
    """Deprecated: it goes by class, so it says True for TER mixed with UER. Ask the buffer
    (``buffer.priorities is not None``) or its options (``"alpha" in cls.option_names()``)."""
    warnings.warn(
        "keeps_priorities(name) is deprecated; ask the buffer (buffer.priorities is not None) "
        "or its class's options (cls.option_names())",
        DeprecationWarning,
        stacklevel=2,
    )
    return sampler_row(buffer).prioritized


def __getattr__(name: str) -> Any:
    if name == "Sampler":  # the row's name until this release, which the C++ strategy shares
        warnings.warn(
            "replaycore.buffers.registry.Sampler is deprecated; the row is SamplerRow",
            DeprecationWarning,
            stacklevel=2,
        )
        return SamplerRow
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
