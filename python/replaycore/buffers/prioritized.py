"""PER: prioritized experience replay (Schaul et al., 2016; thesis Definition 4.2)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from replaycore import _validation as check
from replaycore.buffers.base import ReplayBuffer


class PrioritizedReplay(ReplayBuffer):
    """Samples transition i with ``P(i) = p_i^alpha / sum_k p_k^alpha``, ``p_i = |delta_i| + eps``.

    Batches are stratified over the sum tree. New transitions get the largest priority seen
    so far (1.0 at first). Weights are ``(N P(i))^-beta`` divided by the largest weight any live
    transition could get (the one with the smallest priority). Anneal ``beta`` by assigning
    ``buffer.beta``.

    The sum tree keeps ``p_i^alpha`` as float32 (24-bit relative precision per transition;
    every sum above them is float64), so ``update_priorities`` refuses a ``td_error`` whose
    ``(|td_error| + eps)^alpha`` exceeds 3.4e38. ``priorities()`` returns the exact float64
    ``p_i``.
    """

    sampler = "prioritized"
    name = "per"

    def __init__(
        self,
        capacity: int,
        obs_shape: tuple[int, ...] | int,
        obs_dtype: Any = np.uint8,
        seed: int | None = None,
        *,
        alpha: float = 0.6,
        beta: float = 0.4,
        eps: float = 1e-6,
        **common: Any,
    ) -> None:
        options = {
            **common.pop("_options", {}),
            "alpha": check.real("alpha", alpha, 0.0),
            "beta": check.real("beta", beta, 0.0),
            "eps": check.real("eps", eps, 0.0, low_open=True),
        }
        super().__init__(capacity, obs_shape, obs_dtype, seed, _options=options, **common)

    @property
    def alpha(self) -> float:
        return self._core.options["alpha"]

    @property
    def eps(self) -> float:
        return self._core.options["eps"]

    @property
    def beta(self) -> float:
        return self._core.beta

    @beta.setter
    def beta(self, value: float) -> None:
        self._core.beta = check.real("beta", value, 0.0)

    @property
    def max_priority(self) -> float:
        return self._core.max_priority

    def priorities(self, index: ArrayLike) -> np.ndarray:
        """The raw priorities ``p_i`` of live transitions."""
        return self._core.priorities(index)
