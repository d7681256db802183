"""Argument checks shared by the buffer constructors.

Each raises TypeError for a value of the wrong type and ValueError for a value out of range,
naming the argument, what was expected and what was given.
"""

from __future__ import annotations

import numbers
import secrets
from typing import Any

import numpy as np

OBS_DTYPES = (np.dtype(np.uint8), np.dtype(np.bool_), np.dtype(np.float32))


def integer(name: str, value: Any, minimum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name}: expected an integer, got {type(value).__name__} {value!r}")
    value = int(value)
    if minimum is not None and value < minimum:
        raise ValueError(f"{name}: expected an integer >= {minimum}, got {value}")
    return value


def real(name: str, value: Any, low: float, high: float = float("inf"), low_open: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name}: expected a real number, got {type(value).__name__} {value!r}")
    value = float(value)
    too_low = value <= low if low_open else value < low
    if too_low or value > high or value != value:
        bracket = "(" if low_open else "["
        raise ValueError(f"{name}: expected a number in {bracket}{low}, {high}], got {value}")
    return value


def obs_shape(value: Any) -> tuple[int, ...]:
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        value = (value,)
    try:
        shape = tuple(value)
    except TypeError:
        raise TypeError(f"obs_shape: expected a tuple of positive integers, got {value!r}") from None
    if not shape:
        raise ValueError("obs_shape: expected at least one dimension, got ()")
    for dim in shape:
        if isinstance(dim, bool) or not isinstance(dim, numbers.Integral):
            raise TypeError(f"obs_shape: expected a tuple of positive integers, got {value!r}")
        if dim <= 0:
            raise ValueError(f"obs_shape: expected positive dimensions, got {shape}")
    return tuple(int(d) for d in shape)


def obs_dtype(value: Any) -> np.dtype:
    try:
        dtype = np.dtype(value)
    except TypeError:
        raise TypeError(f"obs_dtype: expected uint8, bool or float32, got {value!r}") from None
    if dtype not in OBS_DTYPES:
        raise TypeError(f"obs_dtype: expected uint8, bool or float32, got {dtype}")
    return dtype


def seed(value: Any) -> int:
    """A seed in [0, 2**63); None draws one from the operating system."""
    if value is None:
        return secrets.randbits(63)
    value = integer("seed", value, minimum=0)
    if value >= 2**64:
        raise ValueError(f"seed: expected an integer < 2**64, got {value}")
    return value


def choice(name: str, value: Any, options: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in options:
        raise ValueError(f"{name}: expected one of {', '.join(map(repr, options))}, got {value!r}")
    return value
