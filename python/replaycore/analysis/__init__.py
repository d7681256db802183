"""Sampling-distribution analysis (thesis chapter 4): replay-counter distributions and their
entropy, sorted-frequency plots, and an offline study that replays one data set with every
sampler into a tabular Q-learner.

* :mod:`~replaycore.analysis.distributions`: entropy, normalised entropy, KL from uniform.
* :mod:`~replaycore.analysis.experience`: random-exploration data sets.
* :mod:`~replaycore.analysis.empirical_mdp`: the data's own MDP, optimal values, greedy rollouts.
* :mod:`~replaycore.analysis.qlearning`: the tabular Q-learner.
* :mod:`~replaycore.analysis.study`: the offline study.
* :mod:`~replaycore.analysis.plots`, :mod:`~replaycore.analysis.report`: figures and tables.
* :mod:`~replaycore.analysis.cli`: ``replaycore analyze``.

Only :mod:`distributions` is imported eagerly; the rest needs gymnasium / matplotlib.
"""

from replaycore.analysis.distributions import (
    KINDS,
    DistributionStats,
    buffer_state_histogram,
    describe,
    entropy,
    kl_divergence,
    kl_from_uniform,
    normalized_entropy,
    probabilities,
    sampling_distributions,
)

__all__ = [
    "KINDS",
    "DistributionStats",
    "buffer_state_histogram",
    "describe",
    "entropy",
    "kl_divergence",
    "kl_from_uniform",
    "normalized_entropy",
    "probabilities",
    "sampling_distributions",
]
