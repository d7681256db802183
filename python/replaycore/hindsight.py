"""Hindsight relabeling (HER) over any replaycore buffer with dict observations.

:class:`HindsightSampler` draws a batch with the buffer's own sampler (UER, PER, USR, USAR, TER
or PSR) and relabels a fraction of its rows with goals achieved later in their episode, as
SB3's ``HerReplayBuffer`` does; :class:`replaycore.sb3.HerReplayBuffer` is the SB3 class built
on it. The goal indices are drawn in the C++ core (the episode index and the strategies:
``cpp/replaycore/episode_index.hpp``, ``goal_draws.hpp``) with the buffer's seeded RNG; the
rewards of the relabeled rows are recomputed with one vectorised ``compute_reward`` call.
"""

from __future__ import annotations

from collections.abc import Callable
from enum import Enum
from typing import Any, cast

import numpy as np

from replaycore import _validation as check
from replaycore.batch import Batch
from replaycore.buffers.base import ReplayBuffer
from replaycore.torch_output import TorchBatch, batch_to_torch, resolve_device

STRATEGIES = ("future", "final", "episode")

# compute_reward(achieved_goal, desired_goal, infos) -> rewards, one per row (gymnasium-robotics'
# GoalEnv signature): rows of achieved goals, rows of desired goals and one info dict per row.
RewardFunction = Callable[[np.ndarray, np.ndarray, list[dict[str, Any]]], Any]


def her_ratio(n_sampled_goal: int) -> float:
    """The fraction of a batch relabeled for ``n_sampled_goal`` virtual goals per real transition,
    SB3's ``1 - 1 / (n_sampled_goal + 1)``."""
    return 1 - (1.0 / (n_sampled_goal + 1))


def strategy_name(strategy: Any) -> str:
    """``"future"``, ``"final"`` or ``"episode"`` from a string (any case) or an Enum member of
    that name (SB3's ``GoalSelectionStrategy``); ValueError/TypeError naming the argument."""
    if isinstance(strategy, Enum):
        strategy = strategy.name
    if not isinstance(strategy, str):
        raise TypeError(
            "goal_selection_strategy: expected 'future', 'final', 'episode' or a GoalSelectionStrategy, "
            f"got {type(strategy).__name__}"
        )
    name = strategy.lower()
    if name not in STRATEGIES:
        raise ValueError(f"goal_selection_strategy: expected 'future', 'final' or 'episode', got {strategy!r}")
    return name


class HindsightSampler:
    """Samples a replaycore buffer with hindsight relabeling, for CleanRL-style loops.

    A relabeled row's goal is the ``next_obs[achieved_goal_key]`` of the chosen step; it
    replaces ``desired_goal`` in both ``obs`` and ``next_obs``, and ``reward`` becomes
    ``compute_reward(next_obs[achieved_goal_key], new goal, infos)``. Everything else
    (action, ``terminated``, ``weight``, ``index``) is the drawn transition's: priorities
    updated with ``index`` go to it, and its replay counter counts the draw once; the goal's
    step is read, not replayed. An episode still in progress is relabeled only with goals up
    to its newest step, and an episode partly evicted by FIFO with its live steps only.

    Parameters
    ----------
    buffer:
        A replaycore buffer with dict observations (``obs_spec``) holding ``achieved_goal_key``
        and ``desired_goal_key`` columns of one shape, and ``n_step=1``. Any sampler.
    compute_reward:
        ``compute_reward(achieved_goal, desired_goal, infos)``, vectorised over rows (a
        gymnasium-robotics env's ``env.unwrapped.compute_reward``); it is called once per
        ``sample`` with the relabeled rows only.
    n_sampled_goal:
        Virtual goals per real transition: ``int(her_ratio * batch_size)`` rows of each batch
        are relabeled, ``her_ratio = 1 - 1 / (n_sampled_goal + 1)`` (SB3's rule; 4 gives 0.8).
    goal_selection_strategy:
        ``"future"`` (a goal achieved at this step or later in the episode), ``"final"`` (the
        episode's last) or ``"episode"`` (any step of the episode); SB3's enum is accepted.
    achieved_goal_key, desired_goal_key:
        The columns of the goals (SB3's and gymnasium-robotics' names by default).
    """

    def __init__(
        self,
        buffer: ReplayBuffer,
        compute_reward: RewardFunction,
        n_sampled_goal: int = 4,
        goal_selection_strategy: Any = "future",
        *,
        achieved_goal_key: str = "achieved_goal",
        desired_goal_key: str = "desired_goal",
    ) -> None:
        if not isinstance(buffer, ReplayBuffer):
            raise TypeError(f"buffer: expected a replaycore buffer, got {type(buffer).__name__}")
        spec = buffer.obs_spec
        if spec is None:
            raise ValueError(
                "buffer: expected a buffer with dict observations (obs_spec) holding the goals, "
                "got one with array observations"
            )
        for name, key in (("achieved_goal_key", achieved_goal_key), ("desired_goal_key", desired_goal_key)):
            if key not in spec:
                raise ValueError(
                    f"{name}: expected one of the buffer's obs_spec columns ({', '.join(map(repr, spec))}), got {key!r}"
                )
        if spec[achieved_goal_key] != spec[desired_goal_key]:
            raise ValueError(
                f"obs_spec: the goal columns must have one shape and dtype, got {achieved_goal_key!r} "
                f"{spec[achieved_goal_key]} and {desired_goal_key!r} {spec[desired_goal_key]}"
            )
        if buffer.n_step != 1:
            raise ValueError(
                f"buffer: hindsight relabeling recomputes one-step rewards; expected n_step=1, got n_step={buffer.n_step}"
            )
        if not callable(compute_reward):
            raise TypeError(f"compute_reward: expected a callable, got {type(compute_reward).__name__}")
        n_sampled_goal = check.integer("n_sampled_goal", n_sampled_goal)
        if n_sampled_goal < 0:
            raise ValueError(f"n_sampled_goal: expected an integer >= 0, got {n_sampled_goal}")
        self.buffer = buffer
        self.compute_reward = compute_reward
        self.n_sampled_goal = n_sampled_goal
        self.her_ratio = her_ratio(n_sampled_goal)
        self.goal_selection_strategy = strategy_name(goal_selection_strategy)
        self.achieved_goal_key = achieved_goal_key
        self.desired_goal_key = desired_goal_key

    def sample(self, batch_size: int, device: Any = None, infos: Any = None) -> Batch | TorchBatch:
        """Draws ``batch_size`` transitions with the buffer's sampler and relabels
        ``int(her_ratio * batch_size)`` of them, a random subset of the rows.

        ``infos``, when given, is called with the relabeled rows' indices and returns their
        info dicts for ``compute_reward`` (empty dicts otherwise). ``device`` as in
        :meth:`replaycore.ReplayBuffer.sample`.
        """
        target = None if device is None else resolve_device(device)
        batch, _ = self.sample_relabeled(batch_size, infos)
        return batch if target is None else batch_to_torch(batch, target)

    def sample_relabeled(self, batch_size: int, infos: Any = None) -> tuple[Batch, np.ndarray]:
        """:meth:`sample` as numpy, and each row's goal index (``-1`` for a row kept as stored)."""
        batch_size = check.integer("batch_size", batch_size)
        relabel_count = int(self.her_ratio * batch_size) if batch_size > 0 else 0
        # The core draws the goals and writes them into the relabeled rows' desired goals.
        sampled, goals, _ = self.buffer._core.sample_with_goals(
            batch_size, self.goal_selection_strategy, relabel_count, self.achieved_goal_key, self.desired_goal_key
        )
        batch = cast(Batch, sampled)  # a Batch, built by the core (registered by replaycore.buffers.base)
        obs, next_obs = cast(dict[str, np.ndarray], batch.obs), cast(dict[str, np.ndarray], batch.next_obs)
        rows = np.flatnonzero(goals >= 0)
        if rows.size:
            new_goals = obs[self.desired_goal_key][rows]
            row_infos = [{} for _ in range(rows.size)] if infos is None else list(infos(batch.index[rows]))
            rewards = np.asarray(self.compute_reward(next_obs[self.achieved_goal_key][rows], new_goals, row_infos))
            if rewards.size != rows.size:
                raise ValueError(
                    f"compute_reward: expected one reward per relabeled row ({rows.size}), got shape {rewards.shape}"
                )
            batch.reward[rows] = rewards.reshape(rows.size).astype(np.float32)
        return batch, goals
