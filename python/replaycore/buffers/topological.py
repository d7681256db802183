"""TER: topological experience replay (Hong et al., 2021; thesis Definition 4.3)."""

from __future__ import annotations

from typing import Any

from replaycore.buffers.base import ReplayBuffer, core_sampler, short_name
from replaycore.buffers.options import MIX_WITH
from replaycore.buffers.priorities import PriorityMembers


class TopologicalReplay(PriorityMembers, ReplayBuffer):
    """Replays backwards from terminal states along a reverse graph of state keys.

    Each live transition (s, a, s') is an edge held at s' pointing back to s; the terminal
    set holds the next states of transitions that ended by termination (not truncation).
    A sweep starts from ``min(n_initial, |terminal set|)`` distinct terminal nodes (random
    nodes while no terminal transition is live) and expands breadth-first, each node at most
    once per sweep, drawing up to ``max_predecessors`` distinct predecessor nodes and one
    transition on each of those edges. The sweep persists across ``sample`` calls.

    A fraction ``mix_ratio`` of every batch comes from ``mix_with`` (``"per"``, with PER
    weights, or ``"uer"``; the core's names ``"prioritized"`` and ``"uniform"`` are accepted
    too) instead; the searched part has weight 1. PER's options
    (``alpha``, ``beta``, ``eps``, ``weight_normalization``) configure the prioritized part:
    ``weight_normalization="batch"`` divides its weights by the largest among the mixed rows
    alone, as the TER code's ``bias_correction='none'`` mixing does, so both parts carry
    comparable weight; with ``mix_with="uer"``
    the buffer keeps no priorities (``has_priorities`` is False) and PER's members
    (``beta``, ``max_priority``, ``priorities()``) raise AttributeError. A TopologicalReplay is
    not a :class:`~replaycore.PrioritizedReplay`.
    """

    sampler = "topological"
    name = "ter"
    shown_defaults = {"mix_with": "per"}  # the core's default, "prioritized", by its short name

    def _checked_options(self, options: dict[str, Any]) -> dict[str, Any]:
        if "mix_with" in options:  # a short name ("per", "uer") or the core's ("prioritized", "uniform")
            options = {**options, "mix_with": core_sampler("mix_with", options["mix_with"], MIX_WITH)}
        return super()._checked_options(options)

    @property
    def mix_ratio(self) -> float:
        return self._core.options["mix_ratio"]

    @property
    def mix_with(self) -> str:
        """The short name of the sampler the mixed rows come from: ``"per"`` or ``"uer"``."""
        return short_name(self._core.options["mix_with"])

    @property
    def n_initial(self) -> int:
        return self._core.options["n_initial"]

    @property
    def max_predecessors(self) -> int:
        return self._core.options["max_predecessors"]

    @property
    def num_terminal_states(self) -> int:
        """Distinct next-state keys of live terminated transitions."""
        return self._core.num_terminal_states

    @property
    def graph_size(self) -> tuple[int, int]:
        """(nodes, edges) of the reverse graph."""
        return self._core.graph_nodes, self._core.graph_edges
