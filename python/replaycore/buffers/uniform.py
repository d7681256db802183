"""UER: uniform experience replay (thesis Definition 4.1)."""

from replaycore.buffers.base import ReplayBuffer


class UniformReplay(ReplayBuffer):
    """Samples every live transition with probability ``1 / len(buffer)``.

    State keys are still computed (with ``encoder``) so that state and state-action replay
    counts are available; pass ``track_states=False`` to skip them.
    """

    sampler = "uniform"
    name = "uer"
