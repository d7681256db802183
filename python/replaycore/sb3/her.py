"""HerReplayBuffer: SB3's hindsight experience replay buffer over any replaycore sampler."""

from __future__ import annotations

import copy
import warnings
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv, VecNormalize
from stable_baselines3.her.goal_selection_strategy import KEY_TO_GOAL_STRATEGY, GoalSelectionStrategy
from stable_baselines3.her.her_replay_buffer import HerReplayBuffer as SB3HerReplayBuffer

from replaycore import _validation as check
from replaycore.hindsight import HindsightSampler, strategy_name
from replaycore.sb3.base import ReplaycoreReplayBuffer
from replaycore.sb3.samples import WeightedDictReplayBufferSamples

GOAL_KEYS = ("achieved_goal", "desired_goal")


def _sb3_buffer_class(sampler: Any) -> type[ReplaycoreReplayBuffer]:
    from replaycore.sb3.buffers import SB3_BUFFERS

    if (
        isinstance(sampler, type)
        and issubclass(sampler, ReplaycoreReplayBuffer)
        and hasattr(sampler, "replaycore_class")
    ):
        return sampler
    if not isinstance(sampler, str):
        raise TypeError(
            f"sampler: expected one of {', '.join(map(repr, SB3_BUFFERS))} or a replaycore.sb3 buffer class, "
            f"got {type(sampler).__name__}"
        )
    if sampler not in SB3_BUFFERS:
        raise ValueError(f"sampler: expected one of {', '.join(map(repr, SB3_BUFFERS))}, got {sampler!r}")
    return SB3_BUFFERS[sampler]


class HerReplayBuffer(ReplaycoreReplayBuffer, SB3HerReplayBuffer):  # type: ignore[misc]  # _get_samples refuses
    """SB3's :class:`~stable_baselines3.HerReplayBuffer` with replaycore's storage and sampling.

    Usable as ``replay_buffer_class=replaycore.sb3.HerReplayBuffer`` in SB3's SAC, TD3, DDPG and
    DQN (it subclasses SB3's class, so the algorithm passes ``env`` itself), with SB3's
    ``replay_buffer_kwargs``::

        (buffer_size, observation_space, action_space, env, device="auto", n_envs=1,
         optimize_memory_usage=False, handle_timeout_termination=True, n_sampled_goal=4,
         goal_selection_strategy="future", copy_info_dict=False, *, sampler="uer", **options)

    * ``observation_space``: a ``spaces.Dict`` with ``achieved_goal`` and ``desired_goal`` keys of
      one space (and any others, usually ``observation``).
    * ``env``: the VecEnv whose first env's ``compute_reward(achieved_goal, desired_goal, infos)``
      recomputes the relabeled rows' rewards, in one vectorised call per batch.
    * ``n_sampled_goal`` and ``goal_selection_strategy`` (``"future"``, ``"final"``,
      ``"episode"`` or SB3's ``GoalSelectionStrategy``): SB3's. ``int(her_ratio * batch_size)``
      rows of each batch, ``her_ratio = 1 - 1 / (n_sampled_goal + 1)``, get a goal achieved in
      their episode (at or after the step for ``"future"``, its last step for ``"final"``, any
      step for ``"episode"``), read from that step's ``next_obs["achieved_goal"]``.
    * ``copy_info_dict``: keep each step's info dict and pass deep copies of the relabeled rows'
      to ``compute_reward`` (empty dicts otherwise), as SB3 does.
    * ``handle_timeout_termination``: as in every replaycore SB3 buffer: a time-limit
      truncation is stored as truncated (it ends the episode and bootstraps).
    * ``sampler`` (going beyond SB3 and the thesis): which replaycore sampler draws the
      transitions: ``"uer"`` (uniform, SB3's behaviour, the default), ``"per"``, ``"usr"``,
      ``"usar"``, ``"ter"`` or ``"psr"``. Its options (``alpha``, ``beta``, ``encoder``,
      ``seed``, ...) are keywords, as for the other classes. Samples carry ``weights``
      (importance weights for PER and PSR, 1.0 otherwise) and ``indices``; priorities updated
      with ``indices`` go to the drawn transitions. ``n_step``/``n_steps`` must stay 1.

    Differences from SB3's buffer: SB3 samples finished episodes only and drops a whole episode
    once its first step is overwritten; this buffer samples every live transition. An episode
    still in progress is relabeled only with goals up to its newest step, and an episode partly
    evicted by FIFO with its live steps only. The relabeled rows are a random subset of the
    batch rather than its first rows (so PER's stratified rows are not relabeled by segment).

    ``truncate_last_trajectory()`` (called by SB3's ``load_replay_buffer(...,
    truncate_last_traj=True)``) ends every env's episode in progress by setting the truncated
    flag of its newest stored step, so the next steps start new episodes and no goal of the
    old episode is drawn from them. SB3 marks the step done, terminal when
    ``handle_timeout_termination=False``; here it is always a truncation (it bootstraps).
    Saving and loading go through ``model.save_replay_buffer`` / ``model.load_replay_buffer``;
    ``env`` is not pickled (``set_env`` sets it again, as in SB3).
    """

    env: VecEnv | None

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Dict,
        action_space: spaces.Space,
        env: VecEnv | None,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        n_sampled_goal: int = 4,
        goal_selection_strategy: GoalSelectionStrategy | str = "future",
        copy_info_dict: bool = False,
        *,
        sampler: Any = "uer",
        **options: Any,
    ) -> None:
        # Every argument is checked before anything is built.
        if not isinstance(observation_space, spaces.Dict):
            raise TypeError(
                "observation_space: expected a gymnasium spaces.Dict with 'achieved_goal' and 'desired_goal' keys, "
                f"got {type(observation_space).__name__}"
            )
        missing = [key for key in GOAL_KEYS if key not in observation_space.spaces]
        if missing:
            raise ValueError(
                f"observation_space: expected the keys 'achieved_goal' and 'desired_goal', missing "
                f"{', '.join(map(repr, missing))} (has {', '.join(map(repr, observation_space.spaces))})"
            )
        self.goal_selection_strategy = KEY_TO_GOAL_STRATEGY[strategy_name(goal_selection_strategy)]
        n_sampled_goal = check.integer("n_sampled_goal", n_sampled_goal)
        if n_sampled_goal < 0:
            raise ValueError(f"n_sampled_goal: expected an integer >= 0, got {n_sampled_goal}")
        if options.get("n_step", 1) != 1 or options.get("n_steps", 1) != 1:
            name = "n_steps" if "n_steps" in options else "n_step"
            raise ValueError(
                f"{name}: hindsight relabeling recomputes one-step rewards; expected 1, got {options[name]}"
            )
        self.replaycore_class = _sb3_buffer_class(sampler).replaycore_class  # type: ignore[misc]
        self.sampler = self.replaycore_class.name
        super().__init__(
            buffer_size,
            observation_space,
            action_space,
            device,
            n_envs=n_envs,
            optimize_memory_usage=optimize_memory_usage,
            handle_timeout_termination=handle_timeout_termination,
            **options,
        )
        self.env = env
        self.copy_info_dict = bool(copy_info_dict)
        self.n_sampled_goal = n_sampled_goal
        self._new_relabeler()
        self.her_ratio = self._relabeler.her_ratio
        self._reset_infos()

    def _new_relabeler(self) -> None:
        self._relabeler = HindsightSampler(
            self.replaycore_buffer, self._compute_reward, self.n_sampled_goal, self.goal_selection_strategy.name
        )

    def _reset_infos(self) -> None:
        # The info dict of each stored step, by slot (index % capacity), with copy_info_dict.
        capacity = self.replaycore_buffer.capacity
        infos = np.array([{} for _ in range(capacity)], dtype=object) if self.copy_info_dict else None
        self.infos = infos  # type: ignore[assignment]  # SB3's is always an array; None without copy_info_dict

    # -- SB3's environment handling ------------------------------------------------------
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        del state["env"]  # environments do not, in general, pickle
        del state["_relabeler"]  # holds a bound method of self; rebuilt on load
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.env = None  # set_env() before sampling, as in SB3
        self._new_relabeler()

    def set_env(self, env: VecEnv) -> None:
        """Sets the environment after unpickling (SB3's ``load_replay_buffer`` calls it)."""
        if self.env is not None:
            raise ValueError("Trying to set env of already initialized environment.")
        self.env = env

    def _compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, infos: list[dict]) -> np.ndarray:
        if self.env is None:
            raise ValueError(
                "env: HerReplayBuffer needs the VecEnv to recompute rewards; pass env= or call set_env(env) after loading"
            )
        # In the goal space's dtype, as SB3's buffer holds them (replaycore stores a MultiBinary as bool).
        space = self.observation_space["achieved_goal"]  # type: ignore[index]
        if space.dtype is not None and achieved_goal.dtype != space.dtype:
            achieved_goal, desired_goal = achieved_goal.astype(space.dtype), desired_goal.astype(space.dtype)
        if isinstance(self.env, VecEnv):
            # The first env's method, as SB3 does: every env is assumed to compute rewards alike.
            rewards = self.env.env_method("compute_reward", achieved_goal, desired_goal, infos, indices=[0])[0]
        else:
            rewards = self.env.unwrapped.compute_reward(achieved_goal, desired_goal, infos)  # type: ignore[attr-defined]
        return np.asarray(rewards, dtype=np.float32)

    # -- adding and sampling ------------------------------------------------------------
    def add(  # type: ignore[override]
        self,
        obs: dict[str, np.ndarray],
        next_obs: dict[str, np.ndarray],
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        first = self.replaycore_buffer.total_added
        super().add(obs, next_obs, action, reward, done, infos)  # type: ignore[arg-type]  # dicts: a Dict space
        if self.infos is not None:
            capacity = len(self.infos)
            for env_index in range(self.n_envs):
                info = infos[env_index] if isinstance(infos, (list, tuple)) else {}
                self.infos[(first + env_index) % capacity] = info

    def sample(  # type: ignore[override]
        self, batch_size: int, env: VecNormalize | None = None
    ) -> WeightedDictReplayBufferSamples:
        """Draws ``batch_size`` transitions with the sampler, relabels ``int(her_ratio * batch_size)``
        of them (a random subset of the rows) and returns SB3's ``DictReplayBufferSamples``
        (with ``weights`` and ``indices``), normalized by ``env`` after relabeling as in SB3."""
        infos = None if self.infos is None else self._copied_infos
        batch, _ = self._relabeler.sample_relabeled(batch_size, infos)
        return self._samples(batch, batch_size, env)  # type: ignore[return-value]

    def _copied_infos(self, indices: np.ndarray) -> list[dict[str, Any]]:
        assert self.infos is not None
        return copy.deepcopy(list(self.infos[indices % len(self.infos)]))

    def truncate_last_trajectory(self) -> None:
        """Ends every env's episode in progress at its newest stored step (marked truncated).

        SB3's ``load_replay_buffer(path, truncate_last_traj=True)`` calls it: the episode the
        buffer was saved in is then not continued by the steps that follow the load.
        """
        if self.replaycore_buffer._core.truncate_episodes():
            warnings.warn(
                "The last trajectory in the replay buffer will be truncated.\n"
                "If you are in the same episode as when the replay buffer was saved,\n"
                "you should use `truncate_last_trajectory=False` to avoid that issue.",
                stacklevel=2,
            )

    def reset(self) -> None:
        super().reset()
        self._new_relabeler()
        self._reset_infos()
