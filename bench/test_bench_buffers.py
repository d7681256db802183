"""Microbenchmarks of the buffer operations on the reference workload.

Run: pytest bench/ --benchmark-only --benchmark-group-by=func
"""

import numpy as np

from workload import OBS_SHAPE


def test_add_one(benchmark, full_buffer, frames):
    _, buffer = full_buffer
    obs, next_obs = frames[0], frames[1]
    benchmark(buffer.add, obs, 1, 0.0, next_obs, False)


def test_add_batch_of_8(benchmark, full_buffer, frames):
    _, buffer = full_buffer
    obs, next_obs = frames[:8], frames[8:16]
    action, reward, done = np.ones(8, np.int64), np.zeros(8, np.float32), np.zeros(8, bool)
    benchmark(buffer.add_batch, obs, action, reward, next_obs, done)


def test_sample_32(benchmark, full_buffer):
    _, buffer = full_buffer
    batch = benchmark(buffer.sample, 32)
    assert batch.obs.shape == (32, *OBS_SHAPE)


def test_sample_32_and_update_priorities(benchmark, full_buffer):
    _, buffer = full_buffer
    td = np.random.default_rng(0).random(32)

    def step():
        batch = buffer.sample(32)
        buffer.update_priorities(batch.index, td)

    benchmark(step)
