"""PER: prioritized experience replay (Schaul et al., 2016; thesis Definition 4.2)."""

from replaycore.buffers.base import ReplayBuffer
from replaycore.buffers.priorities import PriorityMembers


class PrioritizedReplay(PriorityMembers, ReplayBuffer):
    """Samples transition i with ``P(i) = p_i^alpha / sum_k p_k^alpha``, ``p_i = |delta_i| + eps``.

    Batches are stratified over the sum tree. New transitions get the largest priority seen
    so far (1.0 at first). Weights are ``(N P(i))^-beta`` divided by the largest weight any live
    transition could get (the one with the smallest priority; ``weight_normalization="memory"``,
    Schaul et al.'s) or by the largest weight in the batch (``"batch"``, pfrl's, which the TER
    code uses). Anneal ``beta`` by assigning ``buffer.beta``.

    The sum tree keeps ``p_i^alpha`` as float32 (24-bit relative precision per transition;
    every sum above them is float64), so ``update_priorities`` refuses a ``td_error`` whose
    ``(|td_error| + eps)^alpha`` exceeds 3.4e38. ``priorities()`` returns the exact float64
    ``p_i``.
    """

    sampler = "prioritized"
    name = "per"
