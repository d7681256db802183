"""The server's checkpoint folders: the buffer's own checkpoint plus the server's state.

A folder ``root`` holds numbered checkpoints and a pointer to the newest complete one::

    root/LATEST                 "ckpt-000007"   (written to a temporary file, fsynced, renamed)
    root/ckpt-000007/buffer.rcb the buffer's checkpoint (ReplayBuffer.save: atomic, checksummed)
    root/ckpt-000007/server.pkl the limiter's counters, each writer's last applied chunk, stats

A checkpoint is written into ``ckpt-000007.tmp`` and renamed once both files are on disk, then
LATEST is replaced. So LATEST always names a complete pair: a crash at any point leaves the
previous checkpoint readable. The two newest checkpoints are kept; older ones are removed.
"""

from __future__ import annotations

import os
import pickle
import shutil
from typing import Any

import replaycore as rc
from replaycore.buffers.base import ReplayBuffer

FORMAT = "replaycore-server-checkpoint"
VERSION = 1
_KEEP = 2


def _fsync_path(path: str) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _write_atomic(path: str, data: bytes) -> None:
    temporary = f"{path}.tmp-{os.getpid()}"
    with open(temporary, "wb") as out:
        out.write(data)
        out.flush()
        os.fsync(out.fileno())
    os.replace(temporary, path)


def latest(root: str) -> str | None:
    """The folder of the newest complete checkpoint under ``root``, or None."""
    pointer = os.path.join(root, "LATEST")
    if not os.path.isfile(pointer):
        return None
    with open(pointer, encoding="utf-8") as handle:
        name = handle.read().strip()
    folder = os.path.join(root, name)
    return folder if os.path.isdir(folder) else None


def write(root: str, buffer: ReplayBuffer, state: dict[str, Any]) -> str:
    """Writes a new checkpoint of ``buffer`` and ``state`` under ``root``; returns its folder."""
    os.makedirs(root, exist_ok=True)
    current = latest(root)
    number = 0 if current is None else int(os.path.basename(current).split("-")[1]) + 1
    name = f"ckpt-{number:06d}"
    staging = os.path.join(root, f"{name}.tmp")
    if os.path.exists(staging):
        shutil.rmtree(staging)
    os.makedirs(staging)
    buffer.save(os.path.join(staging, "buffer.rcb"))
    _write_atomic(
        os.path.join(staging, "server.pkl"),
        pickle.dumps({"format": FORMAT, "version": VERSION, **state}, protocol=pickle.HIGHEST_PROTOCOL),
    )
    _fsync_path(staging)
    folder = os.path.join(root, name)
    os.replace(staging, folder)
    _fsync_path(root)
    _write_atomic(os.path.join(root, "LATEST"), name.encode())
    _fsync_path(root)
    _prune(root, keep_from=number - _KEEP + 1)
    return folder


def read(folder: str) -> tuple[ReplayBuffer, dict[str, Any]]:
    """The buffer and the server state of the checkpoint in ``folder``."""
    path = os.path.join(folder, "server.pkl")
    with open(path, "rb") as handle:
        state = pickle.load(handle)
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise ValueError(f"path: {folder!r} is not a replaycore server checkpoint")
    if state.get("version") != VERSION:
        raise ValueError(f"path: {folder!r} has server checkpoint version {state.get('version')}, expected {VERSION}")
    return rc.load(os.path.join(folder, "buffer.rcb")), state


def _prune(root: str, keep_from: int) -> None:
    for entry in os.listdir(root):
        if not entry.startswith("ckpt-"):
            continue
        stem = entry.split(".")[0]
        try:
            number = int(stem.split("-")[1])
        except (IndexError, ValueError):
            continue
        if number < keep_from:
            shutil.rmtree(os.path.join(root, entry), ignore_errors=True)
