"""replaycore.sb3.HerReplayBuffer inside SB3's algorithms: DQN on BitFlippingEnv with each of the
six samplers, SAC on its continuous variant, and the buffer's checkpoint round trip through an
SB3 model (save_replay_buffer / load_replay_buffer, with and without truncate_last_traj).
Slow (tens of seconds on 2 cores): in tests/conftest.py's MARKED_FILES."""

import warnings

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
from stable_baselines3 import DQN, SAC  # noqa: E402
from stable_baselines3.common.envs import BitFlippingEnv  # noqa: E402

import replaycore as rc  # noqa: E402
from replaycore.sb3 import HerReplayBuffer  # noqa: E402


def test_checkpoint_round_trip_through_an_sb3_model(tmp_path):
    env = BitFlippingEnv(n_bits=4, continuous=False, max_steps=4)
    kwargs = dict(replay_buffer_class=HerReplayBuffer, learning_starts=40, seed=0, learning_rate=1e-3)
    model = DQN("MultiInputPolicy", env, replay_buffer_kwargs=dict(sampler="per", seed=1), **kwargs)
    model.learn(90)
    model.save(tmp_path / "model")
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    loaded = DQN.load(tmp_path / "model", env=BitFlippingEnv(n_bits=4, continuous=False, max_steps=4))
    loaded.load_replay_buffer(tmp_path / "buffer.pkl", truncate_last_traj=False)
    buffer, original = loaded.replay_buffer, model.replay_buffer
    assert isinstance(buffer, HerReplayBuffer) and buffer.env is loaded.env and buffer.sampler == "per"
    assert buffer.size() == original.size() >= 90
    x, y = original.sample(32), buffer.sample(32)  # the same RNG state, so the same relabeled batch
    for key in x.observations:
        assert np.array_equal(x.observations[key].numpy(), y.observations[key].numpy())
    assert np.array_equal(x.rewards.numpy(), y.rewards.numpy())
    with pytest.raises(ValueError, match="already initialized"):
        buffer.set_env(loaded.env)
    # truncate_last_traj=True ends the episode in progress (if any) as SB3's does.
    again = DQN.load(tmp_path / "model", env=BitFlippingEnv(n_bits=4, continuous=False, max_steps=4))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        again.load_replay_buffer(tmp_path / "buffer.pkl", truncate_last_traj=True)
    newest = again.replay_buffer.replaycore_buffer.total_added - 1
    assert again.replay_buffer.replaycore_buffer._core.episodes([newest])[2].all()
    again.learn(20, reset_num_timesteps=False)


@pytest.mark.parametrize("sampler", sorted(rc.BUFFERS))
def test_sb3_dqn_runs_with_each_sampler(sampler):
    env = BitFlippingEnv(n_bits=4, continuous=False, max_steps=4)
    model = DQN(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs=dict(sampler=sampler, n_sampled_goal=4, goal_selection_strategy="future", seed=0),
        learning_starts=50,
        train_freq=4,
        seed=0,
    )
    model.learn(300)
    assert isinstance(model.replay_buffer, HerReplayBuffer) and model.replay_buffer.size() == 300


def test_sb3_sac_runs_on_continuous_bit_flipping():
    env = BitFlippingEnv(n_bits=4, continuous=True, max_steps=4)
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs=dict(sampler="usr", seed=0),
        learning_starts=50,
        train_freq=8,
        batch_size=64,
        seed=0,
    )
    model.learn(200)
    assert model.replay_buffer.size() == 200
