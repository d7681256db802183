"""PSR: prioritized state replay (thesis section 6.2, future work)."""

from replaycore.buffers.base import ReplayBuffer
from replaycore.buffers.priorities import PriorityMembers


class PrioritizedStateReplay(PriorityMembers, ReplayBuffer):
    """Draws a live state key ``s`` with ``P(s) = q_s^alpha / sum_u q_u^alpha``, then one of
    its live transitions uniformly.

    ``q_s`` is the mean raw priority ``p_i = |delta_i| + eps`` of the state's live transitions
    (so ``q_s = mean |delta| + eps``). New transitions get the largest priority seen so far
    (1.0 at first), as in PER, and count at that value in their state's mean. Weights correct
    toward USR's state-uniform distribution: ``(|S| P(s))^-beta`` divided by the largest weight
    any live transition could get (the state with the smallest ``q_s``; ``weight_normalization=
    "memory"``) or by the batch's largest (``"batch"``). Anneal ``beta`` by assigning ``buffer.beta``.

    Eviction is exact: the sampleable states are exactly the distinct keys of the live
    transitions, and a state's mean follows its live transitions as they leave. The tree keeps
    ``q_s^alpha`` as float32, so ``update_priorities`` refuses a ``td_error`` whose
    ``(|td_error| + eps)^alpha`` exceeds 3.4e38. ``priorities()`` returns the exact float64
    ``p_i`` of transitions.
    """

    sampler = "prioritized_state"
    name = "psr"
