"""The replaycore samplers as stable-baselines3 replay buffers.

Each is a drop-in ``replay_buffer_class`` for SB3's off-policy algorithms (DQN and QR-DQN
with Discrete actions; SAC, TD3 and DDPG with Box actions), and a drop-in for
``stable_baselines3.common.buffers.ReplayBuffer`` in CleanRL-style scripts. Options are those of the replaycore class named in each docstring.
``SB3_BUFFERS`` follows replaycore's table of buffers (``replaycore.BUFFERS``): a sampler
without a class below gets a generated one.
"""

from __future__ import annotations

from typing import Any

from replaycore.buffers import (
    BUFFERS,
    PrioritizedReplay,
    PrioritizedStateReplay,
    ReplayBuffer,
    TopologicalReplay,
    UniformReplay,
    UniformStateActionReplay,
    UniformStateReplay,
)
from replaycore.sb3.base import ReplaycoreReplayBuffer


class _PriorityForwarding(ReplaycoreReplayBuffer):
    """``prioritized`` and ``beta`` read from the replaycore buffer (``has_priorities``)."""

    @property
    def prioritized(self) -> bool:  # type: ignore[override]  # SB3 has a plain attribute
        return self.replaycore_buffer.has_priorities

    @property
    def beta(self) -> float:
        return self.replaycore_buffer.beta  # type: ignore[attr-defined]

    @beta.setter
    def beta(self, value: float) -> None:
        self.replaycore_buffer.beta = value  # type: ignore[attr-defined]


class UniformReplayBuffer(ReplaycoreReplayBuffer):
    """UER (:class:`replaycore.UniformReplay`): every stored transition equally likely."""

    replaycore_class = UniformReplay


class PrioritizedReplayBuffer(_PriorityForwarding):
    """PER (:class:`replaycore.PrioritizedReplay`); options ``alpha``, ``beta``, ``eps``.

    Stock SB3 DQN neither weights its loss nor updates priorities: use :class:`replaycore.sb3.DQN`.
    Anneal the importance-sampling exponent by assigning ``buffer.beta``.
    """

    replaycore_class = PrioritizedReplay


class TopologicalReplayBuffer(_PriorityForwarding):
    """TER (:class:`replaycore.TopologicalReplay`); options ``mix_ratio``, ``mix_with``,
    ``n_initial``, ``max_predecessors``, ``encoder``, and PER's for the prioritized part.
    ``prioritized`` is False with ``mix_with="uniform"``."""

    replaycore_class = TopologicalReplay


class UniformStateReplayBuffer(ReplaycoreReplayBuffer):
    """USR (:class:`replaycore.UniformStateReplay`): every stored state equally likely; option ``encoder``."""

    replaycore_class = UniformStateReplay


class UniformStateActionReplayBuffer(ReplaycoreReplayBuffer):
    """USAR (:class:`replaycore.UniformStateActionReplay`): every stored (state, action) equally likely;
    option ``encoder``."""

    replaycore_class = UniformStateActionReplay


class PrioritizedStateReplayBuffer(_PriorityForwarding):
    """PSR (:class:`replaycore.PrioritizedStateReplay`): a stored state with probability ∝ (its
    mean ``|δ|`` + ``eps``)^``alpha``, then one of its transitions; options ``alpha``, ``beta``,
    ``eps``, ``encoder``.

    As with PER, use :class:`replaycore.sb3.DQN` to weight the loss and update priorities.
    """

    replaycore_class = PrioritizedStateReplay


def _generated(core_class: type[ReplayBuffer]) -> type[ReplaycoreReplayBuffer]:
    namespace: dict[str, Any] = {
        "replaycore_class": core_class,
        "__doc__": f"{core_class.name.upper()} (:class:`replaycore.{core_class.__name__}`) for SB3.",
        "__module__": __name__,
    }
    return type(f"{core_class.__name__}Buffer", (_PriorityForwarding,), namespace)


_WRITTEN: dict[type[ReplayBuffer], type[ReplaycoreReplayBuffer]] = {
    cls.replaycore_class: cls
    for cls in (
        UniformReplayBuffer,
        PrioritizedReplayBuffer,
        TopologicalReplayBuffer,
        UniformStateReplayBuffer,
        UniformStateActionReplayBuffer,
        PrioritizedStateReplayBuffer,
    )
}

# Short buffer names (as in replaycore.make_buffer) to SB3 buffer classes, in the table's order.
SB3_BUFFERS: dict[str, type[ReplaycoreReplayBuffer]] = {
    name: _WRITTEN.get(core_class) or _generated(core_class) for name, core_class in BUFFERS.items()
}
# A generated class is a module attribute under its own name, as a written one is, so that
# pickle finds it (buffers pickle by class reference).
globals().update({cls.__name__: cls for cls in SB3_BUFFERS.values() if cls not in _WRITTEN.values()})
