"""The priority capability: the members of a buffer whose sampler keeps priorities.

:class:`~replaycore.PrioritizedReplay` always has them; :class:`~replaycore.TopologicalReplay`
has them when ``mix_with="prioritized"``. Ask ``buffer.has_priorities`` rather than the
class: on a buffer without priorities these members raise AttributeError (so ``hasattr`` is
False too).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from replaycore import _validation as check


class PriorityMembers:
    """``alpha``, ``eps``, ``weight_normalization``, ``beta`` (settable, to anneal it), ``max_priority`` and ``priorities()``."""

    _core: Any

    def _require_priorities(self, member: str) -> None:
        if not self._core.has_priorities:
            raise AttributeError(
                f"{member}: this {type(self).__name__} keeps no priorities (mix_with={self._core.options['mix_with']!r}); "
                "check buffer.has_priorities first"
            )

    @property
    def alpha(self) -> float:
        self._require_priorities("alpha")
        return self._core.options["alpha"]

    @property
    def eps(self) -> float:
        self._require_priorities("eps")
        return self._core.options["eps"]

    @property
    def weight_normalization(self) -> str:
        """What the importance weights are divided by: ``"memory"`` or ``"batch"``."""
        self._require_priorities("weight_normalization")
        return self._core.options["weight_normalization"]

    @property
    def beta(self) -> float:
        """The importance-sampling exponent; assign it to anneal it."""
        self._require_priorities("beta")
        return self._core.beta

    @beta.setter
    def beta(self, value: float) -> None:
        self._require_priorities("beta")
        self._core.beta = check.real("beta", value)  # its range: in the core (check_beta)

    @property
    def max_priority(self) -> float:
        """The largest priority seen so far, which new transitions get (1.0 at first)."""
        self._require_priorities("max_priority")
        return self._core.max_priority

    def priorities(self, index: ArrayLike) -> np.ndarray:
        """The raw priorities ``p_i`` of live transitions."""
        self._require_priorities("priorities")
        return self._core.priorities(index)
