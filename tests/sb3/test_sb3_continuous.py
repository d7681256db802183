"""replaycore.sb3 buffers under SB3's continuous-control algorithms (SAC, TD3) on a Box action space.

A short SAC run (1,200 steps, updates from step 200) on Pendulum-v1 with uer, per and usr (usr keys the continuous observation by
the default random projection), TD3 with uer, and the layout checks: actions stored as SB3
stores them (float32, (B, action_dim)) and USAR refused for Box actions.
"""

import contextlib

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import gymnasium as gym  # noqa: E402
import torch  # noqa: E402
from gymnasium import spaces  # noqa: E402
from stable_baselines3 import SAC, TD3  # noqa: E402

from replaycore.sb3 import (  # noqa: E402
    PrioritizedReplayBuffer,
    UniformReplayBuffer,
    UniformStateActionReplayBuffer,
    UniformStateReplayBuffer,
)
from replaycore.sb3.unupdated_priorities import UnupdatedPrioritiesWarning  # noqa: E402

STEPS = 1200


@pytest.mark.parametrize(
    "buffer_class",
    [UniformReplayBuffer, PrioritizedReplayBuffer, UniformStateReplayBuffer],
    ids=["uer", "per", "usr"],
)
def test_sac_runs_on_pendulum_with_replaycore_buffers(buffer_class):
    env = gym.make("Pendulum-v1")
    model = SAC(
        "MlpPolicy",
        env,
        buffer_size=10_000,
        learning_starts=200,
        batch_size=64,
        policy_kwargs={"net_arch": [32, 32]},
        replay_buffer_class=buffer_class,
        replay_buffer_kwargs={"seed": 0},
        seed=0,
        device="cpu",
    )
    # Stock SAC never updates priorities, and the prioritized buffer says so (1,000 samples in).
    prioritized = buffer_class is PrioritizedReplayBuffer
    with pytest.warns(UnupdatedPrioritiesWarning, match="never updated") if prioritized else contextlib.nullcontext():
        model.learn(STEPS)
    buffer = model.replay_buffer
    assert len(buffer.replaycore_buffer) == STEPS
    stored = buffer.replaycore_buffer.get(np.arange(STEPS))
    assert stored.action.shape == (STEPS, 1) and stored.action.dtype == np.float32
    assert np.all(np.abs(stored.action) <= 1.0)  # SB3 stores the policy's squashed actions
    assert np.unique(stored.action).size > STEPS // 2  # continuous: almost every action differs
    samples = buffer.sample(16)
    assert samples.actions.shape == (16, 1) and samples.actions.dtype == torch.float32
    assert np.isfinite(model.logger.name_to_value["train/critic_loss"])
    if buffer_class is UniformStateReplayBuffer:
        assert buffer.replaycore_buffer.num_states > STEPS // 2  # distinct continuous states, distinct keys


def test_td3_runs_with_a_two_dimensional_box():
    env = gym.make("MountainCarContinuous-v0")
    env = gym.wrappers.RescaleAction(env, np.float32(-1.0), np.float32(1.0))
    wide = spaces.Box(-1.0, 1.0, (2,), np.float32)
    env = gym.wrappers.TransformAction(env, lambda a: a[:1], wide)  # a 2-d action of which one part acts
    model = TD3(
        "MlpPolicy",
        env,
        buffer_size=5_000,
        learning_starts=100,
        batch_size=32,
        policy_kwargs={"net_arch": [16, 16]},
        replay_buffer_class=UniformReplayBuffer,
        seed=0,
        device="cpu",
    )
    model.learn(400)
    assert model.replay_buffer.replaycore_buffer.action_shape == (2,)
    assert model.replay_buffer.sample(8).actions.shape == (8, 2)


def test_usar_refuses_a_box_action_space_and_names_usr():
    with pytest.raises(ValueError, match=r"needs integer actions, got float32; .*\(usr\)"):
        UniformStateActionReplayBuffer(100, spaces.Box(-1, 1, (3,), np.float32), spaces.Box(-1, 1, (2,)), "cpu")


def test_multi_discrete_and_multi_binary_actions_are_stored_as_integer_vectors():
    obs_space = spaces.Box(0, 1, (2,), np.float32)
    for action_space, dim in ((spaces.MultiDiscrete([3, 4]), 2), (spaces.MultiBinary(3), 3)):
        buffer = UniformStateActionReplayBuffer(100, obs_space, action_space, "cpu", n_envs=2, seed=0)
        actions = np.stack([action_space.sample(), action_space.sample()])
        obs = np.zeros((2, 2), np.float32)
        buffer.add(obs, obs, actions, np.zeros(2), np.zeros(2, bool), [{}, {}])
        np.testing.assert_array_equal(buffer.replaycore_buffer.get([0, 1]).action, actions)
        assert buffer.sample(4).actions.shape == (4, dim)
