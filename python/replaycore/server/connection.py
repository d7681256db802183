"""Calls into the server actor: unwrapping its errors, and waiting for a restarted server.

Ray reports an exception raised inside the actor as a ``RayTaskError`` that wraps it; the
clients re-raise the original (ValueError, TypeError, RateLimiterTimeout, ServerClosed, ...) so
that a bad argument reads the same as with a local buffer. A dead actor is a ``RayActorError``:
a restartable server is waited for (``ping`` until ``reconnect_timeout``), any other raises
ServerUnavailable at once.
"""

from __future__ import annotations

import time
from typing import Any, NoReturn

from replaycore.server.errors import ServerUnavailable

try:
    import ray
    from ray.exceptions import GetTimeoutError, RayActorError, RayTaskError
except ImportError:  # pragma: no cover - replaycore.server.__init__ names the extra first
    raise

_DEAD = (RayActorError,) + tuple(
    e for e in (getattr(ray.exceptions, "ActorUnavailableError", None),) if isinstance(e, type)
)


class ServerHandle:
    """What a :class:`~replaycore.server.Writer` and a :class:`~replaycore.server.SampleStream` are
    built on: :class:`~replaycore.server.ReplayServer` derives from it, so that the clients check
    their server without importing the module that builds them. The members they read:"""

    @property
    def actor(self) -> Any:
        raise NotImplementedError

    @property
    def spec(self) -> dict[str, Any]:
        raise NotImplementedError

    @property
    def rate_limiter(self) -> Any:
        raise NotImplementedError

    @property
    def restartable(self) -> bool:
        raise NotImplementedError


def is_dead(error: BaseException) -> bool:
    """Whether ``error`` says the actor (not the call) failed."""
    return isinstance(error, _DEAD)


def raise_cause(error: RayTaskError) -> NoReturn:
    """Re-raises the exception the actor raised, without Ray's wrapper."""
    cause = getattr(error, "cause", None)
    if isinstance(cause, BaseException):
        raise cause.with_traceback(None) from None
    raise error


def get(ref: Any, timeout: float | None = None) -> Any:
    """``ray.get(ref)`` with the actor's own exception re-raised (a dead actor's error stays Ray's)."""
    try:
        return ray.get(ref, timeout=timeout)
    except RayTaskError as error:
        raise_cause(error)


def wait_for_server(
    actor: Any, restartable: bool, reconnect_timeout: float | None, what: str, error: BaseException
) -> str:
    """Waits until the (restarted) actor answers ``ping``; returns its incarnation.

    Raises ServerUnavailable when the server cannot restart, or when it does not answer within
    ``reconnect_timeout`` seconds (None: waits for ever).
    """
    if not restartable:
        raise ServerUnavailable(
            f"{what}: the replay server died and cannot restart (it has no checkpoint_dir or max_restarts=0): {error}"
        ) from None
    start = time.monotonic()
    delay = 0.05
    while True:
        remaining = None if reconnect_timeout is None else reconnect_timeout - (time.monotonic() - start)
        if remaining is not None and remaining <= 0:
            raise ServerUnavailable(
                f"{what}: the replay server died and did not come back within reconnect_timeout={reconnect_timeout:g} s: "
                f"{error}"
            ) from None
        try:
            return ray.get(actor.ping.remote(), timeout=None if remaining is None else max(remaining, 0.05))
        except GetTimeoutError:
            continue
        except Exception as failure:  # noqa: BLE001 - a restarting or dead actor, told apart below
            if not is_dead(failure):
                raise
            if "max_restarts" in str(failure) and "restart" in str(failure) and "exhausted" in str(failure):
                raise ServerUnavailable(
                    f"{what}: the replay server died and used up its max_restarts: {failure}"
                ) from None
        time.sleep(delay)
        delay = min(delay * 2, 0.5)
