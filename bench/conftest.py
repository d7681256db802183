"""Fixtures for the microbenchmarks: full buffers of the reference workload (bench/workload.py).

    pytest bench/ --benchmark-enable --benchmark-only --benchmark-group-by=group,param:capacity

Without --benchmark-enable (pyproject's addopts disable benchmarks, so the test suite runs
these files untimed) every buffer is shrunk to
SMOKE_CAPACITY transitions, so the files only prove that they still run. Set
REPLAYCORE_BENCH_FULL=1 to keep the real capacities then.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

import replaycore as rc
from bench.peers import Replaycore
from bench.workload import INDEX_OBS_SHAPE, OBS_SHAPE, Stream, fill, make_frames

SMOKE_CAPACITY = 2_000
KINDS = sorted(rc.BUFFERS)


def real_capacity(config, capacity: int) -> int:
    # pyproject's addopts disable benchmarks; --benchmark-enable turns them back on.
    untimed = config.getoption("benchmark_disable", False) and not config.getoption("benchmark_enable", False)
    if untimed and not os.environ.get("REPLAYCORE_BENCH_FULL"):
        return min(capacity, SMOKE_CAPACITY)
    return capacity


@pytest.fixture(scope="session")
def frames():
    return make_frames()


@pytest.fixture(scope="session")
def index_frames():
    return make_frames(INDEX_OBS_SHAPE)


@pytest.fixture(scope="session")
def stream_chunk(frames):
    """8,000 transitions that continue a stream (for steady-state adds)."""
    return Stream(frames, seed=2).chunk(8_000)


def _full(request, kind, capacity, frames, obs_shape):
    n = real_capacity(request.config, capacity)
    adapter = Replaycore(kind, n, obs_shape=obs_shape)
    fill(adapter.fill, n, frames, chunk=100_000)
    return adapter


@pytest.fixture(scope="session", params=[100_000, 1_000_000], ids=["1e5", "1e6"])
def capacity(request):
    return request.param


@pytest.fixture(scope="session", params=KINDS)
def full_buffer(request, capacity, frames):
    """(kind, adapter) of a buffer filled to capacity with reference observations."""
    return request.param, _full(request, request.param, capacity, frames, OBS_SHAPE)


@pytest.fixture(scope="session", params=[100_000, 10_000_000], ids=["1e5", "1e7"])
def index_capacity(request):
    return request.param


@pytest.fixture(scope="session", params=list(KINDS))
def index_buffer(request, index_capacity, index_frames):
    """(kind, adapter) of a full buffer of 16-byte observations: the index structures alone."""
    return request.param, _full(request, request.param, index_capacity, index_frames, INDEX_OBS_SHAPE)


@pytest.fixture(scope="session")
def td_errors():
    return np.random.default_rng(0).random(32)
