"""Fixtures for the microbenchmarks: full buffers of the reference workload (workload.py)."""

import numpy as np
import pytest
from workload import CAPACITY, DISTINCT_STATES, OBS_SHAPE

import replaycore as rc


@pytest.fixture(scope="session")
def frames():
    return np.random.default_rng(0).integers(0, 256, size=(DISTINCT_STATES, *OBS_SHAPE), dtype=np.uint8)


def fill(buffer, frames, n, seed=1):
    rng = np.random.default_rng(seed)
    chunk = 10_000
    for start in range(0, n, chunk):
        states = rng.integers(0, len(frames), size=chunk + 1)
        buffer.add_batch(
            frames[states[:-1]],
            rng.integers(0, 3, size=chunk),
            rng.normal(size=chunk).astype(np.float32),
            frames[states[1:]],
            rng.random(chunk) < 0.01,
        )


@pytest.fixture(scope="session", params=sorted(rc.BUFFERS))
def full_buffer(request, frames):
    buffer = rc.make_buffer(request.param, capacity=CAPACITY, obs_shape=OBS_SHAPE, seed=0)
    fill(buffer, frames, CAPACITY)
    return request.param, buffer
