"""``ReplayServer``: the client handle of one replay server actor."""

from __future__ import annotations

import os
import warnings
from typing import Any

import numpy as np

import replaycore as rc
from replaycore import _validation as check
from replaycore.buffers.registry import BUFFERS
from replaycore.server import connection
from replaycore.server.actor import CONTROL_SLOTS, INSERT_SLOTS, SAMPLE_SLOTS, ServerActor
from replaycore.server.draws import Draw
from replaycore.server.rate_limiter import MinSize, RateLimiter
from replaycore.server.sampler import SampleStream
from replaycore.server.writer import Writer

import ray

_VALIDATION_CAPACITY = 256  # the local copy that checks the arguments holds at most this many transitions


class ReplayServer(connection.ServerHandle):
    """One replaycore buffer in a Ray actor, with a rate limiter and scheduled checkpoints.

    ``ReplayServer("usr", capacity=100_000, obs_shape=(10, 10, 4), seed=0)`` takes
    :func:`replaycore.make_buffer`'s arguments (any sampler and option) and starts the actor
    (``ray.init`` first to join a cluster; otherwise Ray starts a local one). The handle is
    picklable: pass it to actor processes, which build a :class:`Writer` on it. The learner
    builds a :class:`SampleStream`, or calls :meth:`sample` directly.

    Parameters
    ----------
    buffer:
        The sampler's name: ``uer``, ``per``, ``ter``, ``usr``, ``usar`` or ``psr``.
    rate_limiter:
        A :func:`MinSize` or :func:`SampleToInsertRatio` (default ``MinSize(1)``).
    checkpoint_dir:
        A folder for scheduled checkpoints. With it, a server that dies is restarted by Ray
        from the newest checkpoint, and writers resend what it does not hold.
    checkpoint_every, checkpoint_interval:
        Checkpoint after every ``checkpoint_every`` inserted transitions and/or every
        ``checkpoint_interval`` seconds (checked on insert). With a ``checkpoint_dir`` and
        neither given: every 60 s. A checkpoint is written by a forked child while the server
        goes on serving.
    durability:
        What an acknowledgement means (needs a ``checkpoint_dir``). ``"checkpoint"`` (the
        default): the chunk is applied; a crash loses what came after the newest checkpoint
        unless its writer is alive to resend it on its next call or ``flush()``. ``"log"``: the
        chunk is also in the write-ahead log in ``checkpoint_dir``, fsynced, before it is
        acknowledged (chunks arriving during one fsync share the next); a restart replays the
        log on top of the newest checkpoint, so no acknowledged chunk is lost, even when its
        writer died too.
    sequences:
        True to sample sequences (:meth:`sequences`): writers then send whole episodes, as with
        ``n_step > 1``, so that each episode's steps are consecutive transitions in the
        server's buffer (a sequence reads along them). A server with ``n_step > 1`` samples
        sequences without it.
    max_restarts:
        How often Ray restarts a dead server: default unlimited (-1) with a ``checkpoint_dir``, 0
        without (a restart without a checkpoint would come back empty, so it is refused).
    max_concurrent_inserts:
        Chunks the server holds at once, waiting or not (default 10,000); more wait in Ray's
        queue. Inserts, samples and control calls (stats, checkpoints, ...) have pools of their
        own, so no number of waiting inserts keeps a sample or a control call waiting.
    name, namespace:
        A Ray actor name, so that other drivers can :meth:`connect` to it.
    num_cpus, resources, actor_options:
        Ray's placement of the actor (``actor_options`` goes to ``.options()`` as it is).
    **buffer_kwargs:
        :func:`replaycore.make_buffer`'s keyword arguments, except ``num_envs``, which belongs
        to each :class:`Writer`.
    """

    def __init__(
        self,
        buffer: str = "uer",
        *,
        rate_limiter: RateLimiter | None = None,
        checkpoint_dir: str | os.PathLike[str] | None = None,
        checkpoint_every: int | None = None,
        checkpoint_interval: float | None = None,
        durability: str = "checkpoint",
        sequences: bool = False,
        max_restarts: int | None = None,
        max_concurrent_inserts: int = INSERT_SLOTS,
        name: str | None = None,
        namespace: str | None = None,
        num_cpus: float = 1,
        resources: dict[str, float] | None = None,
        actor_options: dict[str, Any] | None = None,
        **buffer_kwargs: Any,
    ) -> None:
        if not isinstance(buffer, str):
            raise TypeError(f"buffer: expected a string, got {type(buffer).__name__}")
        buffer = buffer.lower()
        if buffer not in BUFFERS:
            raise ValueError(f"buffer: expected one of {', '.join(BUFFERS)}, got {buffer!r}")
        if "num_envs" in buffer_kwargs:
            raise ValueError(
                "num_envs: expected it per writer (server.writer(num_envs=...)), not on the server, "
                f"got num_envs={buffer_kwargs['num_envs']!r}"
            )
        if rate_limiter is None:
            rate_limiter = MinSize(1)
        if not isinstance(rate_limiter, RateLimiter):
            raise TypeError(
                "rate_limiter: expected replaycore.server.MinSize(...) or SampleToInsertRatio(...), "
                f"got {type(rate_limiter).__name__}"
            )
        if checkpoint_dir is not None:
            if not isinstance(checkpoint_dir, (str, os.PathLike)):
                raise TypeError(
                    f"checkpoint_dir: expected a str, os.PathLike or None, got {type(checkpoint_dir).__name__}"
                )
            checkpoint_dir = os.path.abspath(os.fsdecode(checkpoint_dir))
        if durability not in ("checkpoint", "log"):
            raise ValueError(f"durability: expected 'checkpoint' or 'log', got {durability!r}")
        if durability == "log" and checkpoint_dir is None:
            raise ValueError(
                "durability: expected a checkpoint_dir for durability='log' (the log lives there), got none"
            )
        if not isinstance(sequences, (bool, np.bool_)):  # the form of draws.py's pad check
            raise TypeError(f"sequences: expected a bool, got {type(sequences).__name__} {sequences!r}")
        if checkpoint_every is not None:
            checkpoint_every = check.positive_int("checkpoint_every", checkpoint_every)
        checkpoint_interval = check.optional_positive_real("checkpoint_interval", checkpoint_interval)
        if checkpoint_dir is not None and checkpoint_every is None and checkpoint_interval is None:
            checkpoint_interval = 60.0
        if max_restarts is None:
            max_restarts = -1 if checkpoint_dir is not None else 0
        max_restarts = check.integer("max_restarts", max_restarts, minimum=-1)
        max_concurrent_inserts = check.positive_int("max_concurrent_inserts", max_concurrent_inserts)
        if max_restarts != 0 and checkpoint_dir is None:
            raise ValueError(
                f"max_restarts: expected 0 without a checkpoint_dir (a restarted server would be empty), got {max_restarts}"
            )
        # The buffer's own checks, here, on a small copy: the same errors as make_buffer.
        local = dict(buffer_kwargs)
        capacity = local.get("capacity")
        if (
            isinstance(capacity, (int, np.integer))
            and not isinstance(capacity, bool)
            and capacity > _VALIDATION_CAPACITY
        ):
            n_step = local.get("n_step", 1)
            local["capacity"] = max(_VALIDATION_CAPACITY, n_step if isinstance(n_step, int) else 1)
        probe = rc.make_buffer(buffer, **local)
        if rate_limiter.min_size_to_sample > buffer_kwargs["capacity"]:
            raise ValueError(
                f"rate_limiter: expected min_size_to_sample <= capacity = {buffer_kwargs['capacity']} "
                f"(sampling would never start), got {rate_limiter.min_size_to_sample}"
            )
        refusal = probe.sequences_refusal()
        if sequences and refusal:
            raise ValueError(
                f"sequences: '{buffer}' samples none ({refusal}); expected sequences=False or another buffer"
            )
        del probe
        options: dict[str, Any] = {
            "max_restarts": max_restarts,
            "max_task_retries": 0,  # the clients resend themselves, with sequence numbers
            "num_cpus": num_cpus,
        }
        if resources:
            options["resources"] = dict(resources)
        if name is not None:
            options["name"] = name
        if namespace is not None:
            options["namespace"] = namespace
        options.update(actor_options or {})
        actor: Any = (
            ray.remote(  # type: ignore[call-overload]  # Ray's stubs omit concurrency_groups
                concurrency_groups={"insert": max_concurrent_inserts, "sample": SAMPLE_SLOTS, "control": CONTROL_SLOTS}
            )(ServerActor)
            .options(**options)
            .remote(
                buffer,
                buffer_kwargs,
                rate_limiter,
                checkpoint_dir,
                checkpoint_every,
                checkpoint_interval,
                max_restarts != 0,
                durability,
                bool(sequences),
            )
        )
        self._attach(actor, connection.get(actor.spec.remote()))

    def _attach(self, actor: Any, spec: dict[str, Any]) -> None:
        self._actor = actor
        self._spec = spec

    @classmethod
    def connect(cls, name: str, namespace: str | None = None) -> ReplayServer:
        """The server started elsewhere with ``ReplayServer(..., name=name)``."""
        actor: Any = ray.get_actor(name, namespace=namespace)
        return cls._from_actor(actor, connection.get(actor.spec.remote()))

    @classmethod
    def _from_actor(cls, actor: Any, spec: dict[str, Any]) -> ReplayServer:
        server = cls.__new__(cls)
        server._attach(actor, spec)
        return server

    def __reduce__(self):
        return ReplayServer._from_actor, (self._actor, self._spec)

    # -- clients --------------------------------------------------------------------------
    def writer(self, **kwargs: Any):
        """A :class:`Writer` on this server (``num_envs``, ``chunk_size``, ...)."""
        return Writer(self, **kwargs)

    def sampler(self, batch_size: int, **kwargs: Any):
        """A :class:`SampleStream` of ``batch_size`` (``prefetch``, ``device``, ...)."""
        return SampleStream(self, batch_size, **kwargs)

    def sequences(self, batch_size: int, length: int, burn_in: int = 0, pad: bool = True, **kwargs: Any):
        """A :class:`SampleStream` of ``batch_size`` sequences of ``burn_in + length`` steps
        (``buffer.sample_sequences``, ``pad=False`` for whole sequences only; ``prefetch``,
        ``device``, ... as :meth:`sampler`)."""
        return SampleStream(self, batch_size, length=length, burn_in=burn_in, pad=pad, **kwargs)

    # -- calls ----------------------------------------------------------------------------
    def _call(self, method: str, *args: Any, reconnect_timeout: float | None = 60.0) -> Any:
        while True:
            try:
                return connection.get(getattr(self._actor, method).remote(*args))
            except Exception as error:  # noqa: BLE001
                if not connection.is_dead(error):
                    raise
                connection.wait_for_server(self._actor, self.restartable, reconnect_timeout, method, error)

    def sample(self, batch_size: int, *, timeout: float | None = 300.0):
        """One batch (a :class:`replaycore.Batch`), once the rate limiter allows it; waits at
        most ``timeout`` seconds (None: for ever), then raises RateLimiterTimeout."""
        batch_size = check.positive_int("batch_size", batch_size)
        timeout = check.optional_positive_real("timeout", timeout)
        return self._call("sample", batch_size, timeout)[1]

    def sample_sequences(
        self, batch_size: int, length: int, burn_in: int = 0, pad: bool = True, *, timeout: float | None = 300.0
    ):
        """One batch of sequences (a :class:`replaycore.SequenceBatch`, the buffer's
        ``sample_sequences``), once the rate limiter allows ``batch_size * (burn_in + length)``
        samples; the limiter counts its valid steps. Waits as :meth:`sample` does."""
        draw = Draw.sequences(batch_size, length, burn_in, pad)
        timeout = check.optional_positive_real("timeout", timeout)
        return self._call("draw", draw, timeout)[1]

    def update_priorities(self, index: Any, td_error: Any) -> int:
        """The buffer's ``update_priorities`` for the rows still live; returns how many."""
        return self._call("update_priorities", None, np.asarray(index), np.asarray(td_error))

    def update_sequence_priorities(self, start: Any, td_error: Any, mask: Any = None, eta: float = 0.9) -> int:
        """The buffer's ``update_sequence_priorities`` for the sequences whose start is still
        live; returns how many."""
        mask = None if mask is None else np.asarray(mask)
        return self._call("update_sequence_priorities", None, np.asarray(start), np.asarray(td_error), mask, eta)

    def set_beta(self, beta: float) -> None:
        """Deprecated: assign ``server.priorities.beta`` (or ``BetaSchedule.apply(server, step)``)."""
        warnings.warn(
            "ReplayServer.set_beta is deprecated; assign server.priorities.beta, as with a buffer",
            DeprecationWarning,
            stacklevel=2,
        )
        if self.priorities is not None:
            self.priorities.beta = beta
        else:
            check.real("beta", beta)

    def replay_counts(self, kind: str = "transition") -> np.ndarray:
        return self._call("replay_counts", kind)

    def replay_keys(self, kind: str = "transition") -> np.ndarray:
        return self._call("replay_keys", kind)

    def get(self, index: Any):
        """The stored transitions (a :class:`replaycore.Transitions`) with these live indices."""
        return self._call("get", np.asarray(index))

    def live_range(self) -> tuple[int, int]:
        """``(oldest_index, total_added)``: the live indices are ``range(*server.live_range())``."""
        return tuple(self._call("live_range"))  # type: ignore[return-value]

    def size(self) -> int:
        return self._call("size")

    def __len__(self) -> int:
        return self.size()

    def stats(self) -> dict[str, Any]:
        """Counters: ``inserts``, ``samples``, ``size``, ``insert_calls`` and
        ``inserted_chunks`` (a call carries one or more chunks), rates per second, ``insert_waits`` /
        ``sample_waits`` (calls the limiter held back) and their seconds, per-writer rows,
        ``checkpoints``, ``incarnation`` (new after each restart) and ``restored_from``."""
        return self._call("stats")

    def checkpoint(self) -> str:
        """Writes a checkpoint into ``checkpoint_dir`` now; returns its folder."""
        return self._call("checkpoint")

    def save(self, path: str | os.PathLike[str]) -> str:
        """Writes the buffer and the server's state (limiter counters, writers' sequence
        numbers) as a checkpoint folder under ``path``; returns the folder."""
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path: expected a str or os.PathLike, got {type(path).__name__}")
        return self._call("save", os.path.abspath(os.fsdecode(path)))

    def load(self, path: str | os.PathLike[str]) -> None:
        """Replaces the buffer and the server's state with the newest checkpoint under ``path``."""
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path: expected a str or os.PathLike, got {type(path).__name__}")
        self._call("load", os.path.abspath(os.fsdecode(path)))

    def close(self) -> None:
        """Refuses later calls and wakes every waiting sample and insert with ServerClosed
        (so no client stays blocked). The actor stays up until its handles are dropped."""
        try:
            connection.get(self._actor.close.remote())
        except Exception as error:  # noqa: BLE001 - closing a dead server is not an error
            if not connection.is_dead(error):
                raise

    def kill(self) -> None:
        """Ends the actor for good (no restart)."""
        ray.kill(self._actor, no_restart=True)

    # -- properties -----------------------------------------------------------------------
    @property
    def actor(self) -> Any:
        """The Ray actor handle."""
        return self._actor

    @property
    def spec(self) -> dict[str, Any]:
        """What clients need: the buffer's name, storage arguments, n_step, the limiter, ..."""
        return dict(self._spec)

    @property
    def rate_limiter(self) -> RateLimiter:
        return self._spec["limiter"]

    @property
    def durability(self) -> str:
        """``"checkpoint"`` or ``"log"`` (see the class docstring)."""
        return str(self._spec["durability"])

    @property
    def restartable(self) -> bool:
        return bool(self._spec["restartable"])

    @property
    def priorities(self) -> ServerPriorities | None:
        """The priority capability, as a buffer's ``priorities``: a :class:`ServerPriorities`
        when the server's buffer keeps priorities (PER, PSR, TER mixed with PER), else None."""
        return ServerPriorities(self) if self._spec["has_priorities"] else None

    @property
    def has_priorities(self) -> bool:
        """Deprecated: ``server.priorities is not None``."""
        warnings.warn(
            "ReplayServer.has_priorities is deprecated; use server.priorities is not None, as with a buffer",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.priorities is not None

    @property
    def n_step(self) -> int:
        return int(self._spec["n_step"])

    def __repr__(self) -> str:
        return f"ReplayServer({self._spec['buffer_name']!r}, capacity={self._spec['capacity']})"


class ServerPriorities:
    """A server's priority capability (``server.priorities``), as a buffer's
    :class:`replaycore.Priorities`: ``beta`` reads and sets the importance-weight exponent of
    the server's buffer (assign it to anneal it; ``BetaSchedule.apply(server, step)`` does), and
    ``update`` is the server's ``update_priorities``."""

    def __init__(self, server: ReplayServer) -> None:
        self._server = server

    @property
    def beta(self) -> float:
        return float(self._server._call("beta"))

    @beta.setter
    def beta(self, value: float) -> None:
        self._server._call("set_beta", check.real("beta", value))

    def update(self, index: Any, td_error: Any) -> int:
        """The server's ``update_priorities``: the rows still live; returns how many."""
        return self._server.update_priorities(index, td_error)
