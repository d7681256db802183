"""The public API: make_buffer, constructor checks, and bad input that must change nothing."""

import numpy as np
import pytest

import replaycore as rc


def test_make_buffer_knows_the_five_names():
    classes = {
        name: type(rc.make_buffer(name, capacity=4, obs_shape=(2,))) for name in ("uer", "per", "ter", "usr", "usar")
    }
    assert classes == {
        "uer": rc.UniformReplay,
        "per": rc.PrioritizedReplay,
        "ter": rc.TopologicalReplay,
        "usr": rc.UniformStateReplay,
        "usar": rc.UniformStateActionReplay,
    }
    assert isinstance(rc.make_buffer("USR", capacity=4, obs_shape=(2,)), rc.UniformStateReplay)


def test_unknown_names_and_options_are_rejected():
    with pytest.raises(ValueError, match="unknown buffer 'xyz'; expected one of uer, per, ter, usr, usar"):
        rc.make_buffer("xyz", capacity=4, obs_shape=(2,))
    with pytest.raises(TypeError, match="mix_ratio"):
        rc.make_buffer("usr", capacity=4, obs_shape=(2,), mix_ratio=0.5)
    with pytest.raises(TypeError, match="alpha"):
        rc.make_buffer("uer", capacity=4, obs_shape=(2,), alpha=0.5)


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        (
            {"capacity": 0},
            ValueError,
            "capacity: expected an integer in .1, 536870912. (frame references are 32-bit), got 0",
        ),
        ({"capacity": -5}, ValueError, "capacity"),
        ({"capacity": 2.5}, TypeError, "capacity: expected an integer"),
        ({"capacity": 2**29 + 1}, ValueError, "capacity: expected an integer in .1, 536870912. .frame references"),
        ({"obs_shape": (0, 3)}, ValueError, "obs_shape"),
        ({"obs_shape": ()}, ValueError, "obs_shape"),
        ({"obs_dtype": np.int32}, TypeError, "obs_dtype: expected uint8, bool or float32, got int32"),
        ({"seed": -1}, ValueError, "seed"),
        ({"num_envs": 0}, ValueError, "num_envs"),
        ({"encoder": "projection"}, TypeError, "encoder"),
    ],
)
def test_bad_constructor_arguments(kwargs, error, message):
    arguments = {"capacity": 10, "obs_shape": (2,), **kwargs}
    with pytest.raises(error, match=message.replace("(", r"\(").replace(")", r"\)")):
        rc.UniformStateReplay(**arguments)


def test_prioritized_options_are_checked():
    with pytest.raises(ValueError, match="eps"):
        rc.PrioritizedReplay(capacity=4, obs_shape=(2,), eps=0.0)
    with pytest.raises(ValueError, match="alpha"):
        rc.PrioritizedReplay(capacity=4, obs_shape=(2,), alpha=-1)
    with pytest.raises(ValueError, match="mix_with"):
        rc.TopologicalReplay(capacity=4, obs_shape=(2,), mix_with="greedy")


def snapshot(buffer):
    return len(buffer), buffer.total_added, buffer.num_states, buffer.replay_counts("transition").tolist()


@pytest.fixture
def buffer():
    buffer = rc.UniformStateReplay(capacity=10, obs_shape=(2, 2), seed=0)
    obs = np.zeros((2, 2), np.uint8)
    buffer.add(obs, 0, 0.0, obs, False)
    return buffer


@pytest.mark.parametrize(
    "call, error, message",
    [
        (
            lambda b: b.add(np.zeros((2, 3), np.uint8), 0, 0.0, np.zeros((2, 2), np.uint8), False),
            ValueError,
            r"obs: expected shape \(2, 2\), got \(2, 3\)",
        ),
        (
            lambda b: b.add(np.zeros((2, 2), np.float64), 0, 0.0, np.zeros((2, 2), np.uint8), False),
            TypeError,
            "obs: expected dtype uint8, got float64",
        ),
        (
            lambda b: b.add(np.zeros((2, 2), np.uint8), 0, 0.0, np.zeros(4, np.uint8), False),
            ValueError,
            "next_obs: expected shape",
        ),
        (
            lambda b: b.add_batch(
                np.zeros((3, 2, 2), np.uint8),
                np.zeros(2, np.int64),
                np.zeros(3),
                np.zeros((3, 2, 2), np.uint8),
                np.zeros(3, bool),
            ),
            ValueError,
            r"action: expected shape \(3,\), got \(2,\)",
        ),
        (
            lambda b: b.add_batch(
                np.zeros((3, 2, 2), np.uint8),
                np.zeros(3),
                np.zeros(3),
                np.zeros((3, 2, 2), np.uint8),
                np.zeros(3, bool),
            ),
            TypeError,
            "action: expected integers, got dtype float64",
        ),
        (
            lambda b: b.add_batch(
                np.zeros((3, 2, 2), np.uint8),
                np.zeros(3, np.int64),
                np.zeros(3),
                np.zeros((2, 2, 2), np.uint8),
                np.zeros(3, bool),
            ),
            ValueError,
            r"next_obs: expected shape \(3, 2, 2\)",
        ),
        (
            lambda b: b.add_batch(
                np.zeros((2, 2), np.uint8),
                np.zeros(2, np.int64),
                np.zeros(2),
                np.zeros((2, 2), np.uint8),
                np.zeros(2, bool),
            ),
            ValueError,
            r"obs: expected shape \(batch, 2, 2\)",
        ),
        (lambda b: b.sample(0), ValueError, r"batch_size: expected an integer in \[1, 16777216\], got 0"),
        (lambda b: b.sample(-3), ValueError, "batch_size"),
        (lambda b: b.sample(2**40), ValueError, r"batch_size: expected an integer in \[1, 16777216\]"),
        (lambda b: b.update_priorities([0, 1], [1.0]), ValueError, r"td_error: expected shape \(2,\)"),
        (lambda b: b.update_priorities([5], [1.0]), ValueError, "index 5 .* is not a live transition"),
        (lambda b: b.update_priorities([-1], [1.0]), ValueError, "indices must be >= 0"),
        (lambda b: b.update_priorities([0], [np.nan]), ValueError, "td_error must be finite"),
        (lambda b: b.replay_counts("episode"), ValueError, "kind: expected 'transition', 'state' or 'state_action'"),
        (lambda b: b.get([3]), ValueError, "not a live transition"),
    ],
)
def test_bad_input_raises_and_changes_nothing(buffer, call, error, message):
    before = snapshot(buffer)
    with pytest.raises(error, match=message):
        call(buffer)
    assert snapshot(buffer) == before


def test_a_priority_beyond_float32_is_refused_and_changes_nothing():
    # PER's leaves are float32: (|td_error| + eps) ** alpha must stay at most 3.4e38.
    buffer = rc.PrioritizedReplay(capacity=4, obs_shape=(2,), alpha=1.0, seed=0)
    obs = np.zeros(2, np.uint8)
    for _ in range(3):
        buffer.add(obs, 0, 0.0, obs, False)
    buffer.update_priorities([0, 1, 2], [1.0, 2.0, 3.0])
    before = buffer.priorities([0, 1, 2]).tolist(), buffer.max_priority
    with pytest.raises(ValueError, match=r"\*\* alpha must be at most 3.4e38 .* got td_error .* at position 1"):
        buffer.update_priorities([0, 1, 2], [5.0, 1e39, 1.0])
    assert (buffer.priorities([0, 1, 2]).tolist(), buffer.max_priority) == before
    buffer.update_priorities([1], [1e38])  # the largest that fits is accepted and drawn
    assert set(buffer.sample(8).index.tolist()) == {1}


def test_sampling_an_empty_buffer_is_an_error():
    with pytest.raises(ValueError, match="empty buffer"):
        rc.UniformReplay(capacity=4, obs_shape=(2,)).sample(1)


def test_state_counts_need_an_encoder():
    buffer = rc.UniformReplay(capacity=4, obs_shape=(2,), track_states=False)
    buffer.add(np.zeros(2, np.uint8), 0, 0.0, np.zeros(2, np.uint8), False)
    assert buffer.replay_counts("transition").tolist() == [0]
    for call in (
        lambda: buffer.replay_counts("state"),
        lambda: buffer.replay_keys("state_action"),
        lambda: buffer.state_keys([0]),
        lambda: buffer.num_states,
    ):
        with pytest.raises(ValueError, match="needs state keys, but this buffer was built with track_states=False"):
            call()


def test_batch_fields_have_documented_types_and_shapes():
    buffer = rc.make_buffer("per", capacity=16, obs_shape=(3, 2), obs_dtype=np.float32, seed=0)
    obs = np.ones((3, 2), np.float32)
    for _ in range(5):
        buffer.add(obs, 2, 1.5, obs, True)
    batch = buffer.sample(7)
    assert isinstance(batch, rc.Batch)
    assert batch.obs.shape == batch.next_obs.shape == (7, 3, 2) and batch.obs.dtype == np.float32
    assert batch.action.dtype == np.int64 and batch.action.shape == (7,)
    assert batch.reward.dtype == np.float32 and batch.terminated.dtype == np.bool_
    assert batch.weight.dtype == np.float32 and batch.index.dtype == np.int64
    assert len(buffer) == 5 and buffer.capacity == 16


def test_make_buffer_names_its_buffer_buffer_and_name_still_works_with_a_warning():
    assert isinstance(rc.make_buffer(buffer="per", capacity=4, obs_shape=(2,)), rc.PrioritizedReplay)
    with pytest.warns(DeprecationWarning, match="make_buffer\\(name=...\\) is deprecated"):
        assert isinstance(rc.make_buffer(name="usr", capacity=4, obs_shape=(2,)), rc.UniformStateReplay)
    with pytest.raises(TypeError, match="give the buffer once"):
        rc.make_buffer("uer", name="per", capacity=4, obs_shape=(2,))


def test_the_old_names_of_the_registry_row_and_the_server_stream_still_import_with_a_warning():
    from replaycore.buffers import registry

    with pytest.warns(DeprecationWarning, match="the row is SamplerRow"):
        assert registry.Sampler is registry.SamplerRow
    with pytest.warns(DeprecationWarning, match="keeps_priorities\\(name\\) is deprecated"):
        assert registry.keeps_priorities("ter")  # by class, whatever mix_with
