"""The sampler options: one table, kept by the C++ core, and the type checks it implies.

``OPTIONS`` is the core's option table (``kOptions`` in ``cpp/replaycore/options.cpp``): for
each option its type, its default, its choices and the core samplers that read it. The buffer
classes take their options' names, defaults and checks from it (``ReplayBuffer.__init__``),
their signatures are built from it, and scripts/generate.py writes the stub's keywords, the
README's option table and the samplers guide's from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Mapping

from replaycore import _validation as check
from replaycore._extension import _core


@dataclass(frozen=True)
class Option:
    """One row of the core's option table."""

    name: str
    type: str  # "real", "integer" or "choice"
    default: Any
    choices: tuple[str, ...]  # a choice's names
    samplers: tuple[str, ...]  # the core samplers that read it
    bits: int  # an integer's width

    def check(self, value: Any) -> Any:
        """The value as the core takes it: TypeError for a value of another type, ValueError for
        a choice not in ``choices``. Ranges are the core's to check (check_option)."""
        if self.type == "real":
            return check.real(self.name, value)
        if self.type == "integer":
            return check.integer(self.name, value, bits=self.bits)
        return check.choice(self.name, value, self.choices)


OPTIONS: Mapping[str, Option] = MappingProxyType(
    {name: Option(name=name, **row) for name, row in dict(_core.OPTIONS).items()}
)

DEFAULTS: Mapping[str, Any] = MappingProxyType({name: option.default for name, option in OPTIONS.items()})

# The storage options' defaults (one discrete int64 action; no frame stacking), from the same ReplayConfig.
STORAGE_DEFAULTS: Mapping[str, Any] = MappingProxyType(dict(_core.STORAGE_DEFAULTS))

MIX_WITH: tuple[str, ...] = OPTIONS["mix_with"].choices  # TER's mixing samplers, by core name
# What a prioritized draw's importance weights are divided by (replay_config.hpp): "memory", the
# largest weight any live transition could get (Schaul et al. 2016); "batch", the largest weight
# among the rows of that draw (pfrl's, which the TER code uses).
WEIGHT_NORMALIZATIONS: tuple[str, ...] = OPTIONS["weight_normalization"].choices


def options_read_by(sampler: str) -> tuple[str, ...]:
    """The options the core sampler ``sampler`` reads, in table order."""
    return tuple(name for name, option in OPTIONS.items() if sampler in option.samplers)
