"""Type stubs of replaycore's compiled core (pybind11), written by hand.

tests/test_stubs.py runs mypy's stubtest against the built module, so a method or property
added to, renamed in or removed from the bindings fails the tests until this file follows.
Arrays are ``(batch, *obs_shape)`` in the buffer's observation dtype where typed ``NDArray[Any]``.
"""

from collections.abc import Mapping, Sequence
from typing import Any, SupportsFloat, SupportsIndex, SupportsInt, type_check_only

import numpy as np
from numpy.typing import ArrayLike, NDArray

_Int = SupportsInt | SupportsIndex
_Float = SupportsFloat | SupportsIndex

# One array of observations, or a dict of one per column (dict observations).
_Observations = NDArray[Any] | dict[str, NDArray[Any]]
# One array per extra column (extra_spec), or None for a buffer without extra columns.
_Extra = dict[str, NDArray[Any]] | None
# (obs, action, reward, next_obs, terminated, weight, index, discount, extra): a replaycore.Batch
# once _register_batch_type(Batch) ran (replaycore.buffers.base does it on import).
_Sample = tuple[
    _Observations,
    NDArray[np.int64],
    NDArray[np.float32],
    _Observations,
    NDArray[np.bool_],
    NDArray[np.float32],
    NDArray[np.int64],
    NDArray[np.float32],
    _Extra,
]
# (obs, action, reward, next_obs, terminated, truncated, extra), as replaycore.Transitions.
_Stored = tuple[
    _Observations,
    NDArray[np.int64],
    NDArray[np.float32],
    _Observations,
    NDArray[np.bool_],
    NDArray[np.bool_],
    _Extra,
]

checkpoint_version: int  # the checkpoint format this build writes
oldest_checkpoint_version: int  # the oldest format it reads

@type_check_only
class _Pybind11Type(type):
    """Stands for pybind11_builtins.pybind11_type, the metaclass of every class below."""

class StateEncoder(metaclass=_Pybind11Type):
    """Maps observations to 64-bit state keys; bound to one observation size on first use.

    Not constructible itself (TypeError "No constructor defined!"): use a subclass.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None: ...
    def encode(self, observations: ArrayLike) -> NDArray[np.uint64]: ...
    @property
    def features(self) -> int: ...

class RandomProjection(StateEncoder):
    def __init__(self, dim: _Int = 3, decimals: _Int = 6, seed: _Int | None = None) -> None: ...
    @property
    def dim(self) -> int: ...
    @property
    def decimals(self) -> int: ...
    @property
    def seed(self) -> int: ...
    @property
    def matrix(self) -> NDArray[np.float64]: ...
    def __getstate__(self, /) -> tuple[int, int, int]: ...
    def __setstate__(self, state: tuple[int, int, int], /) -> None: ...

class ExactHash(StateEncoder):
    def __init__(self) -> None: ...
    def __getstate__(self, /) -> tuple[()]: ...
    def __setstate__(self, state: tuple[()], /) -> None: ...

class ReplayCore(metaclass=_Pybind11Type):
    """The C++ replay buffer behind replaycore's buffer classes."""

    def __init__(
        self,
        sampler: str,
        capacity: _Int,
        obs_shape: Sequence[_Int],
        obs_dtype: Any,
        num_envs: _Int,
        seed: _Int,
        encoder: StateEncoder | None,
        action_shape: Sequence[_Int] = (),
        action_dtype: Any = "int64",
        frame_stack: _Int = 1,
        frame_axis: _Int = 0,
        # Dict observations: [(name, shape, dtype)] columns (obs_shape then []), and the names of
        # the columns state keys read (None: every column).
        obs_spec: Sequence[tuple[str, Sequence[_Int], Any]] | None = None,
        state_keys: Sequence[str] | None = None,
        frame_key: str | None = None,
        # Extra per-step columns: [(name, shape, dtype)], None for none.
        extra_spec: Sequence[tuple[str, Sequence[_Int], Any]] | None = None,
        *,
        # The sampler options (OPTIONS, the core's option table, in its order); a sampler
        # refuses the options it does not read.
        # BEGIN GENERATED: options (scripts/generate.py, from OPTIONS)
        alpha: _Float = 0.6,
        beta: _Float = 0.4,
        eps: _Float = 1e-06,
        mix_ratio: _Float = 0.5,
        mix_with: str = "prioritized",
        n_initial: _Int = 8,
        max_predecessors: _Int = 1,
        n_step: _Int = 1,
        gamma: _Float = 0.99,
        weight_normalization: str = "memory",
        # END GENERATED
    ) -> None: ...
    def add(
        self,
        obs: ArrayLike | Mapping[str, ArrayLike],
        action: _Int | ArrayLike,
        reward: _Float,
        next_obs: ArrayLike | Mapping[str, ArrayLike],
        terminated: bool,
        truncated: bool = False,
        extra: Mapping[str, ArrayLike] | None = None,
    ) -> None: ...
    def add_batch(
        self,
        obs: ArrayLike | Mapping[str, ArrayLike],
        action: ArrayLike,
        reward: ArrayLike,
        next_obs: ArrayLike | Mapping[str, ArrayLike],
        terminated: ArrayLike,
        truncated: ArrayLike | None = None,
        extra: Mapping[str, ArrayLike] | None = None,
    ) -> None: ...
    def sample(self, batch_size: _Int) -> _Sample: ...
    # sample() plus hindsight goals: (batch, goal index per row (-1: kept as stored), the goals'
    # next_obs, or None when achieved_key/desired_key name the columns the core relabels itself).
    def sample_with_goals(
        self,
        batch_size: _Int,
        strategy: str,
        relabel_count: _Int,
        achieved_key: str | None = None,
        desired_key: str | None = None,
    ) -> tuple[_Sample, NDArray[np.int64], Any]: ...
    # Sequences: (obs, action, reward, next_obs, terminated, truncated, mask, weight, start, extra),
    # the per-step fields (batch_size, burn_in + length, ...), weight and start (batch_size,).
    # pad=False: whole sequences only, the rejected starts drawn again.
    def sample_sequences(
        self, batch_size: _Int, length: _Int, burn_in: _Int = 0, pad: bool = True
    ) -> tuple[Any, ...]: ...
    # The episodes of live indices: (first live index, last index so far, finished).
    def episodes(self, index: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]: ...
    def truncate_episodes(self) -> int: ...
    def update_priorities(self, index: ArrayLike, td_error: ArrayLike) -> None: ...
    def priorities(self, index: ArrayLike) -> NDArray[np.float64]: ...
    def replay_counts(self, kind: str) -> NDArray[np.int64]: ...
    def keys(self, kind: str) -> NDArray[np.uint64]: ...
    def state_keys(self, index: ArrayLike) -> NDArray[np.uint64]: ...
    def get(self, index: ArrayLike) -> _Stored: ...
    def save(self, path: str) -> None: ...
    @staticmethod
    def load(path: str) -> ReplayCore: ...
    def to_bytes(self) -> bytes: ...
    @staticmethod
    def from_bytes(data: bytes) -> ReplayCore: ...
    def __len__(self) -> int: ...
    @property
    def options(self) -> dict[str, Any]: ...
    @property
    def sampler(self) -> str: ...
    @property
    def obs_spec(self) -> list[tuple[str, tuple[int, ...], np.dtype[Any]]] | None: ...
    @property
    def extra_spec(self) -> list[tuple[str, tuple[int, ...], np.dtype[Any]]] | None: ...
    @property
    def state_columns(self) -> list[str] | None: ...
    @property
    def seed(self) -> int: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def capacity(self) -> int: ...
    @property
    def obs_shape(self) -> tuple[int, ...]: ...
    @property
    def obs_dtype(self) -> np.dtype[Any]: ...
    @property
    def action_shape(self) -> tuple[int, ...]: ...
    @property
    def action_dtype(self) -> np.dtype[Any]: ...
    @property
    def frame_stack(self) -> int: ...
    @property
    def frame_axis(self) -> int: ...
    @property
    def frame_key(self) -> str | None: ...
    @property
    def stored_frames(self) -> int: ...
    @property
    def nbytes(self) -> int: ...
    @property
    def beta(self) -> float: ...
    @beta.setter
    def beta(self, value: _Float) -> None: ...
    @property
    def has_priorities(self) -> bool: ...
    @property
    def max_priority(self) -> float: ...
    @property
    def num_states(self) -> int: ...
    @property
    def num_state_actions(self) -> int: ...
    @property
    def num_terminal_states(self) -> int: ...
    @property
    def graph_nodes(self) -> int: ...
    @property
    def graph_edges(self) -> int: ...
    @property
    def oldest_index(self) -> int: ...
    @property
    def total_added(self) -> int: ...
    @property
    def pooled_frames(self) -> int: ...
    @property
    def observation_bytes(self) -> int: ...
    @property
    def encoder(self) -> StateEncoder | None: ...

# The option table (kOptions in cpp/replaycore/options.cpp), in its order: name -> {"type",
# "default", "choices", "samplers" (the core samplers that read it), "bits"}; DEFAULTS: name ->
# default. scripts/generate.py writes ReplayCore.__init__'s option keywords above from them.
OPTIONS: dict[str, dict[str, Any]]
DEFAULTS: dict[str, Any]
STORAGE_DEFAULTS: dict[str, Any]
# Sampler name -> whether it draws by state key (the C++ table kSamplers, in its order).
SAMPLERS: dict[str, bool]
# Sampler name -> why it draws no sequences, for the samplers that draw none (kSamplers' field).
SEQUENCES_REFUSED: dict[str, str]

def flags(value: Any, rows: int, name: str) -> NDArray[np.bool_]: ...
def _register_batch_type(batch_type: type) -> None:
    """Makes ReplayCore.sample return this 9-field named tuple type (replaycore.batch.Batch)."""
