"""TER: topological experience replay (Hong et al., 2021; thesis Definition 4.3)."""

from __future__ import annotations

from typing import Any

import numpy as np

from replaycore import _validation as check
from replaycore.buffers.prioritized import PrioritizedReplay


class TopologicalReplay(PrioritizedReplay):
    """Replays backwards from terminal states along a reverse graph of state keys.

    Each live transition (s, a, s') is an edge held at s' pointing back to s; the terminal
    set holds the next states of transitions that ended by termination (not truncation).
    A sweep starts from ``min(n_initial, |terminal set|)`` distinct terminal nodes (random
    nodes while no terminal transition is live) and expands breadth-first, each node at most
    once per sweep, drawing up to ``max_predecessors`` distinct predecessor nodes and one
    transition on each of those edges. The sweep persists across ``sample`` calls.

    A fraction ``mix_ratio`` of every batch comes from ``mix_with`` (``"prioritized"``, with
    PER weights, or ``"uniform"``) instead; the searched part has weight 1.
    """

    sampler = "topological"
    name = "ter"

    def __init__(
        self,
        capacity: int,
        obs_shape: tuple[int, ...] | int,
        obs_dtype: Any = np.uint8,
        seed: int | None = None,
        *,
        mix_ratio: float = 0.5,
        mix_with: str = "prioritized",
        n_initial: int = 8,
        max_predecessors: int = 1,
        **per_and_common: Any,
    ) -> None:
        options = {
            "mix_ratio": check.real("mix_ratio", mix_ratio, 0.0, 1.0),
            "mix_with": check.choice("mix_with", mix_with, ("prioritized", "uniform")),
            "n_initial": check.integer("n_initial", n_initial, minimum=1),
            "max_predecessors": check.integer("max_predecessors", max_predecessors, minimum=1),
        }
        super().__init__(capacity, obs_shape, obs_dtype, seed, _options=options, **per_and_common)

    @property
    def mix_ratio(self) -> float:
        return self._core.options["mix_ratio"]

    @property
    def mix_with(self) -> str:
        return self._core.options["mix_with"]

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
