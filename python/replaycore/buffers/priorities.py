"""The priority capability: ``buffer.priorities`` is a :class:`Priorities` or None.

A buffer whose sampler draws by TD error (PER, PSR, and TER mixed with PER) has one; the others
(UER, USR, USAR, TER mixed with UER) have ``priorities is None``, and their
``update_priorities`` checks its input and changes nothing, so a training loop calls it
whatever the buffer. :class:`BetaSchedule` anneals the importance-weight exponent of whichever
buffer it is given, and leaves a buffer without priorities alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from replaycore import _validation as check
from replaycore.schedule import LinearSchedule


class Priorities:
    """The priorities of one buffer: PER's options, the importance-weight exponent ``beta``
    (assign it to anneal it), the largest priority so far, and the raw priorities of live
    transitions (``priorities(index)``, or :meth:`values`)."""

    def __init__(self, core: Any) -> None:
        self._core = core

    @property
    def alpha(self) -> float:
        return self._core.options["alpha"]

    @property
    def eps(self) -> float:
        return self._core.options["eps"]

    @property
    def weight_normalization(self) -> str:
        """What the importance weights are divided by: ``"memory"`` or ``"batch"``."""
        return self._core.options["weight_normalization"]

    @property
    def beta(self) -> float:
        """The importance-sampling exponent; assign it to anneal it (its range, [0, 1], is the core's)."""
        return self._core.beta

    @beta.setter
    def beta(self, value: float) -> None:
        self._core.beta = check.real("beta", value)

    @property
    def max_priority(self) -> float:
        """The largest priority seen so far, which new transitions get (1.0 at first)."""
        return self._core.max_priority

    def update(self, index: ArrayLike, td_error: ArrayLike) -> None:
        """Sets ``p_i = |td_error_i| + eps`` for the sampled live ``index`` (``buffer.update_priorities``)."""
        self._core.update_priorities(index, td_error)

    def values(self, index: ArrayLike) -> np.ndarray:
        """The raw priorities ``p_i`` (float64) of live transitions."""
        return self._core.priorities(index)

    def __call__(self, index: ArrayLike) -> np.ndarray:
        """``buffer.priorities(index)``: the same as :meth:`values`."""
        return self.values(index)


@dataclass(frozen=True)
class BetaSchedule(LinearSchedule):
    """The importance-weight exponent, linear from ``start`` at step 0 to ``end`` at step
    ``duration`` (Schaul et al., 2016: 0.4 to 1 over training)."""

    def apply(self, buffer: Any, step: int) -> None:
        """Sets the buffer's ``beta`` for ``step``; a buffer without priorities is left alone."""
        priorities = buffer.priorities
        if priorities is not None:
            priorities.beta = self(step)


class PriorityMembers:
    """PER's members on the buffer itself (``buffer.beta``, ``buffer.alpha``, ...), forwarding to
    ``buffer.priorities``: the spelling of the classes that always keep priorities (PER, PSR).
    TER keeps them for its users too, but a TER mixed with UER has none, so ask
    ``buffer.priorities``."""

    if TYPE_CHECKING:  # ReplayBuffer.priorities, the other base of every class with these members

        @property
        def priorities(self) -> Priorities | None: ...

    def _require_priorities(self, member: str) -> Priorities:
        priorities = self.priorities
        if priorities is None:
            raise AttributeError(f"{member}: this buffer keeps no priorities (buffer.priorities is None)")
        return priorities

    alpha = property(lambda self: self._require_priorities("alpha").alpha)
    eps = property(lambda self: self._require_priorities("eps").eps)
    weight_normalization = property(lambda self: self._require_priorities("weight_normalization").weight_normalization)
    max_priority = property(lambda self: self._require_priorities("max_priority").max_priority)

    @property
    def beta(self) -> float:
        return self._require_priorities("beta").beta

    @beta.setter
    def beta(self, value: float) -> None:
        self._require_priorities("beta").beta = value
