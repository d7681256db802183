"""USR: uniform state replay (thesis Definition 4.4, section 5.1)."""

from replaycore.buffers.base import ReplayBuffer


class UniformStateReplay(ReplayBuffer):
    """Draws a live state key uniformly, then one of that state's live transitions uniformly.

    So ``P(t) = (1/|S|) / #{t' : state(t') = state(t)}``, and every state in the buffer is
    replayed equally often, however skewed the buffer's contents are. Eviction is exact: the
    sampleable states are always exactly the distinct keys of the live transitions.
    """

    sampler = "uniform_state"
    name = "usr"
