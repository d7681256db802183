"""Containers returned by the buffers."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Batch(NamedTuple):
    """A sampled batch. Every field has the batch size as its leading axis.

    ``weight`` is the importance-sampling weight (1.0 where the sampler has no correction);
    ``index`` identifies each transition for :meth:`update_priorities`.
    """

    obs: np.ndarray
    action: np.ndarray
    reward: np.ndarray
    next_obs: np.ndarray
    terminated: np.ndarray
    weight: np.ndarray
    index: np.ndarray


class Transitions(NamedTuple):
    """Stored transitions read back by index (``buffer.get(index)``)."""

    obs: np.ndarray
    action: np.ndarray
    reward: np.ndarray
    next_obs: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
