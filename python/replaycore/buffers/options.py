"""The sampler options: their defaults (one table, kept by the C++ core) and their checks.

``DEFAULTS`` is read from the compiled core (``ReplayConfig`` in
``cpp/replaycore/replay_config.hpp``), so the constructors' signatures, the stubs and the
README cannot drift from it: tests/test_options.py checks the stubs and the README against it.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Any, Mapping

from replaycore import _validation as check
from replaycore._extension import _core

DEFAULTS: Mapping[str, Any] = MappingProxyType(dict(_core.DEFAULTS))

# The storage options' defaults (one discrete int64 action; no frame stacking), from the same ReplayConfig.
STORAGE_DEFAULTS: Mapping[str, Any] = MappingProxyType(dict(_core.STORAGE_DEFAULTS))

MIX_WITH: tuple[str, ...] = tuple(_core.MIX_WITH)  # TER's mixing samplers, named by the core
# What a prioritized draw's importance weights are divided by, named by the core
# (replay_config.hpp): "memory", the largest weight any live transition could get (Schaul et
# al. 2016); "batch", the largest weight among the rows of that draw (pfrl's, which the TER code uses).
WEIGHT_NORMALIZATIONS: tuple[str, ...] = tuple(_core.WEIGHT_NORMALIZATIONS)


def priority_options(alpha: Any, beta: Any, eps: Any, weight_normalization: Any) -> dict[str, Any]:
    """PER's options, which TER's mixed part and PSR take too. Types here; ranges in the core."""
    return {
        "alpha": check.real("alpha", alpha),
        "beta": check.real("beta", beta),
        "eps": check.real("eps", eps),
        "weight_normalization": check.choice("weight_normalization", weight_normalization, WEIGHT_NORMALIZATIONS),
    }


def topological_options(mix_ratio: Any, mix_with: Any, n_initial: Any, max_predecessors: Any) -> dict[str, Any]:
    return {
        "mix_ratio": check.real("mix_ratio", mix_ratio),
        "mix_with": check.choice("mix_with", mix_with, MIX_WITH),
        "n_initial": check.integer("n_initial", n_initial, bits=32),
        "max_predecessors": check.integer("max_predecessors", max_predecessors, bits=32),
    }
