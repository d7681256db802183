"""A replay server on Ray: many actors writing into one replaycore buffer, a learner sampling it.

* :class:`ReplayServer` holds one buffer (any of :func:`replaycore.make_buffer`'s samplers and
  options) in a Ray actor, with a rate limiter and scheduled checkpoints;
* :class:`Writer` is ``add`` / ``add_batch`` on an actor's side, in chunks;
* :class:`SampleStream` is ``sample`` on the learner's side, with prefetch;
* :func:`MinSize` and :func:`SampleToInsertRatio` are Reverb's rate limiters.

Needs the ``ray`` extra: ``pip install 'replaycore[ray]'``. The guide: docs/guide/server.md.
"""

from __future__ import annotations

import warnings
from typing import Any

try:
    import ray  # noqa: F401
except ImportError:
    raise ImportError("replaycore.server needs Ray: pip install 'replaycore[ray]'") from None

from replaycore.server.errors import RateLimiterTimeout, ServerClosed, ServerUnavailable
from replaycore.server.rate_limiter import MinSize, RateLimiter, SampleToInsertRatio
from replaycore.server.sampler import SampleStream
from replaycore.server.server import ReplayServer, ServerPriorities
from replaycore.server.writer import Writer

__all__ = [
    "MinSize",
    "RateLimiter",
    "RateLimiterTimeout",
    "ReplayServer",
    "SampleToInsertRatio",
    "ServerPriorities",
    "SampleStream",
    "ServerClosed",
    "ServerUnavailable",
    "Writer",
]


def __getattr__(name: str) -> Any:
    if name == "Sampler":  # its name until this release
        warnings.warn(
            "replaycore.server.Sampler is deprecated; it is replaycore.server.SampleStream",
            DeprecationWarning,
            stacklevel=2,
        )
        return SampleStream
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
