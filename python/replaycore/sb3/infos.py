"""Reading time-limit truncations out of the ``infos`` a training loop passes to ``add``."""

from __future__ import annotations

from typing import Any

import numpy as np

TIMEOUT_KEY = "TimeLimit.truncated"


def truncation_flags(infos: Any, n_envs: int) -> np.ndarray:
    """Which of the ``n_envs`` steps ended by a time limit, as a bool array of shape ``(n_envs,)``.

    ``infos`` is either SB3's list of one dict per env (a step ended by a time limit has
    ``info["TimeLimit.truncated"] = True``), or a gymnasium vector env's dict of arrays, where
    ``infos["TimeLimit.truncated"][i]`` counts only where the mask ``infos["_TimeLimit.truncated"][i]``
    is set. A missing key means no truncation; ``None`` means no infos at all.
    """
    if infos is None:
        return np.zeros(n_envs, dtype=bool)
    if isinstance(infos, dict):
        if TIMEOUT_KEY not in infos:
            return np.zeros(n_envs, dtype=bool)
        flags = _per_env(infos[TIMEOUT_KEY], n_envs, f"infos[{TIMEOUT_KEY!r}]")
        mask_key = "_" + TIMEOUT_KEY
        if mask_key in infos:
            flags &= _per_env(infos[mask_key], n_envs, f"infos[{mask_key!r}]")
        return flags
    try:
        per_env = list(infos)
    except TypeError:
        raise TypeError(
            f"infos: expected a list of one dict per env or a gymnasium vector-env dict, got {type(infos).__name__}"
        ) from None
    if len(per_env) != n_envs:
        raise ValueError(f"infos: expected one dict per env ({n_envs}), got {len(per_env)}")
    return np.array([bool(info.get(TIMEOUT_KEY, False)) for info in per_env], dtype=bool)


def _per_env(values: Any, n_envs: int, name: str) -> np.ndarray:
    flags = np.asarray(values, dtype=bool)
    if flags.size != n_envs:
        raise ValueError(f"{name}: expected {n_envs} values (one per env), got shape {flags.shape}")
    return flags.reshape(n_envs).copy()
