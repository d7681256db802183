"""USAR: uniform state-action replay (thesis section 5.2)."""

from replaycore.buffers.base import ReplayBuffer


class UniformStateActionReplay(ReplayBuffer):
    """Draws a live (state key, action) pair uniformly, then one of its transitions uniformly.

    The next state is not part of the key (thesis section 5.3, Example 5.1): sampling
    uniformly over (s, a, s') would distort the environment's transition probabilities.
    """

    sampler = "uniform_state_action"
    name = "usar"
