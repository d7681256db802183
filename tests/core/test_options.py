"""The option defaults live in one table (the core's ReplayConfig); everything else follows it."""

import ast
import inspect
import re

import numpy as np
import pytest

import replaycore as rc
from replaycore._extension import _core as rc_core
from replaycore.buffers.options import DEFAULTS, OPTIONS, STORAGE_DEFAULTS
from paths import ROOT


def test_the_constructors_take_the_core_defaults():
    for cls in rc.BUFFERS.values():
        for name, parameter in inspect.signature(cls).parameters.items():
            if name in DEFAULTS:
                assert parameter.default == SHOWN[name] == cls.shown_defaults.get(name, DEFAULTS[name]), (
                    cls.name,
                    name,
                )
    buffer = rc.TopologicalReplay(capacity=4, obs_shape=(2,))
    assert buffer._core.options == dict(DEFAULTS)


def test_the_stubs_state_the_core_storage_defaults():
    # The option keywords are generated from the table (scripts/generate.py); these are not.
    tree = ast.parse((ROOT / "python" / "replaycore" / "_core.pyi").read_text())
    init = next(node for node in ast.walk(tree) if isinstance(node, ast.ClassDef) and node.name == "ReplayCore")
    method = next(node for node in init.body if isinstance(node, ast.FunctionDef) and node.name == "__init__")
    arguments = method.args.args[-len(method.args.defaults) :]
    storage = {arg.arg: ast.literal_eval(default) for arg, default in zip(arguments, method.args.defaults)}
    assert storage == dict(STORAGE_DEFAULTS)


def test_the_buffers_take_the_core_storage_defaults():
    for name, parameter in inspect.signature(rc.UniformReplay).parameters.items():
        if name in STORAGE_DEFAULTS:
            assert parameter.default == STORAGE_DEFAULTS[name], name
    buffer = rc.UniformReplay(capacity=4, obs_shape=(2,))
    assert (buffer.action_shape, buffer.action_dtype) == ((), np.dtype(np.int64))
    assert (buffer.frame_stack, buffer.frame_axis) == (1, 0)


# The defaults as the library states them: the core's, with sampler names by their short name.
SHOWN = {**DEFAULTS, **rc.TopologicalReplay.shown_defaults}


def test_the_option_table_says_which_samplers_read_each_option():
    for name, option in OPTIONS.items():
        assert set(option.samplers) <= set(rc_core.SAMPLERS), name
        assert option.default == DEFAULTS[name] == rc_core.DEFAULTS[name]
        for cls in rc.BUFFERS.values():
            assert (name in cls.option_names()) == (cls.sampler in option.samplers), (cls.name, name)
            signature = inspect.signature(cls).parameters
            assert (name in signature) == (cls.sampler in option.samplers), (cls.name, name)


@pytest.mark.parametrize("sampler", list(rc_core.SAMPLERS))
def test_the_core_refuses_an_option_its_sampler_does_not_read(sampler):
    encoder = rc.ExactHash()
    for name, option in OPTIONS.items():
        if sampler in option.samplers:
            continue
        readers = ", ".join(f"'{s}'" for s in option.samplers)
        message = f"{name}: sampler '{sampler}' does not read it; it is an option of {readers}"
        with pytest.raises(TypeError, match=re.escape(message)):
            rc_core.ReplayCore(sampler, 4, [2], "uint8", 1, 0, encoder, **{name: option.default})
    with pytest.raises(TypeError, match="colour: no such option; expected some of alpha, beta"):
        rc_core.ReplayCore(sampler, 4, [2], "uint8", 1, 0, encoder, colour=1)


def test_a_buffer_refuses_an_option_its_sampler_does_not_read_and_stays_unbuilt():
    with pytest.raises(
        TypeError, match="alpha: uer \\(UniformReplay\\) takes no option 'alpha'; alpha is an option of per, ter, psr"
    ):
        rc.UniformReplay(capacity=4, obs_shape=(2,), alpha=0.5)
    with pytest.raises(TypeError, match="mix_ratio: psr .* mix_ratio is an option of ter$"):
        rc.make_buffer("psr", capacity=4, obs_shape=(2,), mix_ratio=0.5)


def test_the_core_checks_each_option_against_its_row():
    encoder = rc.ExactHash()
    for kwargs, error, message in [
        ({"n_step": 9}, ValueError, r"n_step: expected an integer in \[1, capacity\] = \[1, 4\], got 9"),
        ({"n_initial": 2**40}, ValueError, r"n_initial: expected an integer below 2\*\*31, got 1099511627776"),
        ({"mix_with": "greedy"}, ValueError, "mix_with: expected 'prioritized' or 'uniform', got 'greedy'"),
        ({"mix_with": 1}, TypeError, "mix_with: expected a string, got int"),
        ({"alpha": "a"}, TypeError, "alpha: expected a real number, got str"),
        ({"alpha": True}, TypeError, "alpha: expected a real number, got bool"),
        ({"gamma": float("inf")}, ValueError, r"gamma: expected a number in \[0, 1\], got inf"),
    ]:
        with pytest.raises(error, match=message):
            rc_core.ReplayCore("topological", 4, [2], "uint8", 1, 0, encoder, **kwargs)


def test_mix_with_takes_short_names_and_the_core_names():
    for given, core in (
        ("per", "prioritized"),
        ("uer", "uniform"),
        ("prioritized", "prioritized"),
        ("uniform", "uniform"),
    ):
        buffer = rc.TopologicalReplay(capacity=4, obs_shape=(2,), mix_with=given)
        assert buffer._core.options["mix_with"] == core
        assert buffer.mix_with == {"prioritized": "per", "uniform": "uer"}[core]
    with pytest.raises(ValueError, match="mix_with: expected one of 'per', 'uer', got 'usr'"):
        rc.TopologicalReplay(capacity=4, obs_shape=(2,), mix_with="usr")
    assert rc.TopologicalReplay.shown_defaults["mix_with"] == rc.buffers.registry.short_name(DEFAULTS["mix_with"])


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        ({"alpha": -1.0}, ValueError, "alpha: expected a finite number >= 0, got -1"),
        ({"alpha": "a"}, TypeError, "alpha: expected a real number, got str 'a'"),
        ({"eps": 0.0}, ValueError, "eps: expected a finite number > 0, got 0"),
        ({"beta": float("nan")}, ValueError, r"beta: expected a number in \[0, 1\], got nan"),
        ({"mix_ratio": 1.5}, ValueError, r"mix_ratio: expected a number in \[0, 1\], got 1.5"),
        ({"n_initial": 0}, ValueError, "n_initial: expected an integer >= 1, got 0"),
        ({"n_initial": 2**40}, ValueError, r"n_initial: expected an integer below 2\*\*31"),
        ({"max_predecessors": 1.0}, TypeError, "max_predecessors: expected an integer, got float"),
        ({"num_envs": 5}, ValueError, r"num_envs: expected an integer in \[1, capacity\] = \[1, 4\], got 5"),
        ({"obs_shape": (2, 0)}, ValueError, r"obs_shape: expected positive dimensions, got \(2, 0\)"),
        ({"capacity": 2**70}, ValueError, r"capacity: expected an integer below 2\*\*63"),
    ],
)
def test_each_option_is_checked_once_with_one_message(kwargs, error, message):
    arguments = {"capacity": 4, "obs_shape": (2,), **kwargs}
    with pytest.raises(error, match=message):
        rc.TopologicalReplay(**arguments)


def test_beta_is_checked_by_the_same_rule_when_assigned():
    buffer = rc.PrioritizedReplay(capacity=4, obs_shape=(2,))
    with pytest.raises(ValueError, match=r"beta: expected a number in \[0, 1\], got -0.5"):
        buffer.beta = -0.5
    assert buffer.beta == DEFAULTS["beta"]


def test_one_positive_integer_check_serves_the_library_and_the_command_line():
    import argparse

    from replaycore import _validation
    from replaycore.study.cli_arguments import positive_int

    assert positive_int("3") == 3 == _validation.positive_int("n", 3)
    for bad in ("0", "-2", "x"):
        with pytest.raises(argparse.ArgumentTypeError, match="expected a positive integer"):
            positive_int(bad)
    with pytest.raises(ValueError, match="n: expected an integer >= 1, got 0"):
        _validation.positive_int("n", 0)
    with pytest.raises(TypeError, match="n: expected an integer, got float"):
        _validation.positive_int("n", np.float64(2))
