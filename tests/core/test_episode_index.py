"""The core's episode index (cpp/replaycore/episode_index.hpp) against a pure-Python reference
over the whole history: first live index, last index so far and finished, for every live index,
with several envs interleaved, FIFO eviction mid-episode, episodes in progress, checkpoint round
trips (the index is derived from the ring's flags, not stored) and truncate_episodes."""

import pickle

import numpy as np
import pytest

import replaycore as rc

SPEC = {"observation": ((4,), np.float32), "achieved_goal": ((3,), np.float32), "desired_goal": ((3,), np.float32)}


def reference(flags, oldest, num_envs):
    """(first, last, finished) per live index from the full list of (terminated, truncated)."""
    total = len(flags)
    ended = [bool(t or u) for t, u in flags]
    out = {}
    for t in range(oldest, total):
        first = t
        while first - num_envs >= oldest and not ended[first - num_envs]:
            first -= num_envs
        last = t
        while not ended[last] and last + num_envs < total:
            last += num_envs
        out[t] = (first, last, ended[last])
    return out


def fill(buffer, rng, steps, num_envs, p_end=0.15):
    flags = []
    for _ in range(steps):
        obs = {key: rng.random((num_envs, *shape)).astype(np.float32) for key, (shape, _) in SPEC.items()}
        nxt = {key: rng.random((num_envs, *shape)).astype(np.float32) for key, (shape, _) in SPEC.items()}
        terminated = rng.random(num_envs) < p_end / 2
        truncated = ~terminated & (rng.random(num_envs) < p_end / 2)
        buffer.add_batch(obs, np.zeros(num_envs, dtype=np.int64), np.zeros(num_envs), nxt, terminated, truncated)
        flags.extend(zip(terminated.tolist(), truncated.tolist()))
    return flags


def check(buffer, flags):
    live = np.arange(buffer.oldest_index, buffer.total_added)
    first, last, finished = buffer._core.episodes(live)
    expected = reference(flags, buffer.oldest_index, buffer.num_envs)
    assert first.tolist() == [expected[t][0] for t in live.tolist()]
    assert last.tolist() == [expected[t][1] for t in live.tolist()]
    assert finished.tolist() == [expected[t][2] for t in live.tolist()]


@pytest.mark.parametrize("num_envs", [1, 3])
@pytest.mark.parametrize("name", ["uer", "per", "usr"])
def test_exact_while_adding_and_evicting(name, num_envs):
    rng = np.random.default_rng(num_envs)
    buffer = rc.BUFFERS[name](60, obs_spec=SPEC, num_envs=num_envs, seed=1)
    flags = fill(buffer, rng, 5, num_envs)
    check(buffer, flags)  # the first query builds the index from the ring
    for _ in range(50):  # then it is kept by every add, well past the first evictions
        flags += fill(buffer, rng, int(rng.integers(1, 9)), num_envs)
        check(buffer, flags)
    assert buffer.total_added > 2 * buffer.capacity


def test_a_long_episode_partly_evicted_starts_at_its_oldest_live_transition():
    buffer = rc.UniformReplay(20, obs_spec=SPEC, num_envs=2, seed=0)
    flags = fill(buffer, np.random.default_rng(0), 40, 2, p_end=0.0)  # no episode ends
    first, last, finished = buffer._core.episodes([60, 61, 79])
    assert first.tolist() == [60, 61, 61] and last.tolist() == [78, 79, 79] and not finished.any()
    check(buffer, flags)


def test_a_checkpoint_round_trip_answers_the_same():
    rng = np.random.default_rng(5)
    buffer = rc.UniformReplay(50, obs_spec=SPEC, num_envs=2, seed=3)
    flags = fill(buffer, rng, 70, 2)
    check(buffer, flags)
    loaded = pickle.loads(pickle.dumps(buffer))
    check(loaded, flags)
    more = fill(loaded, rng, 9, 2)
    check(loaded, flags + more)


def test_truncate_episodes_ends_each_stream_in_progress():
    buffer = rc.UniformReplay(30, obs_spec=SPEC, num_envs=3, seed=0)
    flags = fill(buffer, np.random.default_rng(2), 6, 3, p_end=0.0)
    check(buffer, flags)
    assert buffer._core.truncate_episodes() == 3
    assert buffer._core.truncate_episodes() == 0  # nothing left in progress
    flags[-3:] = [(False, True)] * 3
    check(buffer, flags)
    assert buffer.get([15, 16, 17]).truncated.all()
    flags += fill(buffer, np.random.default_rng(3), 2, 3, p_end=0.0)
    check(buffer, flags)  # the next adds start new episodes


def test_a_dead_index_is_refused():
    buffer = rc.UniformReplay(10, obs_spec=SPEC, seed=0)
    fill(buffer, np.random.default_rng(0), 15, 1)
    with pytest.raises(ValueError, match="not a live transition"):
        buffer._core.episodes([2])
