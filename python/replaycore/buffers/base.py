"""The API every replaycore buffer shares; the subclasses only choose a sampler."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar, Literal, cast, overload

import inspect
import os

import numpy as np
from numpy.typing import ArrayLike

from replaycore import _validation as check
from replaycore._extension import _core
from replaycore.batch import Batch, SequenceBatch, Transitions
from replaycore.buffers.options import OPTIONS, STORAGE_DEFAULTS, options_read_by
from replaycore.buffers.priorities import Priorities
from replaycore.encoders import RandomProjection, StateEncoder

# import torch only when used
from replaycore.torch_output import TorchBatch, batch_to_torch, resolve_device, sequences_to_torch

# The core builds sample()'s Batch itself: no Python-level constructor call per sample.
_core._register_batch_type(Batch)

CountKind = Literal["transition", "state", "state_action"]


class ReplayBuffer:
    """A fixed-capacity FIFO replay buffer with a C++ core.

    Parameters
    ----------
    capacity:
        Maximum number of transitions; when full, adding evicts the oldest one.
    obs_shape:
        Shape of one observation.
    obs_dtype:
        ``np.uint8`` (default), ``np.bool_`` or ``np.float32``.
    obs_spec:
        Dict observations instead of ``obs_shape``/``obs_dtype`` (a gymnasium ``Dict`` space):
        a mapping of column names to ``(shape, dtype)``, for example
        ``{"observation": ((10,), np.float32), "desired_goal": ((3,), np.float32)}``. ``add``
        and ``add_batch`` then take dicts with exactly these keys, and ``sample`` and ``get``
        return ``obs`` and ``next_obs`` as dicts of arrays (of tensors with ``device=``). Each
        column reads back exactly as given; an observation whose columns all equal the same
        env's previous ``next_obs`` is stored once. With ``frame_stack``, the frames of the
        column ``frame_key`` stack.
    state_keys:
        With ``obs_spec``: the columns a state key reads (USR, USAR, TER and PSR key states by
        it), by name; ``None`` (the default) means every column. The encoder hashes or projects
        the named columns' values, side by side in this order.
    action_shape, action_dtype:
        One action: ``()`` and ``np.int64`` (the defaults) for a discrete action; ``(d,)`` and
        ``np.float32`` (or ``np.float64``) for continuous control; ``(d,)`` and ``np.int64`` for
        a multi-discrete action. Integer actions are ``>= 0``; real ones finite. A sampled
        ``Batch.action`` has shape ``(batch_size, *action_shape)``. USAR counts (state,
        action) pairs and needs integer actions.
    frame_stack, frame_axis:
        Observations that stack ``frame_stack`` frames along axis ``frame_axis`` (0, the default:
        ``(k, H, W)`` as gymnasium's ``FrameStackObservation`` gives them; -1: ``(H, W, k)`` as
        SB3's ``VecFrameStack``): each distinct frame is stored once, about ``frame_stack`` times
        less memory than whole observations, and every ``obs`` and ``next_obs`` still reads
        back byte for byte. ``1`` (the default) stores observations whole.
    frame_key:
        With ``obs_spec`` and ``frame_stack > 1``: the column whose frames stack (an image
        column, ``frame_axis`` being its axis); the other columns are stored per transition
        beside its frames.
    extra_spec:
        Extra per-step fields stored with each transition (a recurrent state, a behaviour
        log-probability): a mapping of names to ``(shape, dtype)`` as for ``obs_spec`` (shape
        ``()`` for a scalar), for example ``{"recurrent_state": ((2, 64), np.float32)}``.
        ``add`` and ``add_batch`` then take ``extra=``, a dict with exactly these keys, and
        ``Batch.extra``, ``Transitions.extra`` and ``SequenceBatch.extra`` return them as dicts
        of arrays (the stored transition's values; with ``n_step > 1`` the first step's).
        ``None`` (the default): none, and those fields are ``None``. They take ``capacity``
        times their bytes, reserved at construction (counted in :attr:`nbytes`).
    seed:
        Seed of the sampling RNG (and of the default encoder); ``None`` draws one.
    num_envs:
        Number of environments whose steps are added interleaved (a vector env adding one
        row per env with ``add_batch``). An observation that is the ``next_obs`` of the same
        env's previous step is then stored once.
    encoder:
        How observations become state keys: a :class:`~replaycore.RandomProjection` or
        :class:`~replaycore.ExactHash`. ``None`` means ``RandomProjection(seed=seed)``.
    track_states:
        Keep state and state-action keys (and their replay counts). Only the samplers that do
        not draw by state (UER, PER) may turn this off.
    **options:
        The sampler options (:meth:`option_names`; their defaults, checks and the samplers that
        read each are one table in the core, ``replaycore.buffers.options.OPTIONS``); an option
        this buffer's sampler does not read is a TypeError naming the buffers that take it.
        Every buffer takes ``n_step`` and ``gamma``: each sampled row's ``reward`` is the
        ``n_step``-step return ``sum_k gamma**k r_{t+k}`` of the drawn transition's episode, its ``next_obs`` and ``terminated`` those of the
        window's last step and ``discount`` ``gamma**m`` (``m`` steps summed). The window stops
        early at the episode's end (terminated: no bootstrap; truncated: bootstrap from the
        truncation's ``next_obs``) and at the env's newest transition. The sampler draws the
        first transition exactly as with ``n_step=1`` (docs/guide/samplers.md, *n-step returns*).
    """

    sampler: ClassVar[str] = ""  # the core sampler (replaycore._core.SAMPLERS)
    name: ClassVar[str] = ""  # the short name (make_buffer's, the command line's)
    # Defaults the signature states in the library's vocabulary where the core's differs.
    shown_defaults: ClassVar[dict[str, Any]] = {}
    __signature__: ClassVar[inspect.Signature]  # each subclass's, set by __init_subclass__

    def __init_subclass__(cls, **kwargs: Any) -> None:
        # The signature help() and inspect show: the common arguments, then the options the
        # sampler reads, keyword-only, with the core's defaults (buffers/options.py).
        super().__init_subclass__(**kwargs)
        common = [p for p in inspect.signature(ReplayBuffer.__init__).parameters.values() if p.kind != p.VAR_KEYWORD]
        types = {"real": float, "integer": int, "choice": str}
        own = [
            inspect.Parameter(
                name,
                inspect.Parameter.KEYWORD_ONLY,
                default=cls.shown_defaults.get(name, OPTIONS[name].default),
                annotation=types[OPTIONS[name].type],
            )
            for name in options_read_by(cls.sampler)
        ]
        cls.__signature__ = inspect.Signature(common[1:] + own)
        if "sampler" in cls.__dict__:
            _CLASSES.setdefault(cls.sampler, cls)  # the first class of a core sampler is its buffer

    @classmethod
    def option_names(cls) -> tuple[str, ...]:
        """The sampler options this buffer takes (``alpha``, ``n_step``, ...), in the core table's order."""
        return options_read_by(cls.sampler)

    @classmethod
    def draws_by_state(cls) -> bool:
        """Whether the sampler draws by state key (USR, USAR, PSR, TER), so keys every
        observation with its ``encoder`` and refuses ``track_states=False``."""
        return bool(_core.SAMPLERS[cls.sampler])

    @classmethod
    def sequences_refusal(cls) -> str | None:
        """Why :meth:`sample_sequences` refuses this buffer (TER), or None where it samples them;
        the core's reason, which its own refusal states."""
        return _core.SEQUENCES_REFUSED.get(cls.sampler)

    def _checked_options(self, options: dict[str, Any]) -> dict[str, Any]:
        # Types here, the options this sampler reads; the others go to the core as given, which
        # alone refuses them (and checks every range).
        own = self.option_names()
        return {name: OPTIONS[name].check(value) if name in own else value for name, value in options.items()}

    def __init__(
        self,
        capacity: int,
        obs_shape: tuple[int, ...] | int | None = None,
        obs_dtype: Any = np.uint8,
        seed: int | None = None,
        *,
        obs_spec: Mapping[str, tuple[Any, Any]] | None = None,
        state_keys: Sequence[str] | None = None,
        frame_key: str | None = None,
        extra_spec: Mapping[str, tuple[Any, Any]] | None = None,
        num_envs: int = 1,
        action_shape: tuple[int, ...] | int = STORAGE_DEFAULTS["action_shape"],
        action_dtype: Any = STORAGE_DEFAULTS["action_dtype"],
        frame_stack: int = STORAGE_DEFAULTS["frame_stack"],
        frame_axis: int = STORAGE_DEFAULTS["frame_axis"],
        encoder: StateEncoder | None = None,
        track_states: bool = True,
        **options: Any,
    ) -> None:
        # Types here; every range (capacity, obs_shape, num_envs, the options) once, in the core.
        capacity = check.integer("capacity", capacity)
        columns = None
        shape: tuple[int, ...]
        if obs_spec is not None:
            if obs_shape is not None:
                raise TypeError(
                    "obs_shape: give obs_shape (array observations) or obs_spec (dict observations), not both"
                )
            columns = check.obs_spec(obs_spec)
            shape, dtype = (), np.dtype(np.uint8)  # the core stores each observation's columns packed
        elif obs_shape is None:
            raise TypeError("obs_shape: expected the shape of one observation (or obs_spec for dict observations)")
        else:
            shape = check.obs_shape(obs_shape)
            dtype = check.obs_dtype(obs_dtype)
        key_columns = check.state_keys(state_keys)
        extra_columns = check.extra_spec(extra_spec)
        if key_columns is not None and columns is None:
            raise TypeError("state_keys: names columns of dict observations; give obs_spec too")
        action_dims = check.action_shape(action_shape)
        action_type = check.action_dtype(action_dtype)
        frame_stack = check.integer("frame_stack", frame_stack)
        frame_axis = check.integer("frame_axis", frame_axis)
        seed = check.seed(seed)
        num_envs = check.integer("num_envs", num_envs)
        options = self._checked_options(options)
        if frame_key is not None and not isinstance(frame_key, str):
            raise TypeError(f"frame_key: expected a column name (str) or None, got {type(frame_key).__name__}")
        stacked_name, stacked_shape = "obs_shape", shape
        if columns is not None and frame_key is not None:
            stacked_name = f"obs_spec[{frame_key!r}]"
            stacked_shape = next((s for name, s, _ in columns if name == frame_key), (0, 0))  # the core names a bad key
        if frame_stack > 1 and (columns is None or frame_key is not None) and len(stacked_shape) < 2:
            # The stack axis and at least one axis of a frame: stacking scalars saves nothing and
            # is most often a vector observation (CartPole's (4,)) given a frame_stack by mistake.
            raise ValueError(
                f"frame_stack: expected frames of at least one dimension, so an {stacked_name} of two or more "
                f"dimensions (stack axis and frame), got {stacked_name} {stacked_shape} with frame_stack={frame_stack}; "
                "vector observations take frame_stack=1"
            )
        if encoder is not None and not isinstance(encoder, StateEncoder):
            raise TypeError(
                f"encoder: expected replaycore.RandomProjection, replaycore.ExactHash or None, "
                f"got {type(encoder).__name__}"
            )
        if not track_states:
            if key_columns is not None:
                raise ValueError("state_keys: must be None when track_states=False")
            if encoder is not None:
                raise ValueError("encoder: must be None when track_states=False")
            if self.draws_by_state():
                raise ValueError(f"track_states: {self.name} draws by state and needs track_states=True")
        elif encoder is None:
            encoder = RandomProjection(seed=seed)
        try:
            self._core = _core.ReplayCore(
                sampler=self.sampler,
                capacity=capacity,
                obs_shape=list(shape),
                obs_dtype=dtype,
                num_envs=num_envs,
                seed=seed,
                encoder=encoder,
                action_shape=list(action_dims),
                action_dtype=action_type,
                frame_stack=frame_stack,
                frame_axis=frame_axis,
                obs_spec=columns,  # None for array observations
                state_keys=key_columns,
                frame_key=frame_key,
                extra_spec=extra_columns,  # None without extra columns
                **options,  # options not given keep the core's defaults
            )
        except TypeError as error:
            # The core alone refuses an option its sampler does not read (or that no sampler
            # has), naming it first; here it is said in the buffers' words, with the buffers
            # that take it.
            refused = str(error).split(":", 1)[0]
            if refused in options and refused not in self.option_names():
                refuse_option(type(self), refused)
            raise

    # -- adding ---------------------------------------------------------------------------
    def add(
        self,
        obs: ArrayLike | Mapping[str, ArrayLike],
        action: int | ArrayLike,
        reward: float,
        next_obs: ArrayLike | Mapping[str, ArrayLike],
        terminated: bool,
        truncated: bool = False,
        extra: Mapping[str, ArrayLike] | None = None,
    ) -> None:
        """Adds one transition. ``obs`` and ``next_obs`` must have ``obs_shape`` and ``obs_dtype``
        (with ``obs_spec``: dicts with exactly its keys, each value of its column's shape and dtype);
        ``action`` is an integer >= 0 (or, with an ``action_shape``, an array of that shape:
        integers >= 0, or finite reals for a floating ``action_dtype``), ``reward`` a finite
        real number, ``terminated`` and ``truncated`` bools. ``extra`` is required with
        ``extra_spec`` and refused without: a dict with exactly its keys, each value of its
        column's shape and dtype, checked as observations are (float32 values finite). Anything
        else raises TypeError or ValueError naming the argument, and the buffer is unchanged.

        ``terminated`` marks a true end of episode (the value of ``next_obs`` is 0);
        ``truncated`` marks a time limit, which is not terminal.
        """
        self._core.add(obs, action, reward, next_obs, terminated, truncated, extra)

    def add_batch(
        self,
        obs: ArrayLike | Mapping[str, ArrayLike],
        action: ArrayLike,
        reward: ArrayLike,
        next_obs: ArrayLike | Mapping[str, ArrayLike],
        terminated: ArrayLike,
        truncated: ArrayLike | None = None,
        extra: Mapping[str, ArrayLike] | None = None,
    ) -> None:
        """Adds a batch of transitions, in row order; every argument has the batch as its leading axis
        (``extra``: each column's values ``(batch, *shape)``).

        The same checks as :meth:`add`, on every row, before anything is added.
        """
        self._core.add_batch(obs, action, reward, next_obs, terminated, truncated, extra)

    # -- sampling -------------------------------------------------------------------------
    @overload
    def sample(self, batch_size: int, device: None = None) -> Batch: ...
    @overload
    def sample(self, batch_size: int, device: Any) -> TorchBatch: ...
    def sample(self, batch_size: int, device: Any = None) -> Batch | TorchBatch:
        """Draws ``batch_size`` transitions with this buffer's sampling strategy.

        Draws are with replacement, as in the peers (SB3, cpprb): a transition may appear
        more than once in a batch, and ``batch_size`` may exceed ``len(buffer)``.

        With ``device`` (``"cpu"``, ``"cuda"``, a ``torch.device``) the fields come back as
        torch tensors on it (:func:`replaycore.torch_output.batch_to_torch`: no copy on the CPU,
        pinned memory and a non-blocking transfer for CUDA); ``index`` stays numpy. A device
        that does not exist raises ValueError before anything is drawn.
        """
        target = None if device is None else resolve_device(device)  # checked before the RNG moves
        batch = cast(Batch, self._core.sample(batch_size))  # a Batch, built by the core (registered above)
        return batch if target is None else batch_to_torch(batch, target)

    def sample_sequences(
        self, batch_size: int, length: int, burn_in: int = 0, device: Any = None, pad: bool = True
    ) -> SequenceBatch:
        """Draws ``batch_size`` sequences of ``burn_in + length`` consecutive steps of one env, for
        recurrent agents (R2D2's burn-in steps first, then the ``length`` trained on).

        The buffer's sampler draws each sequence's first step as it draws one transition: UER
        uniformly over live transitions, USR (USAR) a state (state-action pair) uniformly and
        then one of its transitions, PER and PSR by the first transition's (its state's)
        priority, with its importance weight in ``weight``. TER refuses (ValueError): its
        backward sweep orders single transitions, not sequence starts. A sequence never crosses
        an episode boundary: it stops at its episode's last step or at the env's newest
        transition, and the rest of its row is zeros with ``mask`` false
        (:class:`~replaycore.SequenceBatch`). Every step of a sequence up to its mask is live.

        Each valid step counts as one replay of its transition (:meth:`replay_counts`).
        ``n_step`` does not apply: the steps are the stored transitions; compute multi-step
        targets along the sequence. ``update_priorities`` takes ``start`` to set the starts'
        priorities.

        ``batch_size`` and ``length`` are integers >= 1, ``burn_in`` an integer >= 0, with
        ``burn_in + length <= capacity``; anything else, or an empty buffer, raises TypeError or
        ValueError naming the argument before anything is drawn. With ``device``, the arrays
        but ``start`` come back as torch tensors on it
        (:func:`replaycore.torch_output.sequences_to_torch`).

        ``pad=False`` returns whole sequences only (``mask`` all true): a start whose
        ``burn_in + length`` steps do not all lie inside its episode as stored so far is
        rejected and the sampler draws again, so each start is the sampler's draw conditioned
        on a whole sequence (UER: uniform over the whole starts; PER: proportional to priority
        among them; USR: a state uniformly, then one of its transitions, conditioned likewise).
        A row then costs about ``1 / f`` draws, ``f`` the sampler's probability of drawing a
        whole start (its share of the live transitions for UER). ``weight`` stays each row's
        importance weight for the sampler's unconditioned draw; the conditioning scales every
        whole start's probability by the same ``1 / f``, so the ratio of two rows' weights is the
        conditioned distribution's (with ``weight_normalization="batch"``, each row is
        normalised over the draw it came from, the first ``batch_size`` draws or a redraw of
        the rejected rows). When ``1000 * batch_size`` draws do not fill every row, it raises
        ValueError saying so, with the RNG as before the call.
        """
        target = None if device is None else resolve_device(device)  # checked before the RNG moves
        sequences = SequenceBatch(*self._core.sample_sequences(batch_size, length, burn_in, pad))
        return sequences if target is None else sequences_to_torch(sequences, target)

    def update_sequence_priorities(
        self, start: ArrayLike, td_error: ArrayLike, mask: ArrayLike | None = None, eta: float = 0.9
    ) -> None:
        """R2D2's sequence priorities (Kapturowski et al., 2019): sets the priority of each
        sequence's start to ``eta * max_k |td_error[b, k]| + (1 - eta) * mean_k |td_error[b, k]|``
        over the row's steps where ``mask`` is true, plus ``eps`` (as :meth:`update_priorities`).

        ``start`` is :meth:`sample_sequences`' ``start`` (B,), ``td_error`` a (B, S) array of the
        steps trained on, and ``mask`` the bool (B, S) mask of those steps (for example
        ``sequences.mask[:, burn_in:]``; ``None``: every step). Masked-out errors are ignored,
        even when not finite. Since a sequence is drawn by its start's priority (PER; PSR by its
        start's state, whose priority is the mean of its transitions'), this makes sequences
        drawn by their sequence priority. A start given twice takes its last row's. Buffers
        without priorities check the input and change nothing. Every argument is checked (shapes,
        ``eta`` in [0, 1], at least one valid step per row, live starts, finite errors) before
        anything changes.
        """
        eta = check.real("eta", eta)
        if not 0.0 <= eta <= 1.0:
            raise ValueError(f"eta: expected a real number in [0, 1], got {eta}")
        errors = np.asarray(td_error)
        if (
            errors.ndim != 2
            or not np.issubdtype(errors.dtype, np.number)
            or np.issubdtype(errors.dtype, np.complexfloating)
        ):
            raise ValueError(
                f"td_error: expected a real (batch, steps) array, got shape {errors.shape} of {errors.dtype}"
            )
        starts = np.asarray(start)
        if starts.shape != (errors.shape[0],):
            raise ValueError(
                f"start: expected shape ({errors.shape[0]},), one start per row of td_error, got {starts.shape}"
            )
        if mask is None:
            valid = np.ones(errors.shape, dtype=bool)
        else:
            valid = np.asarray(mask)
            if valid.dtype != np.bool_:
                raise TypeError(f"mask: expected a bool array, got {valid.dtype}")
            if valid.shape != errors.shape:
                raise ValueError(f"mask: expected td_error's shape {errors.shape}, got {valid.shape}")
        counts = valid.sum(axis=1)
        if errors.shape[0] and not counts.all():
            raise ValueError(f"mask: expected at least one true step per row, row {int(np.argmin(counts))} has none")
        magnitudes = np.where(valid, np.abs(errors.astype(np.float64)), 0.0)
        priority = eta * magnitudes.max(axis=1, initial=0.0) + (1.0 - eta) * magnitudes.sum(axis=1) / np.maximum(
            counts, 1
        )
        self._core.update_priorities(starts, priority)

    def update_priorities(self, index: ArrayLike, td_error: ArrayLike) -> None:
        """Sets ``p_i = |td_error_i| + eps`` for the sampled ``index`` (``priorities.update``).

        Accepted and checked by every buffer, so a training loop can call it whatever the
        buffer; buffers without priorities (``priorities is None``) then change nothing.
        """
        self._core.update_priorities(index, td_error)

    # -- checkpoints ----------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> None:
        """Writes a checkpoint atomically: to a temporary file in the same folder, flushed to
        disk, then renamed over ``path``. A failed or interrupted save leaves an existing
        checkpoint at ``path`` untouched. Load it with :func:`replaycore.load`.

        The checkpoint holds the transitions, every index (state buckets, sum tree, graph and
        search frontier), the replay counters and the RNG state, so samples after loading are
        identical to samples without the save. A shared encoder is saved by its settings; the
        loaded buffer gets its own copy.
        """
        path = _path(path)
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise FileNotFoundError(f"path: cannot save to {path!r}: the folder {folder!r} does not exist")
        temporary = f"{path}.tmp-{os.getpid()}"
        try:
            self._core.save(temporary)
            with open(temporary, "rb") as written:
                os.fsync(written.fileno())
            os.replace(temporary, path)
        except BaseException:
            if os.path.exists(temporary):
                os.remove(temporary)
            raise

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ReplayBuffer:
        """Loads a checkpoint written by :meth:`save`; raises ValueError when the file holds
        another kind of buffer than ``cls`` (``ReplayBuffer.load`` accepts any kind)."""
        return load(path, expected=None if cls is ReplayBuffer else cls)

    def __reduce__(self):
        # Pickle goes through the checkpoint format (one copy of the data in memory).
        return from_bytes, (self._core.to_bytes(),)

    @classmethod
    def _wrap(cls, core: Any) -> ReplayBuffer:
        buffer = cls.__new__(cls)
        buffer._core = core
        return buffer

    # -- reading --------------------------------------------------------------------------
    def get(self, index: ArrayLike) -> Transitions:
        """The stored transitions with the given live indices."""
        return Transitions(*self._core.get(index))

    def replay_counts(self, kind: CountKind = "transition") -> np.ndarray:
        """How many times each live transition, state key or (state, action) key was sampled.

        ``"transition"``: one count per live transition, oldest first. ``"state"`` and
        ``"state_action"``: one count per live key, aligned with :meth:`replay_keys`. Every kind
        costs O(live transitions): the per-key counts are summed from the transitions' own
        (sampling only increments those), so call it per checkpoint or evaluation, not per step.
        """
        self._require_states(kind, "replay_counts")
        return self._core.replay_counts(kind)

    def replay_keys(self, kind: CountKind = "transition") -> np.ndarray:
        """The entries :meth:`replay_counts` counts: transition indices, or state / state-action keys."""
        self._require_states(kind, "replay_keys")
        return self._core.keys(kind)

    def state_keys(self, index: ArrayLike) -> np.ndarray:
        """The state keys (uint64) of the given live transitions."""
        self._require_states("state", "state_keys")
        return self._core.state_keys(index)

    def _require_states(self, kind: str, what: str) -> None:
        if kind in ("state", "state_action") and self._core.encoder is None:
            raise ValueError(f"{what}: needs state keys, but this buffer was built with track_states=False")

    def __len__(self) -> int:
        return len(self._core)

    @property
    def seed(self) -> int:
        """The seed the sampling RNG started from."""
        return self._core.seed

    @property
    def priorities(self) -> Priorities | None:
        """The priority capability (:class:`~replaycore.buffers.priorities.Priorities`: ``alpha``,
        ``beta``, ``eps``, ``max_priority``, ``update(index, td_error)``, ``values(index)``) when
        sampling follows priorities (PER, PSR, TER mixed with PER), else None. Training loops ask
        it rather than the class; a batch's ``weight`` are importance weights exactly when it is
        not None."""
        view = self.__dict__.get("_priorities_view")
        if view is None and self._core.has_priorities:
            view = self.__dict__["_priorities_view"] = Priorities(self._core)
        return view

    @property
    def has_priorities(self) -> bool:
        """``buffer.priorities is not None``."""
        return self._core.has_priorities

    @property
    def num_envs(self) -> int:
        return self._core.num_envs

    @property
    def n_step(self) -> int:
        """The most steps a sampled row's return sums (1: the stored transitions as they are)."""
        return self._core.options["n_step"]

    @property
    def gamma(self) -> float:
        """The discount of the n-step returns (a batch's ``discount`` is ``gamma**m``)."""
        return self._core.options["gamma"]

    @property
    def capacity(self) -> int:
        return self._core.capacity

    @property
    def obs_spec(self) -> dict[str, tuple[tuple[int, ...], np.dtype]] | None:
        """Dict observations' columns, name -> ``(shape, dtype)`` in column order; None for arrays."""
        spec = self._core.obs_spec
        return None if spec is None else {name: (tuple(shape), dtype) for name, shape, dtype in spec}

    @property
    def extra_spec(self) -> dict[str, tuple[tuple[int, ...], np.dtype]] | None:
        """The extra per-step columns, name -> ``(shape, dtype)`` in column order; None without."""
        spec = self._core.extra_spec
        return None if spec is None else {name: (tuple(shape), dtype) for name, shape, dtype in spec}

    @property
    def state_columns(self) -> tuple[str, ...] | None:
        """The columns state keys read (``state_keys=``), every column by default; None for arrays."""
        names = self._core.state_columns
        return None if names is None else tuple(names)

    @property
    def obs_shape(self) -> Any:
        """The shape of one observation; with ``obs_spec``, a dict of each column's shape."""
        spec = self.obs_spec
        return tuple(self._core.obs_shape) if spec is None else {name: shape for name, (shape, _) in spec.items()}

    @property
    def obs_dtype(self) -> Any:
        """The observations' dtype; with ``obs_spec``, a dict of each column's dtype."""
        spec = self.obs_spec
        return self._core.obs_dtype if spec is None else {name: dtype for name, (_, dtype) in spec.items()}

    @property
    def action_shape(self) -> tuple[int, ...]:
        return tuple(self._core.action_shape)

    @property
    def action_dtype(self) -> np.dtype:
        return self._core.action_dtype

    @property
    def encoder(self) -> StateEncoder | None:
        return self._core.encoder

    @property
    def num_states(self) -> int:
        """Distinct state keys among the live transitions."""
        self._require_states("state", "num_states")
        return self._core.num_states

    @property
    def num_state_actions(self) -> int:
        """Distinct (state key, action) pairs among the live transitions."""
        self._require_states("state_action", "num_state_actions")
        return self._core.num_state_actions

    @property
    def oldest_index(self) -> int:
        """Index of the oldest live transition; live indices are ``[oldest_index, total_added)``."""
        return self._core.oldest_index

    @property
    def total_added(self) -> int:
        return self._core.total_added

    @property
    def observation_bytes(self) -> int:
        """Bytes reserved for observations (each stored once where next_obs is the next obs)."""
        return self._core.observation_bytes

    @property
    def frame_stack(self) -> int:
        return self._core.frame_stack

    @property
    def frame_axis(self) -> int:
        return self._core.frame_axis

    @property
    def frame_key(self) -> str | None:
        """The dict observations' column whose frames stack (``frame_key=``); None without."""
        return self._core.frame_key

    @property
    def stored_frames(self) -> int:
        """Distinct frames held when ``frame_stack > 1`` (each stored once); 0 otherwise."""
        return self._core.stored_frames

    @property
    def nbytes(self) -> int:
        """Bytes the buffer's transition storage holds: observations (or frames and their
        references), the 32-byte records, any action column and the extra columns
        (``extra_spec``: capacity times their bytes). The state index, sum trees and
        TER's graph come on top (a few tens of bytes a transition)."""
        return self._core.nbytes

    @property
    def pooled_frames(self) -> int:
        """Observations stored outside the shared frame ring (next_obs at episode ends)."""
        return self._core.pooled_frames

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(capacity={self.capacity}, obs_shape={self.obs_shape}, "
            f"obs_dtype={self.obs_dtype}, size={len(self)})"
        )


def _path(path: Any) -> str:
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path: expected a str or os.PathLike, got {type(path).__name__} {path!r}")
    return os.fsdecode(path)


# -- the buffer classes by core sampler -------------------------------------------------
# Each buffer class registers itself here when it is defined (__init_subclass__), so the
# buffer layer finds a checkpoint's class, and the classes that take an option, without
# importing the table of samplers (registry.py), which imports the classes.
_CLASSES: dict[str, type[ReplayBuffer]] = {}


def _buffer_classes() -> list[type[ReplayBuffer]]:
    """The buffer classes, in the core's table order (kSamplers, SAMPLERS' order)."""
    order = list(_core.SAMPLERS)
    return sorted(_CLASSES.values(), key=lambda cls: order.index(cls.sampler))


def short_name(core: str) -> str:
    """The short name of the core sampler ``core``."""
    return _CLASSES[core].name


def core_sampler(argument: str, value: Any, accepted: tuple[str, ...]) -> str:
    """A sampler given by short name (``"per"``) or core name (``"prioritized"``) as its core
    name, which must be one of ``accepted``; ValueError naming ``argument`` otherwise."""
    if isinstance(value, str):
        cls = next((cls for cls in _buffer_classes() if value in (cls.name, cls.sampler)), None)
        if cls is not None and cls.sampler in accepted:
            return cls.sampler
    expected = ", ".join(repr(short_name(core)) for core in accepted)
    raise ValueError(f"{argument}: expected one of {expected}, got {value!r}")


def options_of(cls: type[ReplayBuffer]) -> frozenset[str]:
    """The keyword arguments ``cls`` takes: the common ones and its sampler's options."""
    common = {p for p in inspect.signature(ReplayBuffer.__init__).parameters if p not in ("self", "options")}
    return frozenset(common | set(cls.option_names()))


def refuse_option(cls: type[ReplayBuffer], name: str) -> None:
    """TypeError: ``cls`` takes no option ``name``; names the buffers that take it."""
    takers = [other.name for other in _buffer_classes() if name in options_of(other)]
    where = (
        f"{name} is an option of {', '.join(takers)}"
        if takers
        else f"expected some of {', '.join(sorted(options_of(cls)))}"
    )
    raise TypeError(f"{name}: {cls.name} ({cls.__name__}) takes no option {name!r}; {where}")


# -- checkpoints and pickles, loaded back into the right class ---------------------------
def _wrap(core: Any, expected: type[ReplayBuffer] | None) -> ReplayBuffer:
    cls = _CLASSES[core.sampler]
    if expected is not None and not issubclass(cls, expected):
        raise ValueError(
            f"the checkpoint holds a {cls.__name__} ({cls.name!r}), expected a {expected.__name__} ({expected.name!r})"
        )
    return cls._wrap(core)


def load(path: str | os.PathLike[str], expected: type[ReplayBuffer] | None = None) -> ReplayBuffer:
    """Loads a checkpoint written by ``buffer.save(path)`` as the buffer class it was saved from.

    A truncated or corrupted file, another format version or a file that is not a replaycore
    checkpoint raises ValueError and creates nothing.
    """
    path = _path(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"no checkpoint at {path!r}")
    return _wrap(_core.ReplayCore.load(path), expected)


def from_bytes(data: bytes) -> ReplayBuffer:
    """Inverse of pickling a buffer (``pickle.loads`` calls this)."""
    if not isinstance(data, bytes):
        raise TypeError(f"data: expected bytes, got {type(data).__name__}")
    return _wrap(_core.ReplayCore.from_bytes(data), None)
