"""Snapshots of a buffer's contents, and rebuilding a buffer from one.

The buffers do not pickle, and their sampling RNG lives in C++. A snapshot holds the live
transitions (oldest first) and, for prioritized buffers, their priorities; :func:`rebuild`
adds them to a fresh buffer with a new seed. The trainer rebuilds at every checkpoint of an
uninterrupted run too, so a resumed run and an uninterrupted one see identical buffers.
What a rebuild does not carry: the replay counters (saved beside each checkpoint instead),
TER's sweep in progress (a new sweep starts) and PER's running maximum priority (it becomes the
largest live priority).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from replaycore import make_buffer
from replaycore.buffers.base import ReplayBuffer


def snapshot(buffer: ReplayBuffer) -> dict[str, np.ndarray]:
    """The live transitions of ``buffer``, oldest first. Cost: one gather of all of them."""
    index = np.arange(buffer.oldest_index, buffer.total_added, dtype=np.int64)
    contents = buffer.get(index) if len(index) else None
    arrays: dict[str, np.ndarray] = {}
    if contents is None:
        return arrays
    for name in ("obs", "action", "reward", "next_obs", "terminated", "truncated"):
        arrays[name] = np.asarray(getattr(contents, name))
    if hasattr(buffer, "priorities"):
        arrays["priority"] = np.asarray(buffer.priorities(index), dtype=np.float64)
    return arrays


def rebuild(name: str, arrays: dict[str, np.ndarray], **buffer_kwargs: Any) -> ReplayBuffer:
    """A new buffer ``make_buffer(name, **buffer_kwargs)`` holding the snapshot ``arrays``."""
    buffer = make_buffer(name, **buffer_kwargs)
    if not arrays:
        return buffer
    buffer.add_batch(arrays["obs"], arrays["action"], arrays["reward"], arrays["next_obs"], arrays["terminated"],
                     arrays["truncated"])
    if "priority" in arrays and hasattr(buffer, "priorities"):
        index = np.arange(buffer.oldest_index, buffer.total_added, dtype=np.int64)
        eps = float(getattr(buffer, "eps", 0.0))
        buffer.update_priorities(index, np.maximum(arrays["priority"] - eps, 0.0))
    return buffer


def save(path: Path, arrays: dict[str, np.ndarray], step: int) -> None:
    """Writes ``arrays`` (compressed) atomically, tagged with the checkpoint ``step``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(str(path) + ".tmp.npz")
    np.savez_compressed(tmp, step=np.int64(step), **arrays)
    tmp.replace(path)


def load(path: Path) -> tuple[dict[str, np.ndarray], int]:
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files if k != "step"}
        return arrays, int(data["step"])


def save_replay_counts(path: Path, buffer: ReplayBuffer, step: int) -> None:
    """Saves the buffer's replay counters (transition, state and state-action) and their keys,
    for the online sampling-distribution figures (thesis Appendix A)."""
    arrays: dict[str, np.ndarray] = {"step": np.int64(step)}
    for kind in ("transition", "state", "state_action"):
        try:
            arrays[f"{kind}_counts"] = np.asarray(buffer.replay_counts(kind))
            arrays[f"{kind}_keys"] = np.asarray(buffer.replay_keys(kind))
        except (ValueError, RuntimeError):  # e.g. a buffer built with track_states=False
            continue
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(str(path) + ".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    tmp.replace(path)
