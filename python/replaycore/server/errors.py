"""The errors the replay server's clients raise, beside the buffer's own TypeError/ValueError."""

from __future__ import annotations


class RateLimiterTimeout(TimeoutError):
    """A sample or insert waited longer than its ``timeout`` for the rate limiter to allow it.

    The message names the call, the wait, the limiter's counters and the range they must reach.
    """


class ServerClosed(RuntimeError):
    """The server was closed (``ReplayServer.close``); every waiting and later call raises this."""


class ServerUnavailable(ConnectionError):
    """The server died and did not come back within ``reconnect_timeout`` (or cannot restart:
    it has no ``checkpoint_dir`` or its ``max_restarts`` are spent)."""


class StaleIncarnation(RuntimeError):
    """Internal: a writer's chunk was addressed to a server that has since restarted; the
    writer re-registers and resends (users never see this)."""
