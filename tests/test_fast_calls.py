"""ReplayCore.add_function() and sample_function(): the buffers' add and sample without
pybind11's dispatch (cpp/bindings/fast_call.hpp). They must take the same arguments as the
methods, store and draw exactly what the methods do, refuse bad input by name without changing
anything, and keep their core alive."""

import gc

import numpy as np
import pytest

import replaycore as rc

OBS = np.arange(4, dtype=np.uint8)


def core_pair(name="usr"):
    return [rc.make_buffer(name, capacity=50, obs_shape=(4,), seed=7)._core for _ in range(2)]


def test_the_functions_store_and_draw_what_the_methods_do():
    by_method, by_function = core_pair()
    add, sample = by_function.add_function(), by_function.sample_function()
    rng = np.random.default_rng(0)
    for step in range(120):  # past capacity: evictions included
        obs = rng.integers(0, 3, size=4).astype(np.uint8)
        next_obs = rng.integers(0, 3, size=4).astype(np.uint8)
        args = (obs, int(step % 3), float(step) / 7, next_obs, step % 11 == 0)
        if step % 2:
            by_method.add(*args, truncated=step % 5 == 0)
            add(*args, truncated=step % 5 == 0)
        else:
            by_method.add(*args)
            add(obs=obs, action=args[1], reward=args[2], next_obs=next_obs, terminated=args[4])
        if step % 10 == 9:
            expected, got = by_method.sample(8), sample(8 if step % 20 else np.int64(8))
            for field_expected, field_got in zip(expected, got):
                np.testing.assert_array_equal(field_expected, field_got)
    live = np.arange(by_method.oldest_index, by_method.total_added)
    for field_expected, field_got in zip(by_method.get(live), by_function.get(live)):
        np.testing.assert_array_equal(field_expected, field_got)
    assert by_method.to_bytes() == by_function.to_bytes()


def test_scalars_are_converted_as_the_methods_convert_them():
    by_method, by_function = core_pair("uer")
    add = by_function.add_function()
    for args in [(OBS, np.int32(2), np.float32(0.5), OBS, np.bool_(True), np.bool_(False)),
                 (OBS, True, 3, OBS, 1, None), (OBS, 1, 0.25, OBS, 0.0, 2)]:
        by_method.add(*args)
        add(*args)
    assert by_method.to_bytes() == by_function.to_bytes()


@pytest.mark.parametrize(
    "args, kwargs, error, message",
    [
        ((OBS, "1", 0.0, OBS, False), {}, TypeError, "action: expected an integer, got str"),
        ((OBS, 1.5, 0.0, OBS, False), {}, TypeError, "action: expected an integer, got float"),
        ((OBS, 2**63, 0.0, OBS, False), {}, ValueError, "action: expected a 64-bit integer, got 9223372036854775808"),
        ((OBS, 1, "x", OBS, False), {}, TypeError, "reward: expected a number, got str"),
        ((OBS, 1, 2**1100, OBS, False), {}, ValueError, "reward: expected a number that fits a float"),
        ((OBS, 1, 0.0, OBS, "yes"), {}, TypeError, "terminated: expected a bool, got str"),
        ((OBS, 1, 0.0, OBS, False, []), {}, TypeError, "truncated: expected a bool, got list"),
        ((OBS, 1, 0.0, OBS), {}, TypeError, r"add\(\) missing required argument 'terminated'"),
        ((OBS, 1, 0.0, OBS, False, False, 3), {}, TypeError, r"add\(\) takes at most 6 arguments, got 7"),
        ((OBS, 1, 0.0, OBS, False), {"obs": OBS}, TypeError, r"add\(\) got multiple values for argument 'obs'"),
        ((OBS, 1, 0.0, OBS, False), {"done": True}, TypeError, r"add\(\) got an unexpected keyword argument 'done'"),
        ((np.zeros(3, np.uint8), 1, 0.0, OBS, False), {}, ValueError, r"obs: expected shape \(4,\), got \(3,\)"),
        ((OBS, 1, 0.0, OBS.astype(np.float64), False), {}, TypeError, "next_obs: expected dtype uint8, got float64"),
    ],
)
def test_add_function_refuses_bad_input_by_name_and_changes_nothing(args, kwargs, error, message):
    core = core_pair()[0]
    core.add(OBS, 0, 0.0, OBS, False)
    before = core.to_bytes()
    with pytest.raises(error, match=message):
        core.add_function()(*args, **kwargs)
    assert core.to_bytes() == before


@pytest.mark.parametrize(
    "args, kwargs, error, message",
    [
        ((0,), {}, ValueError, "batch_size: expected a positive integer of at most 16777216, got 0"),
        ((2**40,), {}, ValueError, "batch_size: expected a positive integer of at most 16777216"),
        ((2**80,), {}, ValueError, "batch_size: expected a 64-bit integer"),
        ((2.0,), {}, TypeError, "batch_size: expected an integer, got float"),
        ((), {}, TypeError, r"sample\(\) missing required argument 'batch_size'"),
        ((), {"size": 2}, TypeError, r"sample\(\) got an unexpected keyword argument 'size'"),
    ],
)
def test_sample_function_refuses_bad_input_by_name(args, kwargs, error, message):
    core = core_pair()[0]
    core.add(OBS, 0, 0.0, OBS, False)
    before = core.to_bytes()
    with pytest.raises(error, match=message):
        core.sample_function()(*args, **kwargs)
    assert core.to_bytes() == before


def test_sampling_an_empty_core_through_the_function_is_an_error():
    with pytest.raises(ValueError, match="empty buffer"):
        core_pair()[0].sample_function()(1)


def test_a_function_keeps_its_core_alive():
    buffer = rc.UniformReplay(capacity=8, obs_shape=(4,), seed=0)
    add, sample = buffer._core.add_function(), buffer._core.sample_function()
    del buffer
    gc.collect()
    add(OBS, 1, 0.5, OBS, False)
    assert sample(2).action.tolist() == [1, 1]
