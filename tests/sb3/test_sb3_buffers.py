"""replaycore.sb3 buffers on their own: SB3's constructor and shapes, replaycore's storage,
time limits with several envs, device placement and pickling."""

import functools
import pickle

import numpy as np
import pytest

import replaycore as rc

pytest.importorskip("stable_baselines3")
import gymnasium as gym  # noqa: E402
import torch  # noqa: E402
from gymnasium import spaces  # noqa: E402
from stable_baselines3.common.buffers import ReplayBuffer  # noqa: E402
from stable_baselines3.common.type_aliases import ReplayBufferSamples  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize  # noqa: E402

from replaycore.sb3 import (  # noqa: E402
    SB3_BUFFERS,
    PrioritizedReplayBuffer,
    TopologicalReplayBuffer,
    UniformReplayBuffer,
    UniformStateReplayBuffer,
)

OBS_SPACE = spaces.Box(0, 255, (2, 3), np.uint8)
ACTION_SPACE = spaces.Discrete(4)


def step_rows(step, n_envs):
    """One step of n_envs envs whose fields all encode (step, env), so a sample can be checked:
    obs is filled with 10 * step + env, next_obs with that + 1, action = env, reward = the obs value."""
    values = 10 * step + np.arange(n_envs)
    obs = np.broadcast_to(values[:, None, None], (n_envs, 2, 3)).astype(np.uint8)
    return obs, obs + 1, np.arange(n_envs) % 4, values.astype(np.float32)


def filled(cls=UniformReplayBuffer, n_envs=1, steps=20, **options):
    buffer = cls(200, OBS_SPACE, ACTION_SPACE, device="cpu", n_envs=n_envs, seed=0, **options)
    for step in range(steps):
        obs, next_obs, action, reward = step_rows(step, n_envs)
        buffer.add(obs, next_obs, action, reward, np.zeros(n_envs, bool), [{} for _ in range(n_envs)])
    return buffer


@pytest.mark.parametrize("cls", list(SB3_BUFFERS.values()), ids=list(SB3_BUFFERS))
def test_is_an_sb3_replay_buffer_without_its_arrays(cls):
    buffer = cls(100, OBS_SPACE, ACTION_SPACE, "cpu", n_envs=3)  # device positional, as CleanRL passes it
    assert isinstance(buffer, ReplayBuffer)
    assert buffer.device == torch.device("cpu")
    assert buffer.buffer_size == 33 and buffer.replaycore_buffer.capacity == 99
    assert isinstance(buffer.replaycore_buffer, cls.replaycore_class)
    for array in ("observations", "next_observations", "actions", "rewards", "timeouts"):
        assert not hasattr(buffer, array), f"SB3 allocated {array}"
    assert not isinstance(buffer.dones, np.ndarray)  # a write-only stand-in, see test_sb3_dqn


def test_samples_have_sb3_shapes_and_consistent_rows():
    samples = filled(n_envs=2).sample(64)
    assert isinstance(samples, ReplayBufferSamples)
    assert samples.observations.shape == (64, 2, 3) and samples.observations.dtype == torch.uint8
    assert samples.next_observations.shape == (64, 2, 3)
    assert samples.actions.shape == (64, 1) and samples.actions.dtype == torch.int64
    assert samples.rewards.shape == (64, 1) and samples.rewards.dtype == torch.float32
    assert samples.dones.shape == (64, 1) and samples.dones.dtype == torch.float32
    assert samples.discounts is None
    assert samples.weights.shape == (64, 1) and samples.indices.shape == (64,)
    value = samples.observations[:, 0, 0].long()
    assert torch.equal(samples.next_observations[:, 0, 0].long(), value + 1)
    assert torch.equal(samples.actions[:, 0], value % 10 % 4)
    assert torch.equal(samples.rewards[:, 0], value.float())
    assert not samples.dones.any()


def test_size_pos_and_full_count_rows_as_sb3_does():
    buffer = filled(n_envs=2, steps=0)
    assert buffer.buffer_size == 100 and buffer.size() == 0
    for step in range(101):
        buffer.add(*step_rows(step % 20, 2), np.zeros(2, bool), [{}, {}])
    assert (buffer.size(), buffer.pos, buffer.full) == (100, 1, True)
    assert len(buffer.replaycore_buffer) == 200


def stored_flags(buffer):
    everything = np.arange(buffer.replaycore_buffer.oldest_index, buffer.replaycore_buffer.total_added)
    stored = buffer.replaycore_buffer.get(everything)
    return stored.terminated.tolist(), stored.truncated.tolist()


SB3_INFOS = [{"TimeLimit.truncated": True, "terminal_observation": None}, {}, {"TimeLimit.truncated": False}]
GYMNASIUM_INFOS = {
    "TimeLimit.truncated": np.array([True, False, True]),
    "_TimeLimit.truncated": np.array([True, False, False]),
}


@pytest.mark.parametrize("infos", [SB3_INFOS, GYMNASIUM_INFOS], ids=["sb3-list", "gymnasium-dict"])
def test_timeouts_with_several_envs_are_truncations_not_terminals(infos):
    # env 0 hit its time limit, envs 1 and 2 terminated.
    buffer = filled(n_envs=3, steps=0)
    buffer.add(*step_rows(0, 3), np.ones(3, bool), infos)
    assert stored_flags(buffer) == ([False, True, True], [True, False, False])
    samples = buffer.sample(200)
    env = samples.observations[:, 0, 0].long() % 10
    assert torch.equal(samples.dones[:, 0], (env != 0).float())


def test_without_timeout_handling_every_done_is_terminal():
    buffer = UniformReplayBuffer(30, OBS_SPACE, ACTION_SPACE, "cpu", n_envs=3, handle_timeout_termination=False)
    buffer.add(*step_rows(0, 3), np.ones(3, bool), SB3_INFOS)
    assert stored_flags(buffer) == ([True, True, True], [False, False, False])


def test_each_env_s_next_obs_is_shared_with_its_following_obs():
    # Two interleaved chains: env e's obs at a step is its next_obs of the step before. With
    # num_envs passed on correctly, replaycore stores each of those observations once.
    buffer = filled(n_envs=2, steps=0)
    for step in range(10):
        obs = np.stack([np.full((2, 3), 10 * env + step, np.uint8) for env in range(2)])
        buffer.add(obs, obs + 1, np.zeros(2), np.zeros(2), np.zeros(2, bool), [{}, {}])
    assert buffer.replaycore_buffer.pooled_frames == 0
    assert len(buffer.replaycore_buffer) == 20


def test_options_reach_the_replaycore_buffer():
    per = PrioritizedReplayBuffer(10, OBS_SPACE, ACTION_SPACE, alpha=0.3, beta=0.5, eps=1e-3)
    assert (per.replaycore_buffer.alpha, per.beta, per.replaycore_buffer.eps) == (0.3, 0.5, 1e-3)
    per.beta = 0.9
    assert per.replaycore_buffer.beta == 0.9
    ter = TopologicalReplayBuffer(10, OBS_SPACE, ACTION_SPACE, mix_ratio=0.25, mix_with="uniform")
    assert (ter.replaycore_buffer.mix_ratio, ter.replaycore_buffer.mix_with) == (0.25, "uer")
    usr = UniformStateReplayBuffer(10, OBS_SPACE, ACTION_SPACE, encoder=rc.ExactHash())
    assert isinstance(usr.replaycore_buffer.encoder, rc.ExactHash)


def test_encoders_may_be_given_as_factories_and_buffers_with_encoders_pickle():
    exact = UniformStateReplayBuffer(10, OBS_SPACE, ACTION_SPACE, encoder=rc.ExactHash)
    projection = UniformStateReplayBuffer(
        10, OBS_SPACE, ACTION_SPACE, encoder=functools.partial(rc.RandomProjection, dim=5, seed=2)
    )
    assert isinstance(exact.replaycore_buffer.encoder, rc.ExactHash)
    assert (projection.replaycore_buffer.encoder.dim, projection.replaycore_buffer.encoder.seed) == (5, 2)
    instance = UniformStateReplayBuffer(10, OBS_SPACE, ACTION_SPACE, encoder=rc.ExactHash())
    clone = pickle.loads(pickle.dumps(instance))
    assert isinstance(clone.replaycore_buffer.encoder, rc.ExactHash)
    clone.reset()
    assert isinstance(clone.replaycore_buffer.encoder, rc.ExactHash)
    with pytest.raises(TypeError, match="encoder: expected a replaycore.RandomProjection or replaycore.ExactHash"):
        UniformStateReplayBuffer(10, OBS_SPACE, ACTION_SPACE, encoder="exact")
    with pytest.raises(TypeError, match="encoder: expected the factory to return a replaycore encoder, got int"):
        UniformStateReplayBuffer(10, OBS_SPACE, ACTION_SPACE, encoder=int)


def test_bad_arguments_are_rejected_with_clear_errors():
    with pytest.raises(TypeError, match="alpha"):
        UniformReplayBuffer(10, OBS_SPACE, ACTION_SPACE, alpha=0.5)
    with pytest.raises(TypeError, match="capacity, num_envs: set from buffer_size"):
        UniformReplayBuffer(10, OBS_SPACE, ACTION_SPACE, capacity=5, num_envs=2)
    with pytest.raises(
        TypeError, match="action_space: expected a gymnasium Discrete, Box, MultiDiscrete or MultiBinary"
    ):
        UniformReplayBuffer(10, OBS_SPACE, spaces.Tuple([ACTION_SPACE, ACTION_SPACE]))
    with pytest.raises(TypeError, match="action_space: expected a Box of floats"):
        UniformReplayBuffer(10, OBS_SPACE, spaces.Box(0, 3, (2,), np.int64))
    with pytest.raises(TypeError, match="observation_space: expected a gymnasium Box, Discrete"):
        UniformReplayBuffer(10, spaces.Tuple([OBS_SPACE, OBS_SPACE]), ACTION_SPACE)
    with pytest.raises(TypeError, match=r"observation_space\['a'\]: expected a gymnasium Box, Discrete"):
        UniformReplayBuffer(10, spaces.Dict({"a": spaces.Text(5)}), ACTION_SPACE)
    with pytest.raises(ValueError, match="n_envs: expected an integer >= 1, got 0"):
        UniformReplayBuffer(10, OBS_SPACE, ACTION_SPACE, n_envs=0)
    buffer = filled(n_envs=2, steps=0)
    obs, next_obs, action, reward = step_rows(0, 2)
    with pytest.raises(ValueError, match=r"obs: expected 2 observation\(s\) of shape \(2, 3\), got shape \(1, 2, 3\)"):
        buffer.add(obs[:1], next_obs, action, reward, np.zeros(2, bool), [{}, {}])
    with pytest.raises(ValueError, match="infos: expected one dict per env"):
        buffer.add(obs, next_obs, action, reward, np.zeros(2, bool), [{}])
    with pytest.raises(TypeError, match=r"action: expected integer actions for Discrete\(4\), got \[0.5"):
        buffer.add(obs, next_obs, action + 0.5, reward, np.zeros(2, bool), [{}, {}])
    with pytest.raises(NotImplementedError, match="call sample"):
        buffer._get_samples(np.zeros(1, int))


def test_other_observation_spaces_are_stored_in_replaycore_dtypes():
    layouts = [
        (spaces.Box(-1.0, 1.0, (3,), np.float64), (3,), np.float32),
        (spaces.Box(0, 1000, (2,), np.int64), (2,), np.float32),
        (spaces.Discrete(7), (1,), np.uint8),
        (spaces.MultiBinary(5), (5,), np.bool_),
        (spaces.MultiDiscrete([3, 4]), (2,), np.uint8),
    ]
    for space, shape, dtype in layouts:
        buffer = UniformReplayBuffer(10, space, ACTION_SPACE, n_envs=2)
        assert (buffer.replaycore_buffer.obs_shape, buffer.replaycore_buffer.obs_dtype) == (shape, np.dtype(dtype)), (
            space
        )
        obs = np.stack([space.sample() for _ in range(2)])
        buffer.add(obs, obs, np.zeros(2), np.zeros(2), np.zeros(2, bool), [{}, {}])
        sampled = buffer.sample(4).observations
        assert sampled.shape == (4, *shape)
    discrete = UniformReplayBuffer(10, spaces.Discrete(7), ACTION_SPACE)
    discrete.add(np.array([5]), np.array([6]), np.array([1]), np.array([0.0]), np.array([False]), [{}])
    assert discrete.sample(1).observations.tolist() == [[5]]


def test_placement_on_the_buffer_device_follows_reassignment():
    buffer = filled()
    assert buffer.sample(4).observations.device.type == "cpu"
    buffer.device = torch.device("meta")  # what SB3's load_replay_buffer does with the model's device
    samples = buffer.sample(4)
    for tensor in (
        samples.observations,
        samples.actions,
        samples.next_observations,
        samples.dones,
        samples.rewards,
        samples.weights,
    ):
        assert tensor.device.type == "meta"


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_cuda_device_gets_cuda_tensors():
    buffer = filled(n_envs=2)
    buffer.device = torch.device("cuda")
    samples = buffer.sample(8)
    assert samples.observations.is_cuda and samples.actions.is_cuda and samples.weights.is_cuda
    assert torch.equal(samples.next_observations.long() - 1, samples.observations.long())


@pytest.mark.parametrize("name", list(SB3_BUFFERS))
def test_pickle_round_trip_gives_identical_later_samples(name):
    original = filled(SB3_BUFFERS[name], n_envs=2, steps=30)
    original.update_priorities(original.sample(16).indices, np.linspace(0.1, 3.0, 16))
    clone = pickle.loads(pickle.dumps(original))
    assert type(clone) is type(original)
    assert (clone.pos, clone.full, clone.size(), clone.n_envs) == (original.pos, original.full, original.size(), 2)
    for _ in range(3):
        a, b = original.sample(32), clone.sample(32)
        for x, y in zip(a, b):
            if x is not None:
                assert torch.equal(x, y)
        np.testing.assert_array_equal(a.indices, b.indices)
        original.update_priorities(a.indices, a.rewards[:, 0])
        clone.update_priorities(b.indices, b.rewards[:, 0])


def test_vec_normalize_env_normalizes_sampled_observations_and_rewards():
    env = VecNormalize(DummyVecEnv([lambda: gym.make("CartPole-v1")]))
    env.reset()
    for _ in range(50):  # gathers running statistics
        env.step(np.array([env.action_space.sample()]))
    space = env.observation_space
    buffer = UniformReplayBuffer(100, space, env.action_space, seed=3)
    rng = np.random.default_rng(0)
    for _ in range(20):
        obs = rng.normal(size=(1, 4)).astype(np.float32)
        buffer.add(obs, obs * 2, np.zeros(1), rng.normal(size=1), np.zeros(1, bool), [{}])
    raw = pickle.loads(pickle.dumps(buffer)).sample(8)  # the same draw, unnormalized
    normalized = buffer.sample(8, env=env)
    np.testing.assert_allclose(normalized.observations.numpy(), env.normalize_obs(raw.observations.numpy()), rtol=1e-6)
    np.testing.assert_allclose(normalized.rewards.numpy(), env.normalize_reward(raw.rewards.numpy()), rtol=1e-6)
    assert not torch.equal(normalized.observations, raw.observations)


def test_unseeded_buffers_follow_numpy_global_seed_like_sb3():
    draws = []
    for _ in range(2):
        np.random.seed(7)
        buffer = UniformReplayBuffer(100, OBS_SPACE, ACTION_SPACE)
        for step in range(20):
            buffer.add(*step_rows(step, 1), np.zeros(1, bool), [{}])
        draws.append(buffer.sample(16).indices)
    np.testing.assert_array_equal(draws[0], draws[1])


def test_reset_empties_the_buffer_and_keeps_its_options():
    buffer = filled(PrioritizedReplayBuffer, steps=5, alpha=0.2)
    buffer.reset()
    assert (buffer.size(), buffer.pos, buffer.full, len(buffer.replaycore_buffer)) == (0, 0, False, 0)
    assert buffer.replaycore_buffer.alpha == 0.2


def test_sb3s_n_steps_is_accepted_as_n_step():
    buffer = UniformReplayBuffer(10, OBS_SPACE, ACTION_SPACE, n_steps=3, gamma=0.9)
    assert (buffer.replaycore_buffer.n_step, buffer.replaycore_buffer.gamma) == (3, 0.9)
    with pytest.raises(TypeError, match="n_steps: the same option as n_step; give one of them"):
        UniformReplayBuffer(10, OBS_SPACE, ACTION_SPACE, n_steps=3, n_step=3)


def test_the_dqn_example_asks_the_buffer_not_the_class_whether_it_is_prioritized():
    # On the class, `prioritized` is a property object, always truthy; on a buffer it says
    # whether that buffer keeps priorities (TER mixed with UER keeps none).
    from paths import ROOT
    from replaycore.sb3 import SB3_BUFFERS

    for row in rc.SAMPLERS:  # with their defaults, the buffers that take PER's options keep priorities
        assert SB3_BUFFERS[row.name](16, OBS_SPACE, ACTION_SPACE, seed=0).prioritized is row.prioritized
    assert not SB3_BUFFERS["ter"](16, OBS_SPACE, ACTION_SPACE, mix_with="uer").prioritized
    source = (ROOT / "examples" / "sb3_dqn.py").read_text()
    assert "AnnealBeta(args.steps) if model.replay_buffer.prioritized else None" in source
    assert "buffer_class.prioritized" not in source
