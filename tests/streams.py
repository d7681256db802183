"""Synthetic transition streams for the tests: small discrete MDPs whose observations
encode the state id in their first byte, so a test can read states back from a batch."""

from __future__ import annotations

import numpy as np

OBS_SHAPE = (4,)


def state_obs(state: int, shape=OBS_SHAPE, dtype=np.uint8) -> np.ndarray:
    obs = np.zeros(shape, dtype=dtype)
    flat = obs.reshape(-1)
    flat[0] = state % 256
    if flat.size > 1:
        flat[1] = state // 256
    return obs


def states_of(obs: np.ndarray) -> np.ndarray:
    """Inverse of state_obs for a batch."""
    flat = obs.reshape(len(obs), -1).astype(np.int64)
    return flat[:, 0] + 256 * flat[:, 1]


def add_state_stream(buffer, states, actions=None, terminal_every: int | None = None) -> None:
    """Adds one transition per entry of `states` (state s -> state s, reward 0), with observations
    of the buffer's shape and dtype."""
    states = np.asarray(states)
    actions = np.zeros(len(states), np.int64) if actions is None else np.asarray(actions)
    obs = np.stack([state_obs(int(s), buffer.obs_shape, buffer.obs_dtype) for s in states])
    terminated = np.zeros(len(states), bool)
    if terminal_every:
        terminated[terminal_every - 1 :: terminal_every] = True
    buffer.add_batch(obs, actions, np.zeros(len(states), np.float32), obs, terminated)


def skewed_states(counts: dict[int, int], rng: np.random.Generator) -> np.ndarray:
    """A shuffled stream in which state s appears counts[s] times."""
    stream = np.concatenate([np.full(n, s) for s, n in counts.items()])
    rng.shuffle(stream)
    return stream
