"""How gymnasium spaces map onto replaycore's storage: one observation shape and dtype, one integer action.

replaycore stores observations as uint8, bool or float32 and one int64 action per transition.
Observations are stored losslessly where those dtypes can hold them; float16/float64 boxes
become float32, the precision SB3's policies compute in anyway.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

# Largest integer magnitude float32 holds exactly.
_FLOAT32_EXACT = 2**24


def _integers_fit(low: Any, high: Any, top: int) -> bool:
    return bool(np.all(np.asarray(low) >= -top) and np.all(np.asarray(high) <= top))


def observation_layout(space: spaces.Space) -> tuple[tuple[int, ...], np.dtype]:
    """The ``(obs_shape, obs_dtype)`` replaycore stores observations of ``space`` with.

    The shape is the one SB3 gives observations of that space in its buffers: a Box's shape,
    ``(1,)`` for Discrete, ``(len(nvec),)`` for MultiDiscrete, a MultiBinary's shape.
    """
    if isinstance(space, spaces.Box):
        dtype = np.dtype(space.dtype)
        if dtype in (np.dtype(np.uint8), np.dtype(np.bool_), np.dtype(np.float32)):
            return tuple(space.shape), dtype
        if dtype.kind == "f":
            return tuple(space.shape), np.dtype(np.float32)
        if dtype.kind in "iu" and _integers_fit(space.low, space.high, _FLOAT32_EXACT):
            return tuple(space.shape), np.dtype(np.float32)
        raise TypeError(
            f"observation_space: expected a Box of uint8, bool, float or integers within +-2**24, got {space}"
        )
    if isinstance(space, spaces.Discrete):
        low, high = int(space.start), int(space.start) + int(space.n) - 1
        if low >= 0 and high <= 255:
            return (1,), np.dtype(np.uint8)
        if _integers_fit(np.array(low), np.array(high), _FLOAT32_EXACT):
            return (1,), np.dtype(np.float32)
        raise TypeError(f"observation_space: expected a Discrete space with values within +-2**24, got {space}")
    if isinstance(space, spaces.MultiBinary):
        return tuple(space.shape), np.dtype(np.bool_)
    if isinstance(space, spaces.MultiDiscrete):
        if space.nvec.ndim != 1:
            raise TypeError(f"observation_space: expected a one-dimensional MultiDiscrete space, got {space}")
        lowest, highest = space.start, space.start + space.nvec - 1
        if np.all(lowest >= 0) and np.all(highest <= 255):
            return (len(space.nvec),), np.dtype(np.uint8)
        if _integers_fit(lowest, highest, _FLOAT32_EXACT):
            return (len(space.nvec),), np.dtype(np.float32)
        raise TypeError(f"observation_space: expected MultiDiscrete values within +-2**24, got {space}")
    raise TypeError(
        "observation_space: expected a gymnasium Box, Discrete, MultiBinary or MultiDiscrete space "
        f"(dict observations need SB3's DictReplayBuffer), got {type(space).__name__}"
    )


def check_action_space(space: spaces.Space) -> None:
    """replaycore stores one integer action per transition, so only Discrete action spaces fit."""
    if not isinstance(space, spaces.Discrete):
        raise TypeError(
            "action_space: expected a gymnasium Discrete space (replaycore stores one integer action "
            f"per transition), got {space}"
        )
