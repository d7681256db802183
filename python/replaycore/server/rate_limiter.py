"""Rate limiting with Reverb's semantics (``reverb.rate_limiters``), over transitions.

A limiter is a frozen configuration; the server keeps its two counters, ``inserts`` (transitions
accepted) and ``samples`` (transitions sampled: a batch of B counts B), and checkpoints them.
With ``size = len(buffer)`` and ``spi = samples_per_insert``:

* an insert of n transitions may proceed iff ``size + n <= min_size_to_sample`` (stage 1: the
  buffer is still filling) or ``(inserts + n) * spi - samples <= max_diff``;
* a sample of n transitions may proceed iff ``size >= min_size_to_sample`` and
  ``inserts * spi - samples - n >= min_diff``.

These are Reverb's ``CanInsert`` and ``CanSample`` with a FIFO buffer's size for its
``inserts - deletes``. A call that may not proceed waits, server-side, until another call changes
the counters, the server closes (``ServerClosed``) or its timeout passes (``RateLimiterTimeout``).

Every check is O(1).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

from replaycore import _validation as check

__all__ = ["RateLimiter", "MinSize", "SampleToInsertRatio"]


@dataclass(frozen=True)
class RateLimiter:
    """Reverb's general limiter: ``samples_per_insert``, ``min_size_to_sample`` and the range
    ``[min_diff, max_diff]`` that ``inserts * samples_per_insert - samples`` stays in (module
    docstring). Build one with :func:`MinSize` or :func:`SampleToInsertRatio`."""

    samples_per_insert: float
    min_size_to_sample: int
    min_diff: float
    max_diff: float

    def __post_init__(self) -> None:
        spi = check.real("samples_per_insert", self.samples_per_insert)
        if not (spi > 0 and math.isfinite(spi)):
            raise ValueError(f"samples_per_insert: expected a finite real number > 0, got {spi}")
        check.positive_int("min_size_to_sample", self.min_size_to_sample)
        low = check.real("min_diff", self.min_diff)
        high = check.real("max_diff", self.max_diff)
        if math.isnan(low) or math.isnan(high) or not low < high:
            raise ValueError(f"min_diff, max_diff: expected min_diff < max_diff, got {low} and {high}")

    @property
    def window(self) -> float:
        """``max_diff - min_diff``: a chunk of n transitions and a batch of B need
        ``n * samples_per_insert + B <= window`` so that one of them can always proceed."""
        return self.max_diff - self.min_diff

    def can_insert(self, inserts: int, samples: int, size: int, n: int) -> bool:
        if size + n <= self.min_size_to_sample:
            return True
        return (inserts + n) * self.samples_per_insert - samples <= self.max_diff

    def can_sample(self, inserts: int, samples: int, size: int, n: int) -> bool:
        if size < self.min_size_to_sample:
            return False
        return inserts * self.samples_per_insert - samples - n >= self.min_diff

    def describe(self, inserts: int, samples: int, size: int) -> str:
        """The counters and the range, for error messages."""
        diff = inserts * self.samples_per_insert - samples
        return (
            f"inserts={inserts}, samples={samples}, size={size}, "
            f"inserts*samples_per_insert - samples = {diff:g} (allowed range [{self.min_diff:g}, {self.max_diff:g}], "
            f"min_size_to_sample={self.min_size_to_sample})"
        )


def MinSize(min_size_to_sample: int = 1) -> RateLimiter:  # noqa: N802 - Reverb's name
    """Sampling waits until the buffer holds ``min_size_to_sample`` transitions; nothing else is
    limited (Reverb's ``MinSize``)."""
    min_size_to_sample = check.positive_int("min_size_to_sample", min_size_to_sample)
    return RateLimiter(1.0, min_size_to_sample, -sys.float_info.max, sys.float_info.max)


def SampleToInsertRatio(  # noqa: N802 - Reverb's name
    samples_per_insert: float,
    min_size_to_sample: int,
    error_buffer: float | tuple[float, float],
) -> RateLimiter:
    """Keeps ``samples_per_insert`` sampled transitions per inserted one, within ``error_buffer``
    (Reverb's ``SampleToInsertRatio``).

    A number ``e`` gives the range ``spi * min_size_to_sample ± e`` for
    ``inserts * spi - samples``: the offset makes the ratio count only what happens after the
    buffer first holds ``min_size_to_sample`` transitions. A pair ``(min_diff, max_diff)`` is
    used as it is. The range must be at least ``2 * max(1, spi)`` wide and must not lie above
    ``spi * min_size_to_sample`` (both would block for ever, as in Reverb).
    """
    spi = check.real("samples_per_insert", samples_per_insert)
    if not (spi > 0 and math.isfinite(spi)):
        raise ValueError(f"samples_per_insert: expected a finite real number > 0, got {spi}")
    min_size_to_sample = check.positive_int("min_size_to_sample", min_size_to_sample)
    if isinstance(error_buffer, tuple):
        if len(error_buffer) != 2:
            raise ValueError(f"error_buffer: expected a number or a pair (min_diff, max_diff), got {error_buffer!r}")
        low, high = (check.real("error_buffer", v) for v in error_buffer)
    else:
        half = check.real("error_buffer", error_buffer)
        if not half > 0:
            raise ValueError(f"error_buffer: expected a real number > 0, got {half}")
        offset = spi * min_size_to_sample
        low, high = offset - half, offset + half
    if not high - low >= 2 * max(1.0, spi):
        raise ValueError(
            f"error_buffer: expected a range at least 2 * max(1, samples_per_insert) = {2 * max(1.0, spi):g} wide, "
            f"got [{low:g}, {high:g}]"
        )
    if low > spi * min_size_to_sample:
        raise ValueError(
            f"error_buffer: expected a range whose lower end is at most samples_per_insert * min_size_to_sample = "
            f"{spi * min_size_to_sample:g} (sampling would never start), got [{low:g}, {high:g}]"
        )
    return RateLimiter(spi, min_size_to_sample, low, high)
