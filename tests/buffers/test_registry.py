"""The table of buffers is the one list of samplers every layer reads."""

import re

import pytest

import replaycore as rc
from replaycore._extension import _core
from replaycore.buffers.registry import options_of
from paths import ROOT

README = ROOT / "README.md"


def test_every_buffer_names_a_core_sampler_and_every_core_sampler_has_a_buffer():
    assert sorted(cls.sampler for cls in rc.BUFFERS.values()) == sorted(_core.SAMPLERS)
    assert all(name == cls.name for name, cls in rc.BUFFERS.items())


def test_the_classes_the_buffer_layer_knows_are_the_table_rows_in_order():
    # base.py finds a checkpoint's class and an option's takers without importing the table
    from replaycore.buffers.base import _buffer_classes

    assert _buffer_classes() == [row.cls for row in rc.SAMPLERS]


def test_the_sb3_buffers_follow_the_table():
    sb3 = pytest.importorskip("replaycore.sb3")
    assert list(sb3.SB3_BUFFERS) == list(rc.BUFFERS)
    for name, cls in sb3.SB3_BUFFERS.items():
        assert cls.replaycore_class is rc.BUFFERS[name]


def test_the_sweep_help_names_every_buffer_as_its_default(capsys):
    pytest.importorskip("gymnasium")
    from replaycore.study.cli import main

    with pytest.raises(SystemExit):
        main(["sweep", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert f"(default: {','.join(rc.BUFFERS)})" in help_text


@pytest.mark.parametrize("name", list(rc.BUFFERS))
def test_track_states_false_is_refused_by_the_state_samplers_in_python_words(name):
    cls = rc.BUFFERS[name]
    if _core.SAMPLERS[cls.sampler]:
        with pytest.raises(ValueError, match=f"track_states: {name} draws by state and needs track_states=True"):
            cls(capacity=4, obs_shape=(2,), track_states=False)
    else:
        assert len(cls(capacity=4, obs_shape=(2,), track_states=False)) == 0


def test_an_option_the_buffer_does_not_take_names_the_buffers_that_take_it():
    with pytest.raises(TypeError) as raised:
        rc.make_buffer("uer", capacity=4, obs_shape=(2,), alpha=0.5)
    assert (
        str(raised.value) == "alpha: uer (UniformReplay) takes no option 'alpha'; alpha is an option of per, ter, psr"
    )
    with pytest.raises(TypeError, match=r"^mix_ratio: usr \(UniformStateReplay\) .* mix_ratio is an option of ter$"):
        rc.make_buffer("usr", capacity=4, obs_shape=(2,), mix_ratio=0.5)
    with pytest.raises(
        TypeError, match=r"^alpah: per \(PrioritizedReplay\) takes no option 'alpah'; expected some of "
    ):
        rc.make_buffer("per", capacity=4, obs_shape=(2,), alpah=0.5)
    # every option a buffer takes is accepted
    for cls in rc.BUFFERS.values():
        assert {"capacity", "obs_shape", "seed", "n_step"} <= options_of(cls)
    assert len(rc.make_buffer("per", capacity=4, obs_shape=(2,), alpha=0.5)) == 0


def test_the_sb3_buffers_name_the_buffers_that_take_an_option():
    sb3 = pytest.importorskip("replaycore.sb3")
    import gymnasium as gym
    import numpy as np

    space = gym.spaces.Box(0, 1, (2,), np.float32)
    with pytest.raises(TypeError, match=r"^alpha: usr \(UniformStateReplay\) .* alpha is an option of per, ter, psr$"):
        sb3.UniformStateReplayBuffer(16, space, gym.spaces.Discrete(2), alpha=0.5)


def test_every_row_names_a_core_sampler():
    assert rc.BUFFERS == {row.name: row.cls for row in rc.SAMPLERS}
    for row in rc.SAMPLERS:
        assert row.core in _core.SAMPLERS and row.summary and row.draws and row.label == row.name.upper()


def test_the_soak_page_has_a_measured_row_of_every_sampler():
    # The other pages' tables are generated (scripts/generate.py, tests/tooling/test_generated.py);
    # the soak's rows are measurements.
    soak = (README.parent / "docs" / "reliability.md").read_text().split("## Soak")[1].split("## ")[0]
    for row in rc.SAMPLERS:
        assert re.search(rf"^\| {row.name} \| 10,000,000 \|", soak, re.M), row.name


@pytest.mark.parametrize("command", ["train", "sweep", "analyze"])
def test_every_command_names_every_sampler_in_its_help(command, capsys):
    pytest.importorskip("gymnasium")
    from replaycore.study.cli import main

    with pytest.raises(SystemExit):
        main([command, "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    for row in rc.SAMPLERS:
        assert re.search(rf"\b{row.name}\b", help_text), (command, row.name)


def test_the_plots_soak_and_benchmarks_take_every_row():
    import importlib.util
    import sys

    from replaycore.study.experiments.plots import COLORS

    assert list(COLORS) == list(rc.BUFFERS) and len(set(COLORS.values())) == len(COLORS)
    sys.path.insert(0, str(README.parent))
    try:
        from bench.compare_peers import KINDS

        assert set(KINDS) == set(rc.BUFFERS)
    finally:
        sys.path.remove(str(README.parent))
    spec = importlib.util.spec_from_file_location("soak", README.parent / "scripts" / "soak.py")
    soak = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(soak)
    assert soak.NAMES == tuple(rc.BUFFERS)


def test_the_core_alone_refuses_an_option_and_the_buffer_says_so_in_its_words():
    # Python checks the types of the options a sampler reads; the others go to the core, which
    # refuses them before it reads their value.
    with pytest.raises(TypeError, match=r"^alpha: uer \(UniformReplay\) takes no option 'alpha'; alpha is an option"):
        rc.UniformReplay(capacity=4, obs_shape=(2,), alpha="not a number")
    with pytest.raises(TypeError, match=r"^alpha: expected a real number, got str"):
        rc.PrioritizedReplay(capacity=4, obs_shape=(2,), alpha="not a number")
    with pytest.raises(ValueError, match=r"^beta: expected a number in \[0, 1\], got 2"):  # the core's range
        rc.PrioritizedReplay(capacity=4, obs_shape=(2,), beta=2.0)
