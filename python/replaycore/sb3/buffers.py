"""The five replaycore samplers as stable-baselines3 replay buffers.

Each is a drop-in ``replay_buffer_class`` for SB3's off-policy algorithms with Discrete
actions (DQN, QR-DQN), and a drop-in for ``stable_baselines3.common.buffers.ReplayBuffer``
in CleanRL-style scripts. Options are those of the replaycore class named in each docstring.
"""

from __future__ import annotations

from typing import cast

from replaycore.buffers import (
    PrioritizedReplay,
    TopologicalReplay,
    UniformReplay,
    UniformStateActionReplay,
    UniformStateReplay,
)
from replaycore.sb3.base import ReplaycoreReplayBuffer


class UniformReplayBuffer(ReplaycoreReplayBuffer):
    """UER (:class:`replaycore.UniformReplay`): every stored transition equally likely."""

    replaycore_class = UniformReplay


class PrioritizedReplayBuffer(ReplaycoreReplayBuffer):
    """PER (:class:`replaycore.PrioritizedReplay`); options ``alpha``, ``beta``, ``eps``.

    Stock SB3 DQN neither weights its loss nor updates priorities: use :class:`replaycore.sb3.DQN`.
    Anneal the importance-sampling exponent by assigning ``buffer.beta``.
    """

    replaycore_class = PrioritizedReplay
    prioritized = True

    @property
    def beta(self) -> float:
        return cast(PrioritizedReplay, self.replaycore_buffer).beta

    @beta.setter
    def beta(self, value: float) -> None:
        cast(PrioritizedReplay, self.replaycore_buffer).beta = value


class TopologicalReplayBuffer(PrioritizedReplayBuffer):
    """TER (:class:`replaycore.TopologicalReplay`); PER's options plus ``mix_ratio``, ``mix_with``,
    ``n_initial``, ``max_predecessors`` and ``encoder``."""

    replaycore_class = TopologicalReplay


class UniformStateReplayBuffer(ReplaycoreReplayBuffer):
    """USR (:class:`replaycore.UniformStateReplay`): every stored state equally likely; option ``encoder``."""

    replaycore_class = UniformStateReplay


class UniformStateActionReplayBuffer(ReplaycoreReplayBuffer):
    """USAR (:class:`replaycore.UniformStateActionReplay`): every stored (state, action) equally likely;
    option ``encoder``."""

    replaycore_class = UniformStateActionReplay
