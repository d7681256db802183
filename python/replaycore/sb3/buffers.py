"""The replaycore samplers as stable-baselines3 replay buffers.

Each is a drop-in ``replay_buffer_class`` for SB3's off-policy algorithms (DQN and QR-DQN
with Discrete actions; SAC, TD3 and DDPG with Box actions), and a drop-in for
``stable_baselines3.common.buffers.ReplayBuffer`` in CleanRL-style scripts. Options are those
of the replaycore class named in each docstring. There is one class per row of replaycore's
table of samplers (``replaycore.SAMPLERS``), and ``SB3_BUFFERS`` maps the rows' short names to
them, in the table's order; scripts/generate.py writes the classes from the table.

Stock SB3 DQN neither weights its loss nor updates priorities: with a buffer that keeps
priorities (``buffer.priorities`` is not None: PER, PSR, TER mixed with PER) use
:class:`replaycore.sb3.DQN`. Anneal the importance-sampling exponent by assigning ``buffer.beta``.
"""

from __future__ import annotations

from replaycore.buffers import SAMPLERS

# BEGIN GENERATED: imports (scripts/generate.py, one class per row of replaycore.SAMPLERS)
from replaycore.buffers import (
    UniformReplay,
    PrioritizedReplay,
    TopologicalReplay,
    UniformStateReplay,
    UniformStateActionReplay,
    PrioritizedStateReplay,
)

# END GENERATED
from replaycore.sb3.base import ReplaycoreReplayBuffer


# BEGIN GENERATED: classes (scripts/generate.py, one class per row of replaycore.SAMPLERS)
class UniformReplayBuffer(ReplaycoreReplayBuffer):
    """UER (:class:`replaycore.UniformReplay`): uniform over transitions."""

    replaycore_class = UniformReplay


class PrioritizedReplayBuffer(ReplaycoreReplayBuffer):
    """PER (:class:`replaycore.PrioritizedReplay`): transitions by TD error (Schaul et al., 2016); options ``alpha``,
    ``beta``, ``eps``, ``weight_normalization``. Use :class:`replaycore.sb3.DQN` to weight the loss and update
    priorities."""

    replaycore_class = PrioritizedReplay


class TopologicalReplayBuffer(ReplaycoreReplayBuffer):
    """TER (:class:`replaycore.TopologicalReplay`): backward sweeps from terminal states, mixed with PER (Hong et
    al., 2021); options ``alpha``, ``beta``, ``eps``, ``mix_ratio``, ``mix_with``, ``n_initial``,
    ``max_predecessors``, ``weight_normalization``, ``encoder``. Use :class:`replaycore.sb3.DQN` to weight the loss
    and update priorities."""

    replaycore_class = TopologicalReplay


class UniformStateReplayBuffer(ReplaycoreReplayBuffer):
    """USR (:class:`replaycore.UniformStateReplay`): uniform over states, then over a state's transitions; options
    ``encoder``."""

    replaycore_class = UniformStateReplay


class UniformStateActionReplayBuffer(ReplaycoreReplayBuffer):
    """USAR (:class:`replaycore.UniformStateActionReplay`): uniform over (state, action) pairs, then over their
    transitions; options ``encoder``."""

    replaycore_class = UniformStateActionReplay


class PrioritizedStateReplayBuffer(ReplaycoreReplayBuffer):
    """PSR (:class:`replaycore.PrioritizedStateReplay`): states by their transitions' mean TD error, then uniform;
    options ``alpha``, ``beta``, ``eps``, ``weight_normalization``, ``encoder``. Use :class:`replaycore.sb3.DQN` to
    weight the loss and update priorities."""

    replaycore_class = PrioritizedStateReplay


_CLASSES: dict[str, type[ReplaycoreReplayBuffer]] = {
    "uer": UniformReplayBuffer,
    "per": PrioritizedReplayBuffer,
    "ter": TopologicalReplayBuffer,
    "usr": UniformStateReplayBuffer,
    "usar": UniformStateActionReplayBuffer,
    "psr": PrioritizedStateReplayBuffer,
}
# END GENERATED

# Short buffer names (as in replaycore.make_buffer) to SB3 buffer classes, in the table's order;
# a row without a class here fails at import.
SB3_BUFFERS: dict[str, type[ReplaycoreReplayBuffer]] = {row.name: _CLASSES[row.name] for row in SAMPLERS}
