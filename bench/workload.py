"""The reference workload of the benchmarks (docs/benchmarks.md).

Capacity 100,000; uint8 observations of MinAtar's shape (10, 10, 4); int64 actions; batch 32;
a stream that revisits 1,024 distinct states, so the state-keyed samplers have real buckets.
The index-only cases use 16-byte observations (INDEX_OBS_SHAPE).
"""

from __future__ import annotations

import numpy as np

CAPACITY = 100_000
OBS_SHAPE = (10, 10, 4)
DISTINCT_STATES = 1024
BATCH = 32
NUM_ACTIONS = 3
DONE_RATE = 0.01
INDEX_OBS_SHAPE = (16,)


def make_frames(shape=OBS_SHAPE, distinct=DISTINCT_STATES, seed=0) -> np.ndarray:
    """`distinct` random observations of `shape` (uint8)."""
    return np.random.default_rng(seed).integers(0, 256, size=(distinct, *shape), dtype=np.uint8)


class Stream:
    """A deterministic transition stream over `frames`: the next obs of step t is the obs of
    step t + 1 except after an episode end (1% of steps), so observation sharing applies.
    Chunks are generated lazily; every library gets exactly the same transitions."""

    def __init__(self, frames: np.ndarray, seed: int = 1):
        self.frames = frames
        self.rng = np.random.default_rng(seed)
        self.state = int(self.rng.integers(len(frames)))

    def chunk(self, n: int):
        """(obs, action, reward, next_obs, terminated) arrays of n consecutive transitions."""
        rng = self.rng
        states = np.empty(n + 1, np.int64)
        states[0] = self.state
        states[1:] = rng.integers(0, len(self.frames), size=n)
        done = rng.random(n) < DONE_RATE
        # After an episode end the next step starts from a reset: obs != previous next_obs.
        obs_states = states[:-1].copy()
        next_states = states[1:].copy()
        restart = np.flatnonzero(done[:-1]) + 1
        obs_states[restart] = rng.integers(0, len(self.frames), size=len(restart))
        self.state = int(rng.integers(len(self.frames))) if done[-1] else int(next_states[-1])
        action = rng.integers(0, NUM_ACTIONS, size=n).astype(np.int64)
        reward = rng.normal(size=n).astype(np.float32)
        return self.frames[obs_states], action, reward, self.frames[next_states], done


def with_continuous_actions(chunk, dim: int):
    """The chunk with each discrete action replaced by a float32 vector of `dim` in [-1, 1]
    (a continuous-control action, as SAC or TD3 stores it), derived from the action and reward."""
    obs, action, reward, next_obs, done = chunk
    phases = np.arange(dim, dtype=np.float32)
    continuous = np.sin(action[:, None].astype(np.float32) + reward[:, None] * (1 + phases)).astype(np.float32)
    return obs, continuous, reward, next_obs, done


def fill(add_chunk, n: int, frames: np.ndarray, seed: int = 1, chunk: int = 10_000) -> None:
    """Calls add_chunk((obs, action, reward, next_obs, terminated)) until n transitions went in."""
    stream = Stream(frames, seed)
    done_so_far = 0
    while done_so_far < n:
        k = min(chunk, n - done_so_far)
        add_chunk(stream.chunk(k))
        done_so_far += k
