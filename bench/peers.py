"""Adapters that put replaycore and its peers (stable-baselines3, cpprb, tianshou, torchrl)
behind one interface, so compare_peers.py times them on the same data in the same process.

Each adapter takes the transitions in the form its library's users hand them over (SB3: one
row per env; tianshou: a Batch; torchrl: a TensorDict) and prepared before timing, so the
timed call is the library's own add / sample / priority update.
An adapter whose library is not installed raises ImportError from its constructor.
"""

from __future__ import annotations

import numpy as np

from bench.workload import BATCH, NUM_ACTIONS, OBS_SHAPE


class Adapter:
    name = ""
    prioritized = False

    def fill(self, chunk) -> None:
        """Adds a chunk (obs, action, reward, next_obs, terminated) as fast as the library can."""
        raise NotImplementedError

    def add_args(self, chunk) -> list[tuple]:
        """One argument tuple per transition of `chunk`, for `self.add(*args)`."""
        raise NotImplementedError

    def add(self, *args) -> None:
        raise NotImplementedError

    def sample(self):
        raise NotImplementedError

    def sample_and_update(self, td):
        raise NotImplementedError


class Replaycore(Adapter):
    """A replaycore buffer; with ``action_dim``, continuous float32 actions of that size."""

    def __init__(self, kind: str, capacity: int, obs_shape=OBS_SHAPE, action_dim: int | None = None, **options):
        import replaycore as rc

        self.name = f"replaycore.{kind}"
        self.prioritized = kind == "per"
        if action_dim:
            options.update(action_shape=(action_dim,), action_dtype=np.float32)
        self.buffer = rc.make_buffer(kind, capacity=capacity, obs_shape=obs_shape, seed=0, **options)
        self.add = self.buffer.add
        self.add_batch = self.buffer.add_batch
        self._sample = self.buffer.sample
        self._update = self.buffer.update_priorities

    def fill(self, chunk):
        self.buffer.add_batch(*chunk)

    def add_args(self, chunk):
        obs, action, reward, next_obs, done = chunk
        actions = action if action.ndim > 1 else [int(a) for a in action]
        return [(obs[i], actions[i], float(reward[i]), next_obs[i], bool(done[i])) for i in range(len(action))]

    def batch_args(self, chunk, rows: int):
        obs, action, reward, next_obs, done = chunk
        return [
            (obs[i : i + rows], action[i : i + rows], reward[i : i + rows], next_obs[i : i + rows], done[i : i + rows])
            for i in range(0, len(action) - rows + 1, rows)
        ]

    def sample(self):
        return self._sample(BATCH)

    def sample_and_update(self, td):
        batch = self._sample(BATCH)
        self._update(batch.index, td)


class SB3(Adapter):
    """stable_baselines3.common.buffers.ReplayBuffer, default layout (obs and next_obs arrays);
    with ``n_step``, SB3's NStepReplayBuffer (n-step returns computed at sample time); with
    ``action_dim``, a Box action space of that size."""

    name = "sb3"

    def __init__(self, capacity: int, obs_shape=OBS_SHAPE, n_step: int | None = None, action_dim: int | None = None):
        import torch
        from gymnasium import spaces
        from stable_baselines3.common.buffers import NStepReplayBuffer, ReplayBuffer

        torch.set_num_threads(1)
        options = {} if n_step is None else {"n_steps": n_step, "gamma": 0.99}
        self.buffer = (ReplayBuffer if n_step is None else NStepReplayBuffer)(
            capacity,
            spaces.Box(0, 255, obs_shape, np.uint8),
            spaces.Box(-1, 1, (action_dim,), np.float32) if action_dim else spaces.Discrete(NUM_ACTIONS),
            device="cpu",
            n_envs=1,
            **options,
        )
        self.add = self.buffer.add
        self._sample = self.buffer.sample

    def fill(self, chunk):
        # SB3 has no batch add for one env; write its arrays where add() would.
        obs, action, reward, next_obs, done = chunk
        b = self.buffer
        rows = (b.pos + np.arange(len(action))) % b.buffer_size
        b.observations[rows, 0] = obs
        b.next_observations[rows, 0] = next_obs
        b.actions[rows, 0] = action.reshape(len(action), -1)
        b.rewards[rows, 0] = reward
        b.dones[rows, 0] = done
        b.full = b.full or b.pos + len(action) >= b.buffer_size
        b.pos = int((b.pos + len(action)) % b.buffer_size)

    def add_args(self, chunk):
        obs, action, reward, next_obs, done = chunk
        infos = [{}]
        return [
            (obs[i : i + 1], next_obs[i : i + 1], action[i : i + 1, None], reward[i : i + 1], done[i : i + 1], infos)
            for i in range(len(action))
        ]

    def sample(self):
        return self._sample(BATCH)


class Cpprb(Adapter):
    """cpprb.ReplayBuffer / PrioritizedReplayBuffer with obs and next_obs columns (its default);
    with ``n_step``, its ``Nstep`` option (n-step returns summed as transitions are added); with
    ``action_dim``, float32 actions of that size."""

    def __init__(
        self,
        capacity: int,
        prioritized: bool = False,
        obs_shape=OBS_SHAPE,
        n_step: int | None = None,
        action_dim: int | None = None,
    ):
        import cpprb

        env_dict = {
            "obs": {"shape": obs_shape, "dtype": np.uint8},
            "act": {"shape": action_dim, "dtype": np.float32} if action_dim else {"dtype": np.int64},
            "rew": {"dtype": np.float32},
            "next_obs": {"shape": obs_shape, "dtype": np.uint8},
            "done": {"dtype": np.bool_},
        }
        self.prioritized = prioritized
        self.name = "cpprb.per" if prioritized else "cpprb"
        options = {} if n_step is None else {"Nstep": {"size": n_step, "gamma": 0.99, "rew": "rew", "next": "next_obs"}}
        if prioritized:
            self.buffer = cpprb.PrioritizedReplayBuffer(capacity, env_dict, alpha=0.6, **options)
        else:
            self.buffer = cpprb.ReplayBuffer(capacity, env_dict, **options)
        self._add = self.buffer.add
        self._sample = self.buffer.sample

    def fill(self, chunk):
        obs, action, reward, next_obs, done = chunk
        self.buffer.add(obs=obs, act=action, rew=reward, next_obs=next_obs, done=done)

    def add_args(self, chunk):
        obs, action, reward, next_obs, done = chunk
        return [(obs[i], int(action[i]), float(reward[i]), next_obs[i], bool(done[i])) for i in range(len(action))]

    def add(self, obs, act, rew, next_obs, done):
        self._add(obs=obs, act=act, rew=rew, next_obs=next_obs, done=done)

    def sample(self):
        return self._sample(BATCH, beta=0.4) if self.prioritized else self._sample(BATCH)

    def sample_and_update(self, td):
        batch = self._sample(BATCH, beta=0.4)
        self.buffer.update_priorities(batch["indexes"], td)


class Tianshou(Adapter):
    def __init__(self, capacity: int, prioritized: bool = False, obs_shape=OBS_SHAPE):
        from tianshou.data import Batch, PrioritizedReplayBuffer, ReplayBuffer

        self.Batch = Batch
        self.prioritized = prioritized
        self.name = "tianshou.per" if prioritized else "tianshou"
        if prioritized:
            self.buffer = PrioritizedReplayBuffer(capacity, alpha=0.6, beta=0.4)
        else:
            self.buffer = ReplayBuffer(capacity)
        self.add = self.buffer.add
        self._sample = self.buffer.sample

    def fill(self, chunk):
        # tianshou's add takes one transition (or one per sub-buffer); there is no bulk add.
        for args in self.add_args(chunk):
            self.buffer.add(*args)

    def add_args(self, chunk):
        obs, action, reward, next_obs, done = chunk
        B = self.Batch
        return [
            (B(obs=obs[i], act=action[i], rew=reward[i], terminated=done[i], truncated=False, obs_next=next_obs[i]),)
            for i in range(len(action))
        ]

    def sample(self):
        return self._sample(BATCH)

    def sample_and_update(self, td):
        _, index = self._sample(BATCH)
        self.buffer.update_weight(index, td)


class TorchRL(Adapter):
    def __init__(self, capacity: int, prioritized: bool = False, obs_shape=OBS_SHAPE):
        import torch
        from tensordict import TensorDict
        from torchrl.data import LazyTensorStorage, TensorDictPrioritizedReplayBuffer, TensorDictReplayBuffer

        torch.set_num_threads(1)
        self.torch, self.TensorDict = torch, TensorDict
        self.prioritized = prioritized
        self.name = "torchrl.per" if prioritized else "torchrl"
        storage = LazyTensorStorage(capacity)
        if prioritized:
            self.buffer = TensorDictPrioritizedReplayBuffer(
                alpha=0.6, beta=0.4, storage=storage, batch_size=BATCH, priority_key="td_error"
            )
        else:
            self.buffer = TensorDictReplayBuffer(storage=storage, batch_size=BATCH)
        self.add = self.buffer.add
        self._sample = self.buffer.sample

    def _td(self, chunk, batch_size):
        obs, action, reward, next_obs, done = (self.torch.as_tensor(x) for x in chunk)
        return self.TensorDict(
            {"observation": obs, "action": action, "reward": reward, "next_observation": next_obs, "done": done},
            batch_size=batch_size,
        )

    def fill(self, chunk):
        self.buffer.extend(self._td(chunk, [len(chunk[1])]))

    def add_args(self, chunk):
        obs, action, reward, next_obs, done = chunk
        return [(self._td((obs[i], action[i], reward[i], next_obs[i], done[i]), []),) for i in range(len(action))]

    def sample(self):
        return self._sample()

    def sample_and_update(self, td):
        batch = self._sample()
        self.buffer.update_priority(batch["index"], self.torch.as_tensor(td))


PEERS = {"sb3": SB3, "cpprb": Cpprb, "tianshou": Tianshou, "torchrl": TorchRL}
