"""Capabilities are objects: ``buffer.priorities`` is a Priorities or None, and TER is not a PER."""

import numpy as np
import pytest

import replaycore as rc

OBS = np.zeros(2, np.uint8)

# With their defaults, the buffers that take PER's options keep priorities (TER mixed with PER).
EXPECTED = {row.name: row.prioritized for row in rc.SAMPLERS}


@pytest.mark.parametrize("name", sorted(rc.BUFFERS))
def test_priorities_say_which_buffers_keep_priorities(name):
    buffer = rc.make_buffer(name, capacity=8, obs_shape=(2,), seed=0)
    assert (buffer.priorities is not None) is buffer.has_priorities is EXPECTED[name]
    if buffer.priorities is not None:
        assert isinstance(buffer.priorities, rc.Priorities) and buffer.priorities is buffer.priorities
        assert buffer.priorities.beta == buffer._core.options["beta"]


def test_ter_mixed_with_uniform_keeps_no_priorities_and_says_so():
    buffer = rc.TopologicalReplay(capacity=8, obs_shape=(2,), seed=0, mix_with="uer", alpha=0.3)
    buffer.add(OBS, 0, 1.0, OBS, True)
    assert buffer.priorities is None and not buffer.has_priorities
    assert not isinstance(buffer, rc.PrioritizedReplay)
    buffer.update_priorities([0], [2.0])  # accepted and checked by every buffer; changes nothing
    assert (buffer.sample(4).weight == 1).all()
    rc.BetaSchedule(0.4, 1.0, 10).apply(buffer, 5)  # leaves a buffer without priorities alone
    # TER's own spelling of PER's members names what to ask instead.
    with pytest.raises(AttributeError, match=r"beta: this buffer keeps no priorities \(buffer.priorities is None\)"):
        buffer.beta = 0.5


def test_the_priorities_object_reads_and_updates_the_buffer():
    buffer = rc.TopologicalReplay(capacity=8, obs_shape=(2,), seed=0, alpha=0.3, beta=0.5, eps=1e-3)
    priorities = buffer.priorities
    assert priorities is not None
    assert (priorities.alpha, priorities.beta, priorities.eps, priorities.weight_normalization) == (
        0.3,
        0.5,
        1e-3,
        "memory",
    )
    priorities.beta = 0.9
    assert buffer.beta == priorities.beta == 0.9
    with pytest.raises(ValueError, match=r"beta: expected a number in \[0, 1\], got 1.5"):
        priorities.beta = 1.5
    assert priorities.beta == 0.9
    buffer.add(OBS, 0, 1.0, OBS, True)
    priorities.update([0], [2.0])
    assert priorities.values([0]).tolist() == [2.0 + 1e-3] == priorities([0]).tolist()
    assert priorities.max_priority == buffer.max_priority == 2.0 + 1e-3


def test_one_beta_schedule_anneals_every_prioritized_buffer():
    schedule = rc.BetaSchedule(0.4, 1.0, 100)
    assert (schedule(0), schedule(50), schedule(100), schedule(1000)) == (0.4, 0.7, 1.0, 1.0)
    for name in rc.BUFFERS:
        buffer = rc.make_buffer(name, capacity=8, obs_shape=(2,), seed=0)
        schedule.apply(buffer, 50)
        if buffer.priorities is not None:
            assert buffer.priorities.beta == 0.7


def test_the_sb3_buffers_state_the_capability_per_instance():
    sb3 = pytest.importorskip("replaycore.sb3")
    from gymnasium import spaces

    box, actions = spaces.Box(0, 255, (2,), np.uint8), spaces.Discrete(2)
    uniform = sb3.TopologicalReplayBuffer(16, box, actions, mix_with="uer")
    prioritized = sb3.TopologicalReplayBuffer(16, box, actions)
    assert (uniform.prioritized, prioritized.prioritized) == (False, True)
    assert uniform.priorities is None and uniform.beta is None
    uniform.beta = 0.5  # changes nothing, as update_priorities does without priorities
    assert sb3.PrioritizedReplayBuffer(16, box, actions).prioritized
    assert not sb3.UniformReplayBuffer(16, box, actions).prioritized
    prioritized.beta = 0.7
    assert prioritized.replaycore_buffer.priorities.beta == 0.7 == prioritized.beta
